# SPDX-License-Identifier: MIT
# CMake consumer tests (label cmake): ten-line downstream projects that build and run
# tests/cmake/consumer.cpp against gridshield the three ways a user can get it.
#  * find_package:     after `cmake --install` of this build into a temporary prefix
#                      (fixture gridshield_installed), with find_package(gridshield CONFIG);
#  * add_subdirectory: the source tree as a subdirectory;
#  * fetch_content:    FetchContent of the local checkout (SOURCE_DIR);
#  * fetch_content_git: FetchContent with GIT_REPOSITORY = this checkout at GIT_TAG HEAD, the
#                      README's snippet (only where the source tree is a git checkout; it sees
#                      the last commit, not uncommitted changes).
set(gc_src ${CMAKE_CURRENT_SOURCE_DIR})
set(gc_bin ${CMAKE_CURRENT_BINARY_DIR})
set(gc_prefix ${gc_bin}/prefix)
set(gc_common_options
  -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DCMAKE_BUILD_TYPE=Release
  -DGRIDSHIELD_CONSUMER_SOURCE=${gc_src}/consumer.cpp
  -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON)

function(gridshield_consumer_test name)
  add_test(NAME cmake_${name}
    COMMAND ${CMAKE_CTEST_COMMAND}
      --build-and-test ${gc_src}/${name} ${gc_bin}/${name}
      --build-generator ${CMAKE_GENERATOR}
      --build-makeprogram ${CMAKE_MAKE_PROGRAM}
      --build-options ${gc_common_options} ${ARGN}
      --test-command ${gc_bin}/${name}/consumer)
  set_tests_properties(cmake_${name} PROPERTIES LABELS cmake)
endfunction()

if(GRIDSHIELD_INSTALL)
  add_test(NAME cmake_install_to_prefix
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${gc_prefix}
            -P ${gc_src}/install_to_prefix.cmake)
  set_tests_properties(cmake_install_to_prefix PROPERTIES
    LABELS cmake FIXTURES_SETUP gridshield_installed)
  gridshield_consumer_test(find_package
    "-DCMAKE_PREFIX_PATH=${gc_prefix};${CMAKE_PREFIX_PATH}"
    -DGRIDSHIELD_EXPECTED_PREFIX=${gc_prefix})
  set_tests_properties(cmake_find_package PROPERTIES FIXTURES_REQUIRED gridshield_installed)
endif()
gridshield_consumer_test(add_subdirectory -DGRIDSHIELD_SOURCE_DIR=${PROJECT_SOURCE_DIR})
gridshield_consumer_test(fetch_content -DGRIDSHIELD_SOURCE_DIR=${PROJECT_SOURCE_DIR})
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  gridshield_consumer_test(fetch_content_git -DGRIDSHIELD_SOURCE_DIR=${PROJECT_SOURCE_DIR})
else()
  message(STATUS "gridshield: not a git checkout (or no git), cmake_fetch_content_git not registered")
endif()
