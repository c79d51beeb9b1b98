# Every teach-and-repeat method by name (ours, its ablations, the baselines): what the closed
# loop and the bench run.
add_library(retrace_methods registry.cpp)
add_library(retrace::methods ALIAS retrace_methods)
target_include_directories(retrace_methods PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(retrace_methods PUBLIC retrace_core retrace_bvtr)
