file(GLOB RETRACE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
add_executable(retrace_bench ${RETRACE_BENCH_SOURCES})
target_link_libraries(retrace_bench PRIVATE retrace_all retrace_bvtr benchmark::benchmark_main)
get_filename_component(RETRACE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(retrace_bench PRIVATE RETRACE_SHARED_DATA="${RETRACE_SHARED_DATA}"
  RETRACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
