# SPDX-License-Identifier: MIT
# Fresh `cmake --install` of BUILD_DIR into PREFIX (run by ctest as a fixture).
file(REMOVE_RECURSE "${PREFIX}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${PREFIX}"
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install ${BUILD_DIR} --prefix ${PREFIX} failed (${rc})")
endif()
foreach(f include/gridshield/shield/shielded_controller.hpp
          share/cmake/gridshield/gridshieldConfig.cmake
          share/cmake/gridshield/gridshieldConfigVersion.cmake
          share/gridshield/models/npcc140/npcc.raw)
  if(NOT EXISTS "${PREFIX}/${f}")
    message(FATAL_ERROR "install is missing ${f}")
  endif()
endforeach()
