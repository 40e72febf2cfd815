# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.24)
project(gridshield VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 library for safe learned control")

# A parent's set(GRIDSHIELD_BUILD_TESTS OFF) must win over our option() defaults.
cmake_policy(SET CMP0077 NEW)
set(CMAKE_POLICY_DEFAULT_CMP0077 NEW)

option(GRIDSHIELD_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(GRIDSHIELD_BUILD_BENCHMARKS "Build the Google Benchmark suite" ${PROJECT_IS_TOP_LEVEL})
option(GRIDSHIELD_BUILD_EXAMPLES "Build the example programs" ${PROJECT_IS_TOP_LEVEL})
option(GRIDSHIELD_INSTALL "Generate the install target" ${PROJECT_IS_TOP_LEVEL})
option(GRIDSHIELD_NATIVE "Build benchmarks and examples with -march=native" ON)
option(GRIDSHIELD_WITH_HDF5 "Build the optional HDF5 dataset component (gridshield::hdf5)" ON)
option(GRIDSHIELD_SANITIZE "Build tests with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# The example programs' optimisation level: -O3 by default (they are the programs people run and
# time). `quickstart.sh test` builds them at -O1 only to test them, ~30 % less compile time.
set(GRIDSHIELD_EXAMPLES_OPT "-O3" CACHE STRING "Optimisation flag of the example programs")
# `quickstart.sh test` compiles the programs that no test runs at -O0 (it only checks that they
# build; about 17 % less compile time than -O1 on the Eigen-heavy paper programs); empty: they
# get GRIDSHIELD_EXAMPLES_OPT like the others.
set(GRIDSHIELD_EXAMPLES_UNTESTED_OPT "" CACHE STRING
    "Optimisation flag of the example programs that no test runs (empty: GRIDSHIELD_EXAMPLES_OPT)")
# `quickstart.sh test` goes further: the programs that no test runs are only compiled to an
# object, by clang++ where installed (examples/CMakeLists.txt), not built.
option(GRIDSHIELD_EXAMPLES_CHECK_UNTESTED
       "Compile-check the example programs that no test runs instead of building them" OFF)

include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)

add_library(gridshield INTERFACE)
add_library(gridshield::gridshield ALIAS gridshield)
target_compile_features(gridshield INTERFACE cxx_std_20)
file(GLOB_RECURSE GRIDSHIELD_HEADERS CONFIGURE_DEPENDS
     "${CMAKE_CURRENT_SOURCE_DIR}/include/gridshield/*.hpp")
# Headers that need an optional dependency are checked by their own component.
list(FILTER GRIDSHIELD_HEADERS EXCLUDE REGEX "/io/hdf5[^/]*\\.hpp$")
target_sources(gridshield INTERFACE
  FILE_SET HEADERS BASE_DIRS "${CMAKE_CURRENT_SOURCE_DIR}/include" FILES ${GRIDSHIELD_HEADERS})
target_link_libraries(gridshield INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json)

# Optional component for the offline dataset (docs/dataset.md#file-layout): the core target stays
# HDF5-free.
set(GRIDSHIELD_HAVE_HDF5 OFF)
if(GRIDSHIELD_WITH_HDF5)
  enable_language(C)
  find_package(HDF5 COMPONENTS C QUIET)
  if(HDF5_FOUND)
    set(GRIDSHIELD_HAVE_HDF5 ON)
    add_library(gridshield_hdf5 INTERFACE)
    add_library(gridshield::hdf5 ALIAS gridshield_hdf5)
    target_include_directories(gridshield_hdf5 INTERFACE ${HDF5_INCLUDE_DIRS})
    target_link_libraries(gridshield_hdf5 INTERFACE gridshield ${HDF5_C_LIBRARIES})
    target_compile_definitions(gridshield_hdf5 INTERFACE ${HDF5_DEFINITIONS})
  endif()
endif()

# Flags for the programs we build (never propagated to users of the INTERFACE target).
set(GRIDSHIELD_FAST_FLAGS -O3)
if(GRIDSHIELD_NATIVE)
  list(APPEND GRIDSHIELD_FAST_FLAGS -march=native)
endif()
set(GRIDSHIELD_EXAMPLE_FLAGS ${GRIDSHIELD_FAST_FLAGS} ${GRIDSHIELD_EXAMPLES_OPT})
# -Wno-maybe-uninitialized: GCC 12 warns inside its own AVX-512 intrinsics as Eigen inlines them
# under -march=native (false positives that bury real warnings).
set(GRIDSHIELD_WARNINGS -Wall -Wextra -Wno-unused-parameter)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # -Wno-mismatched-new-delete: the counting operator new of core/no_alloc.hpp is malloc-backed
  # and its delete calls free, which GCC cannot see are a pair.
  list(APPEND GRIDSHIELD_WARNINGS -Wno-maybe-uninitialized -Wno-mismatched-new-delete)
endif()

set(GRIDSHIELD_MODELS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models")
set(GRIDSHIELD_TEST_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/tests/data")

if(GRIDSHIELD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GRIDSHIELD_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(GRIDSHIELD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

if(GRIDSHIELD_INSTALL)
  include(CMakePackageConfigHelpers)
  install(TARGETS gridshield EXPORT gridshieldTargets FILE_SET HEADERS)
  install(EXPORT gridshieldTargets NAMESPACE gridshield::
          DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/gridshield)
  configure_package_config_file(cmake/gridshieldConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/gridshieldConfig.cmake"
    INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/gridshield)
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/gridshieldConfigVersion.cmake"
    COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/gridshieldConfig.cmake"
                "${CMAKE_CURRENT_BINARY_DIR}/gridshieldConfigVersion.cmake"
          DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/gridshield)
  install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/gridshield/models)
endif()
