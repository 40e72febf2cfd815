# SPDX-License-Identifier: MIT
# Every benchmarks/bench_*.cpp is one Google Benchmark executable (bin/bench/bench_x).
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
file(GLOB GRIDSHIELD_BENCH_SRCS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
foreach(src IN LISTS GRIDSHIELD_BENCH_SRCS)
  get_filename_component(stem ${src} NAME_WE)
  add_executable(${stem} ${src})
  target_link_libraries(${stem} PRIVATE gridshield::gridshield benchmark::benchmark
                        Threads::Threads)
  target_include_directories(${stem} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${stem} PRIVATE ${GRIDSHIELD_FAST_FLAGS} ${GRIDSHIELD_WARNINGS})
  target_compile_definitions(${stem} PRIVATE NDEBUG
    GRIDSHIELD_MODELS_DIR="${GRIDSHIELD_MODELS_DIR}"
    GRIDSHIELD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${stem} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin/bench)
endforeach()
