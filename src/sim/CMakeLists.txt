# The MuJoCo simulator: worlds from scenarios, robot, sensors, scripted operator, closed loop.
file(GLOB RETRACE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(retrace_sim ${RETRACE_SIM_SOURCES})
target_include_directories(retrace_sim PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(retrace_sim PUBLIC retrace_all retrace_methods mujoco::mujoco PRIVATE EGL)
