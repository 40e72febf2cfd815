# SPDX-License-Identifier: MIT
# Compile checks: a source compiled to an object by a compiler of its own (clang++ where
# installed), outside CMake's per-target compiler, as one custom command that a compiler cache
# (CMAKE_CXX_COMPILER_LAUNCHER) can keep. Used by the header check (tests/header_check.cmake) and
# by the compile-only check of the example programs that no test runs
# (examples/CMakeLists.txt, GRIDSHIELD_EXAMPLES_CHECK_CXX).

# The compiler of the checks: clang++-14 or clang++ where installed, else the build's compiler.
# clang compiles these Eigen-heavy sources at -O0 in about a quarter of g++ 12's time (a paper
# program: 37 s against 150 s), and the checks then also keep everything building with clang 14.
function(gridshield_find_check_cxx out)
  find_program(GRIDSHIELD_CHECK_CXX_FOUND NAMES clang++-14 clang++)
  if(GRIDSHIELD_CHECK_CXX_FOUND)
    set(${out} ${GRIDSHIELD_CHECK_CXX_FOUND} PARENT_SCOPE)
  else()
    set(${out} ${CMAKE_CXX_COMPILER} PARENT_SCOPE)
  endif()
endfunction()

# The include flags of the library and its dependencies (Eigen, nlohmann-json; HDF5's when
# `with_hdf5` and the component exists), as -I / -isystem options.
function(gridshield_check_includes out with_hdf5)
  set(flags -I${PROJECT_SOURCE_DIR}/include)
  foreach(dep Eigen3::Eigen nlohmann_json::nlohmann_json)
    get_target_property(dirs ${dep} INTERFACE_INCLUDE_DIRECTORIES)
    foreach(d IN LISTS dirs)
      # -isystem /usr/include would break libstdc++'s #include_next of the C headers.
      if(NOT d IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES AND NOT d STREQUAL "/usr/include")
        list(APPEND flags -isystem ${d})
      endif()
    endforeach()
  endforeach()
  if(with_hdf5 AND TARGET gridshield::hdf5)
    foreach(d IN LISTS HDF5_INCLUDE_DIRS)
      list(APPEND flags -isystem ${d})
    endforeach()
  endif()
  set(${out} ${flags} PARENT_SCOPE)
endfunction()

# gridshield_compile_check(<object> <source> <cxx> <comment> FLAGS <flag>... DEPENDS <file>...):
# the custom command that compiles <source> at -O0 into <object> with <cxx>; the depfile makes
# an edit to any header it includes rebuild it.
function(gridshield_compile_check object source cxx comment)
  cmake_parse_arguments(PARSE_ARGV 4 cc "" "" "FLAGS;DEPENDS")
  add_custom_command(OUTPUT ${object}
    COMMAND ${CMAKE_CXX_COMPILER_LAUNCHER} ${cxx} -std=c++20 -O0 -Wall -Wextra
            -Wno-unused-parameter ${cc_FLAGS} -MD -MF ${object}.d -MT ${object}
            -c ${source} -o ${object}
    DEPENDS ${source} ${cc_DEPENDS}
    DEPFILE ${object}.d
    COMMENT "${comment}"
    VERBATIM)
endfunction()
