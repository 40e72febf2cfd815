# SPDX-License-Identifier: MIT
# Test executables are made from folders, so a new test file needs no CMake edit:
#   tests/unit/<module>/*.cpp -> test_unit_<module>   (label unit)
#   tests/<kind>/*.cpp        -> test_<kind>          (static, reference, gradcheck)
#   tests/realtime/*.cpp      -> one executable per file (each replaces operator new)
find_package(doctest REQUIRED)

# Every public header must compile on its own (stdexec/CMake's header-set check). Not in the
# sanitizer build: it compiles no test code, and the plain build already checks it.
if(NOT GRIDSHIELD_SANITIZE)
  set_target_properties(gridshield PROPERTIES VERIFY_INTERFACE_HEADER_SETS ON)
endif()

set(GRIDSHIELD_TEST_FLAGS -O2 ${GRIDSHIELD_WARNINGS})
if(GRIDSHIELD_NATIVE)
  list(APPEND GRIDSHIELD_TEST_FLAGS -march=native)
endif()
set(GRIDSHIELD_TEST_LINK_FLAGS "")
if(GRIDSHIELD_SANITIZE)
  # -O1 (it overrides the -O2 above): ASan's advice, and at -O2 the instrumented Eigen-heavy
  # tests took over 5 minutes each to compile on the 2-core CI machine.
  list(APPEND GRIDSHIELD_TEST_FLAGS -O1 -fsanitize=address,undefined -fno-omit-frame-pointer
       -fno-sanitize-recover=undefined)
  list(APPEND GRIDSHIELD_TEST_LINK_FLAGS -fsanitize=address,undefined)
endif()

# doctest's main is compiled once and shared by every test executable.
add_library(gridshield_test_main OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(gridshield_test_main PRIVATE doctest::doctest)
target_compile_options(gridshield_test_main PRIVATE ${GRIDSHIELD_TEST_FLAGS})

function(gridshield_add_test_exe name label)
  add_executable(${name} $<TARGET_OBJECTS:gridshield_test_main> ${ARGN})
  target_link_libraries(${name} PRIVATE gridshield::gridshield doctest::doctest)
  if(TARGET gridshield::hdf5)
    target_link_libraries(${name} PRIVATE gridshield::hdf5)
    target_compile_definitions(${name} PRIVATE GRIDSHIELD_HAVE_HDF5=1)
  endif()
  target_compile_options(${name} PRIVATE ${GRIDSHIELD_TEST_FLAGS})
  target_link_options(${name} PRIVATE ${GRIDSHIELD_TEST_LINK_FLAGS})
  # Tests keep GRIDSHIELD_ASSERT on even in optimised builds.
  target_compile_definitions(${name} PRIVATE
    GRIDSHIELD_ENABLE_ASSERTS=1
    GRIDSHIELD_MODELS_DIR="${GRIDSHIELD_MODELS_DIR}"
    GRIDSHIELD_TEST_DATA_DIR="${GRIDSHIELD_TEST_DATA_DIR}"
    GRIDSHIELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GRIDSHIELD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "${label}"
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()

file(GLOB GRIDSHIELD_UNIT_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS
     "${CMAKE_CURRENT_SOURCE_DIR}/unit/*")
foreach(dir IN LISTS GRIDSHIELD_UNIT_DIRS)
  if(IS_DIRECTORY ${dir})
    get_filename_component(module ${dir} NAME)
    file(GLOB srcs CONFIGURE_DEPENDS "${dir}/*.cpp")
    if(srcs)
      gridshield_add_test_exe(test_unit_${module} unit ${srcs})
    endif()
  endif()
endforeach()

foreach(kind static reference gradcheck)
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${kind}/*.cpp")
  if(srcs)
    gridshield_add_test_exe(test_${kind} ${kind} ${srcs})
  endif()
endforeach()

file(GLOB GRIDSHIELD_RT_SRCS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/realtime/*.cpp")
foreach(src IN LISTS GRIDSHIELD_RT_SRCS)
  get_filename_component(stem ${src} NAME_WE)
  gridshield_add_test_exe(realtime_${stem} realtime ${src})
  target_compile_definitions(realtime_${stem} PRIVATE EIGEN_RUNTIME_NO_MALLOC)
endforeach()

# Compiling every public header alone is part of the default build.
# (the verify target is created at generate time, so it cannot be tested for here)
if(NOT GRIDSHIELD_SANITIZE)
  add_custom_target(gridshield_header_check ALL)
  add_dependencies(gridshield_header_check gridshield_verify_interface_header_sets)
endif()

# Further test folders (cmake consumer tests, compile-fail tests, fuzz smoke runs) add
# themselves through a CMakeLists.txt of their own. The sanitizer build leaves them out: they
# build nothing of ours with its flags (the fuzz targets carry their own sanitizers).
set(GRIDSHIELD_TEST_SUBDIRS cmake compile_fail fuzz)
if(GRIDSHIELD_SANITIZE)
  set(GRIDSHIELD_TEST_SUBDIRS "")
endif()
foreach(sub ${GRIDSHIELD_TEST_SUBDIRS})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt")
    add_subdirectory(${sub})
  endif()
endforeach()
