# SPDX-License-Identifier: MIT
# Every public header must compile on its own (target gridshield_header_check, part of the
# default build of the tests). Each header is included alone by a generated one-line source
# and compiled at -O0 (an object with next to no code: parsing and template instantiation are
# what can fail; an object rather than -fsyntax-only so that a compiler cache, the build's
# CMAKE_CXX_COMPILER_LAUNCHER, can keep the result). clang++ is preferred where it is installed: it does
# the check in about half of g++'s time on these Eigen-heavy headers, and it keeps the headers
# building with clang 14 as well as with g++ 12. Headers that need an optional dependency
# (io/hdf5*) are checked where that dependency is found.
find_program(GRIDSHIELD_HEADER_CHECK_CXX NAMES clang++-14 clang++)
if(NOT GRIDSHIELD_HEADER_CHECK_CXX)
  set(GRIDSHIELD_HEADER_CHECK_CXX ${CMAKE_CXX_COMPILER})
endif()

set(hc_includes -I${PROJECT_SOURCE_DIR}/include)
foreach(dep Eigen3::Eigen nlohmann_json::nlohmann_json)
  get_target_property(dirs ${dep} INTERFACE_INCLUDE_DIRECTORIES)
  foreach(d IN LISTS dirs)
    # -isystem /usr/include would break libstdc++'s #include_next of the C headers.
    if(NOT d IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES AND NOT d STREQUAL "/usr/include")
      list(APPEND hc_includes -isystem ${d})
    endif()
  endforeach()
endforeach()
set(hc_headers ${GRIDSHIELD_HEADERS})
if(TARGET gridshield::hdf5)
  file(GLOB hc_hdf5 "${PROJECT_SOURCE_DIR}/include/gridshield/io/hdf5*.hpp")
  list(APPEND hc_headers ${hc_hdf5})
  foreach(d IN LISTS HDF5_INCLUDE_DIRS)
    list(APPEND hc_includes -isystem ${d})
  endforeach()
endif()

set(hc_dir ${CMAKE_CURRENT_BINARY_DIR}/header_check)
set(hc_stamps "")
foreach(h IN LISTS hc_headers)
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR}/include ${h})
  string(MAKE_C_IDENTIFIER ${rel} id)
  set(src ${hc_dir}/${id}.cpp)
  set(stamp ${hc_dir}/${id}.o)
  file(CONFIGURE OUTPUT ${src} CONTENT "#include <${rel}>\n")
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_CXX_COMPILER_LAUNCHER} ${GRIDSHIELD_HEADER_CHECK_CXX} -std=c++20 -O0 -Wall
            -Wextra -Wno-unused-parameter ${hc_includes} -MD -MF ${stamp}.d -MT ${stamp}
            -c ${src} -o ${stamp}
    DEPENDS ${src} ${h}
    DEPFILE ${stamp}.d
    COMMENT "Header check: ${rel}"
    VERBATIM)
  list(APPEND hc_stamps ${stamp})
endforeach()
add_custom_target(gridshield_header_check ALL DEPENDS ${hc_stamps})
list(LENGTH hc_headers hc_count)
message(STATUS "gridshield: header check of ${hc_count} headers with ${GRIDSHIELD_HEADER_CHECK_CXX}")
