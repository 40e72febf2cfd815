# SPDX-License-Identifier: MIT
# Test format_check (label static): the C++ sources under include/ examples/ tests/ benchmarks/
# are laid out as .clang-format says (`clang-format --dry-run -Werror`). Registered only where
# clang-format is installed (`quickstart.sh test` installs it); mend a failure with
# `clang-format -i FILE`.
find_program(GRIDSHIELD_CLANG_FORMAT NAMES clang-format-14 clang-format)
if(GRIDSHIELD_CLANG_FORMAT)
  add_test(NAME format_check
           COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${GRIDSHIELD_CLANG_FORMAT}
                   -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/format_check_run.cmake)
  set_tests_properties(format_check PROPERTIES LABELS static)
else()
  message(STATUS "gridshield: clang-format not found, format_check test not registered")
endif()
