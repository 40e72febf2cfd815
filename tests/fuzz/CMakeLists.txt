# SPDX-License-Identifier: MIT
# The bounded fuzz smoke run (label fuzz): every tests/fuzz/fuzz_*.cpp target, 20 s each,
# built by run_smoke.sh with clang++-14 -fsanitize=fuzzer,address,undefined in this folder.
# Registered only when clang++-14 is installed; skipped (exit 77) without libFuzzer's runtime.
find_program(GRIDSHIELD_FUZZ_CXX NAMES clang++-14)
if(GRIDSHIELD_FUZZ_CXX)
  set(GRIDSHIELD_FUZZ_SECONDS 20 CACHE STRING "Seconds per target in the fuzz_smoke test")
  add_test(NAME fuzz_smoke
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_smoke.sh -t ${GRIDSHIELD_FUZZ_SECONDS})
  set_tests_properties(fuzz_smoke PROPERTIES
    LABELS fuzz
    TIMEOUT 1500
    SKIP_RETURN_CODE 77
    ENVIRONMENT "FUZZ_BUILD_DIR=${CMAKE_CURRENT_BINARY_DIR};FUZZ_CXX=${GRIDSHIELD_FUZZ_CXX}")
else()
  message(STATUS "gridshield: clang++-14 not found, fuzz_smoke test not registered")
endif()
