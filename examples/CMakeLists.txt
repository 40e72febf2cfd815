# SPDX-License-Identifier: MIT
# Every examples/*.cpp and examples/paper/*.cpp is a program; no CMake edit needed for a new one.
# examples/paper/x.cpp builds bin/paper/x. A file whose first line contains
# "gridshield: needs-hdf5" is built only where the HDF5 component is available.
# With GRIDSHIELD_EXAMPLES_CHECK_UNTESTED (`quickstart.sh test`) the programs that no test runs
# are not built: each is compiled to an object at -O0 by the compile-check compiler
# (cmake/compile_check.cmake, clang++ where installed; target gridshield_examples_check), which
# proves that it compiles in a quarter of the time g++ takes to build it.
include(${PROJECT_SOURCE_DIR}/cmake/compile_check.cmake)
if(GRIDSHIELD_EXAMPLES_CHECK_UNTESTED)
  gridshield_find_check_cxx(GRIDSHIELD_EXAMPLES_CHECK_CXX)
  gridshield_check_includes(GRIDSHIELD_EXAMPLES_CHECK_INCLUDES ON)
  set_property(GLOBAL PROPERTY GRIDSHIELD_EXAMPLES_CHECK_OBJECTS "")
  message(STATUS
    "gridshield: the programs no test runs are compile-checked with ${GRIDSHIELD_EXAMPLES_CHECK_CXX}, not built")
endif()
# the programs the tests run (tests/CMakeLists.txt's add_dependencies): always built
set(GRIDSHIELD_PROGRAMS_RUN_BY_TESTS dt_infer paper_report gridshield_simulate gridshield_eigen)

function(gridshield_add_program src outdir prefix)
  get_filename_component(stem ${src} NAME_WE)
  file(STRINGS ${src} first LIMIT_COUNT 1)
  set(name ${prefix}${stem})
  if(first MATCHES "gridshield: needs-hdf5")
    if(NOT TARGET gridshield::hdf5)
      message(STATUS "gridshield: skipping ${stem} (needs HDF5)")
      return()
    endif()
    set(extra gridshield::hdf5)
  endif()
  if(GRIDSHIELD_EXAMPLES_CHECK_UNTESTED AND NOT name IN_LIST GRIDSHIELD_PROGRAMS_RUN_BY_TESTS)
    set(object ${CMAKE_CURRENT_BINARY_DIR}/compile_check/${name}.o)
    gridshield_compile_check(${object} ${src} ${GRIDSHIELD_EXAMPLES_CHECK_CXX}
      "Compile check: ${name}"
      FLAGS ${GRIDSHIELD_EXAMPLES_CHECK_INCLUDES} -DNDEBUG
            -DGRIDSHIELD_INSTALL_PREFIX="${CMAKE_INSTALL_PREFIX}"
            -DGRIDSHIELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    set_property(GLOBAL APPEND PROPERTY GRIDSHIELD_EXAMPLES_CHECK_OBJECTS ${object})
    return()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE gridshield::gridshield ${extra})
  find_package(Threads REQUIRED)
  target_link_libraries(${name} PRIVATE Threads::Threads)
  target_compile_options(${name} PRIVATE ${GRIDSHIELD_EXAMPLE_FLAGS} ${GRIDSHIELD_WARNINGS})
  # the programs the tests run keep their level
  if(GRIDSHIELD_EXAMPLES_UNTESTED_OPT AND NOT name IN_LIST GRIDSHIELD_PROGRAMS_RUN_BY_TESTS)
    target_compile_options(${name} PRIVATE ${GRIDSHIELD_EXAMPLES_UNTESTED_OPT})
    # g++ 12 at -O0 warns inside its own AVX-512 intrinsics (the `__Y = __Y` idiom of
    # avx512fintrin.h, reached through Eigen's packet math): noise, not our code.
    if(GRIDSHIELD_EXAMPLES_UNTESTED_OPT STREQUAL "-O0" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${name} PRIVATE -Wno-uninitialized)
    endif()
  endif()
  # Models are found at run time (gridshield/io/model_search.hpp): beside the program, then in
  # the install prefix, then in $GRIDSHIELD_MODELS; no source path is baked in for them.
  target_compile_definitions(${name} PRIVATE NDEBUG
    GRIDSHIELD_INSTALL_PREFIX="${CMAKE_INSTALL_PREFIX}"
    GRIDSHIELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES OUTPUT_NAME ${stem}
                        RUNTIME_OUTPUT_DIRECTORY ${outdir})
  if(GRIDSHIELD_INSTALL)
    file(RELATIVE_PATH subdir ${PROJECT_BINARY_DIR} ${outdir})
    install(TARGETS ${name} RUNTIME DESTINATION ${subdir})
  endif()
endfunction()

# The build tree mirrors the install layout for the models: <build>/share/gridshield/models
# links to the source models/, so <build>/bin/x and <build>/bin/paper/x find them beside
# themselves as installed programs do (a copy where links cannot be made).
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/share/gridshield)
if(NOT EXISTS ${PROJECT_BINARY_DIR}/share/gridshield/models)
  file(CREATE_LINK ${GRIDSHIELD_MODELS_DIR} ${PROJECT_BINARY_DIR}/share/gridshield/models
       SYMBOLIC COPY_ON_ERROR)
endif()

file(GLOB GRIDSHIELD_EXAMPLE_SRCS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
foreach(src IN LISTS GRIDSHIELD_EXAMPLE_SRCS)
  gridshield_add_program(${src} ${PROJECT_BINARY_DIR}/bin "")
endforeach()
file(GLOB GRIDSHIELD_PAPER_SRCS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/paper/*.cpp")
foreach(src IN LISTS GRIDSHIELD_PAPER_SRCS)
  gridshield_add_program(${src} ${PROJECT_BINARY_DIR}/bin/paper paper_)
endforeach()

if(GRIDSHIELD_EXAMPLES_CHECK_UNTESTED)
  get_property(objects GLOBAL PROPERTY GRIDSHIELD_EXAMPLES_CHECK_OBJECTS)
  add_custom_target(gridshield_examples_check ALL DEPENDS ${objects})
endif()
