# SPDX-License-Identifier: MIT
# Every public header must compile on its own (target gridshield_header_check, part of the
# default build of the tests). Each header is included alone by a generated one-line source
# and compiled at -O0 (an object with next to no code: parsing and template instantiation are
# what can fail; an object rather than -fsyntax-only so that a compiler cache, the build's
# CMAKE_CXX_COMPILER_LAUNCHER, can keep the result) by the compile-check compiler of
# cmake/compile_check.cmake (clang++ where installed). Headers that need an optional dependency
# (io/hdf5*) are checked where that dependency is found.
include(${PROJECT_SOURCE_DIR}/cmake/compile_check.cmake)
gridshield_find_check_cxx(GRIDSHIELD_HEADER_CHECK_CXX)
gridshield_check_includes(hc_includes ON)
set(hc_headers ${GRIDSHIELD_HEADERS})
if(TARGET gridshield::hdf5)
  file(GLOB hc_hdf5 "${PROJECT_SOURCE_DIR}/include/gridshield/io/hdf5*.hpp")
  list(APPEND hc_headers ${hc_hdf5})
endif()

set(hc_dir ${CMAKE_CURRENT_BINARY_DIR}/header_check)
set(hc_stamps "")
foreach(h IN LISTS hc_headers)
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR}/include ${h})
  string(MAKE_C_IDENTIFIER ${rel} id)
  set(src ${hc_dir}/${id}.cpp)
  set(stamp ${hc_dir}/${id}.o)
  file(CONFIGURE OUTPUT ${src} CONTENT "#include <${rel}>\n")
  gridshield_compile_check(${stamp} ${src} ${GRIDSHIELD_HEADER_CHECK_CXX} "Header check: ${rel}"
                           FLAGS ${hc_includes} DEPENDS ${h})
  list(APPEND hc_stamps ${stamp})
endforeach()
add_custom_target(gridshield_header_check ALL DEPENDS ${hc_stamps})
list(LENGTH hc_headers hc_count)
message(STATUS "gridshield: header check of ${hc_count} headers with ${GRIDSHIELD_HEADER_CHECK_CXX}")
