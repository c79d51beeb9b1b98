# The core library: no simulator, CLI or middleware dependency.
file(GLOB_RECURSE RETRACE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(retrace_core ${RETRACE_CORE_SOURCES})
add_library(retrace::core ALIAS retrace_core)
target_include_directories(retrace_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(retrace_core
  PUBLIC retrace_options Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)
set_target_properties(retrace_core PROPERTIES OUTPUT_NAME retrace)
