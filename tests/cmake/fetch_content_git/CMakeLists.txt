# SPDX-License-Identifier: MIT
# The README's FetchContent snippet as a user writes it: GIT_REPOSITORY (here the source tree,
# which must be a git checkout; git clones a local path as it clones a URL) at GIT_TAG HEAD, the
# last commit of the checkout (uncommitted changes are not seen).
cmake_minimum_required(VERSION 3.24)
project(consumer_fetch_content_git LANGUAGES CXX)
include(FetchContent)
set(GRIDSHIELD_BUILD_EXAMPLES OFF)  # a parent's choice wins (CMP0077)
FetchContent_Declare(gridshield
  GIT_REPOSITORY ${GRIDSHIELD_SOURCE_DIR}
  GIT_TAG HEAD)
FetchContent_MakeAvailable(gridshield)
if(NOT EXISTS ${gridshield_SOURCE_DIR}/.git)
  message(FATAL_ERROR "gridshield was not cloned by git into ${gridshield_SOURCE_DIR}")
endif()
add_executable(consumer ${GRIDSHIELD_CONSUMER_SOURCE})
target_link_libraries(consumer PRIVATE gridshield::gridshield)
