# SPDX-License-Identifier: MIT
# Script of the format_check test (tests/format_check.cmake): -DCLANG_FORMAT=... -DROOT=...
file(GLOB_RECURSE files LIST_DIRECTORIES false
     "${ROOT}/include/*.hpp" "${ROOT}/include/*.cpp" "${ROOT}/examples/*.hpp"
     "${ROOT}/examples/*.cpp" "${ROOT}/tests/*.hpp" "${ROOT}/tests/*.cpp"
     "${ROOT}/benchmarks/*.hpp" "${ROOT}/benchmarks/*.cpp")
list(LENGTH files n)
execute_process(COMMAND ${CLANG_FORMAT} --dry-run -Werror ${files} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "format_check: files above differ from .clang-format "
                      "(run clang-format -i on them)")
endif()
message(STATUS "format_check: ${n} files match .clang-format")
