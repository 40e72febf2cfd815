# SPDX-License-Identifier: MIT
# A user's project that composes a ShieldedController; each cf_<case> target has one defect.
cmake_minimum_required(VERSION 3.24)
project(gridshield_compile_fail LANGUAGES CXX)
add_subdirectory(${GRIDSHIELD_SOURCE_DIR} gridshield EXCLUDE_FROM_ALL)
foreach(case good no_reset throwing_act bool_act not_fallback bool_verifier nameless_verifier
        throwing_plant)
  add_executable(cf_${case} EXCLUDE_FROM_ALL cases.cpp)
  target_link_libraries(cf_${case} PRIVATE gridshield::gridshield)
  target_compile_definitions(cf_${case} PRIVATE GRIDSHIELD_CF_CASE_${case}=1)
endforeach()
