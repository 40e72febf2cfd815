# SPDX-License-Identifier: MIT
# Stand-alone project for the CI sanitizer run: a chosen subset of the unit-test folders built
# with AddressSanitizer + UndefinedBehaviorSanitizer at -O1 -g in a build folder of its own.
#
#   cmake -S tests/sanitize -B build-sanitize && cmake --build build-sanitize -j2
#   ctest --test-dir build-sanitize --output-on-failure
#
# (.ci/sanitize does exactly this and prints the times.) The tests/unit entries named in
# GRIDSHIELD_SANITIZE_TESTS become sanitize_<module> (label sanitize), one per folder, compiled
# from the same sources as test_unit_<module>. Why a separate project rather than -DGRIDSHIELD_SANITIZE=ON on
# the main one: the main test flags pin -O2 -march=native and build everything; here the flags
# are ours (-O1 keeps ASan's compile and run time low, -g gives line numbers in reports) and
# only the hostile-input and hot-path modules are built, so the run fits the CI budget.
cmake_minimum_required(VERSION 3.24)
project(gridshield_sanitize LANGUAGES CXX)

# The library itself, with nothing of its own built.
set(GRIDSHIELD_BUILD_TESTS OFF)
set(GRIDSHIELD_BUILD_BENCHMARKS OFF)
set(GRIDSHIELD_BUILD_EXAMPLES OFF)
set(GRIDSHIELD_INSTALL OFF)
get_filename_component(GRIDSHIELD_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
add_subdirectory("${GRIDSHIELD_ROOT}" gridshield)

find_package(doctest REQUIRED)
# The root's variables stay in its own scope: the ones the tests need, restated.
set(GRIDSHIELD_MODELS_DIR "${GRIDSHIELD_ROOT}/models")
set(GRIDSHIELD_TEST_DATA_DIR "${GRIDSHIELD_ROOT}/tests/data")
set(GRIDSHIELD_WARNINGS -Wall -Wextra -Wno-unused-parameter)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND GRIDSHIELD_WARNINGS -Wno-maybe-uninitialized -Wno-mismatched-new-delete)
endif()

# The hostile-input and hot-path tests: the parsers (safetensors/JSON, RAW, DYR), the DT
# weights/policy, the shield, telemetry/reliability and the verifiers. Entries are a whole
# folder ("shield") or one file of it ("power_network/test_psse_raw.cpp"). The closed-loop NPCC
# tests (npcc_loop, eval_protocol, data, dt_train, the NPCC plant and power-flow tests) are left
# to the normal build: under ASan they cost minutes of a 2-core CI machine for little new code.
set(GRIDSHIELD_SANITIZE_TESTS
    io power_network/test_psse_raw.cpp power_dynamics/test_psse_dyr.cpp dt shield reliability
    verify/test_cvu.cpp verify/test_swing_twin.cpp
    CACHE STRING "tests/unit entries (folder or folder/file.cpp) built and run under ASan + UBSan")
set(GRIDSHIELD_SANITIZE_FLAGS -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined
    -fno-sanitize-recover=undefined
    CACHE STRING "Compile flags of the sanitizer test executables")

enable_testing()
set(tests_dir "${GRIDSHIELD_ROOT}/tests")
add_library(sanitize_test_main OBJECT "${tests_dir}/main.cpp")
target_link_libraries(sanitize_test_main PRIVATE doctest::doctest)
target_compile_options(sanitize_test_main PRIVATE ${GRIDSHIELD_SANITIZE_FLAGS})

# ASan aborts on the first report (so ctest sees a failure); leaks are reported too.
set(sanitize_env
    "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
    "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")

# Group the entries by folder: one executable per folder, as in the main build.
set(modules "")
foreach(entry IN LISTS GRIDSHIELD_SANITIZE_TESTS)
  string(REGEX MATCH "^[^/]+" module "${entry}")
  if(entry STREQUAL module)
    file(GLOB found CONFIGURE_DEPENDS "${tests_dir}/unit/${module}/*.cpp")
  else()
    set(found "${tests_dir}/unit/${entry}")
    if(NOT EXISTS "${found}")
      set(found "")
    endif()
  endif()
  if(NOT found)
    message(WARNING "gridshield sanitize: tests/unit/${entry} has no sources, skipped")
    continue()
  endif()
  list(APPEND srcs_${module} ${found})
  list(APPEND modules ${module})
endforeach()
list(REMOVE_DUPLICATES modules)

foreach(module IN LISTS modules)
  set(srcs ${srcs_${module}})
  list(REMOVE_DUPLICATES srcs)
  set(name sanitize_${module})
  add_executable(${name} $<TARGET_OBJECTS:sanitize_test_main> ${srcs})
  target_link_libraries(${name} PRIVATE gridshield::gridshield doctest::doctest)
  if(TARGET gridshield::hdf5)
    target_link_libraries(${name} PRIVATE gridshield::hdf5)
    target_compile_definitions(${name} PRIVATE GRIDSHIELD_HAVE_HDF5=1)
  endif()
  target_compile_options(${name} PRIVATE ${GRIDSHIELD_SANITIZE_FLAGS} ${GRIDSHIELD_WARNINGS})
  target_link_options(${name} PRIVATE -fsanitize=address,undefined)
  target_compile_definitions(${name} PRIVATE
    GRIDSHIELD_ENABLE_ASSERTS=1
    GRIDSHIELD_MODELS_DIR="${GRIDSHIELD_MODELS_DIR}"
    GRIDSHIELD_TEST_DATA_DIR="${GRIDSHIELD_TEST_DATA_DIR}"
    GRIDSHIELD_SOURCE_DIR="${GRIDSHIELD_ROOT}"
    GRIDSHIELD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_include_directories(${name} PRIVATE "${tests_dir}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS sanitize ENVIRONMENT "${sanitize_env}"
                       WORKING_DIRECTORY "${PROJECT_BINARY_DIR}")
endforeach()
