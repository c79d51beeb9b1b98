# The ROS 1 node (retrace_node) and the simulator as a ROS robot (retrace_sim_robot).
# Debian 12 ships ROS 1 without catkin; its catkin-generated CMake configs need catkin (and
# rosbag's pulls in ament through pluginlib), so the libraries are found with pkg-config and the
# header-only message packages by their headers.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(RETRACE_ROS QUIET IMPORTED_TARGET roscpp tf2_ros message_filters)
endif()
set(_retrace_ros_headers
  sensor_msgs/Image.h sensor_msgs/CameraInfo.h sensor_msgs/LaserScan.h nav_msgs/Odometry.h
  nav_msgs/Path.h geometry_msgs/Twist.h std_srvs/Trigger.h visualization_msgs/MarkerArray.h
  diagnostic_msgs/DiagnosticArray.h rosgraph_msgs/Clock.h tf2_geometry_msgs/tf2_geometry_msgs.h)
set(_retrace_ros_missing "")
if(NOT RETRACE_ROS_FOUND)
  set(_retrace_ros_missing "roscpp, tf2_ros or message_filters (pkg-config)")
else()
  foreach(h ${_retrace_ros_headers})
    string(MAKE_C_IDENTIFIER "RETRACE_ROS_HAS_${h}" _var)
    find_path(${_var} ${h})
    if(NOT ${_var})
      list(APPEND _retrace_ros_missing ${h})
    endif()
  endforeach()
endif()
if(_retrace_ros_missing)
  message(STATUS "ROS 1 not found (missing ${_retrace_ros_missing}): skipping ros/ "
                 "(scripts/setup.sh --all installs the packages)")
  return()
endif()
message(STATUS "ROS 1 found (roscpp ${RETRACE_ROS_roscpp_VERSION}): building ros/")

# Bags (retrace bag import, sim record --bag) need rosbag_storage; optional.
find_library(RETRACE_ROSBAG_STORAGE rosbag_storage)
find_path(RETRACE_ROSBAG_INCLUDE rosbag/bag.h)
# rosbag's header includes pluginlib, which Debian installs in the ROS 2 layout
# (/usr/include/PKG/PKG/...), with its dependencies.
set(RETRACE_ROSBAG_EXTRA_INCLUDES "")
foreach(pkg pluginlib class_loader rcpputils rcutils ament_index_cpp)
  if(EXISTS /usr/include/${pkg}/${pkg})
    list(APPEND RETRACE_ROSBAG_EXTRA_INCLUDES /usr/include/${pkg})
  endif()
endforeach()

# The build directory is the ROS package `retrace` for roslaunch (ROS_PACKAGE_PATH=build).
configure_file(package.xml ${PROJECT_BINARY_DIR}/package.xml COPYONLY)

# ROS 1's generated message headers do not compile as C++20 (they use
# std::allocator<void>::rebind), the library needs C++20. So the units that include ROS headers
# are C++17 and reach the library only through headers valid in both (engine.hpp, the simulator's
# headers); the C++20 units are static libraries that link the library privately, so that its
# C++20 requirement does not reach the ROS units.
add_library(retrace_ros_flags INTERFACE)
target_compile_features(retrace_ros_flags INTERFACE cxx_std_17)
target_compile_options(retrace_ros_flags INTERFACE -Wall -Wextra)
target_include_directories(retrace_ros_flags INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src
                           ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(retrace_ros_flags INTERFACE Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp spdlog::spdlog
                      fmt::fmt)
if(RETRACE_SANITIZE)
  target_compile_options(retrace_ros_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(retrace_ros_flags INTERFACE -fsanitize=address,undefined)
endif()

add_library(retrace_ros_engine STATIC src/engine.cpp src/params.cpp)
target_link_libraries(retrace_ros_engine PUBLIC retrace_ros_flags PRIVATE retrace_all retrace_options)
target_compile_definitions(retrace_ros_engine PRIVATE RETRACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_library(retrace_ros STATIC src/convert.cpp src/node.cpp src/safety.cpp)
target_link_libraries(retrace_ros PUBLIC retrace_ros_engine PkgConfig::RETRACE_ROS)

add_executable(retrace_node src/node_main.cpp)
target_link_libraries(retrace_node PRIVATE retrace_ros)
set_target_properties(retrace_node PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Bags for the CLI: `retrace bag import`, `retrace sim record --bag`.
if(RETRACE_ROSBAG_STORAGE AND RETRACE_ROSBAG_INCLUDE)
  add_library(retrace_ros_bag STATIC src/bag.cpp)
  target_include_directories(retrace_ros_bag SYSTEM PRIVATE ${RETRACE_ROSBAG_EXTRA_INCLUDES})
  target_link_libraries(retrace_ros_bag PUBLIC retrace_ros_flags
                        PRIVATE retrace_ros ${RETRACE_ROSBAG_STORAGE})
  # Run directories come from the library: linked by the consumer, not compiled with its C++20.
  target_link_libraries(retrace_ros_bag INTERFACE retrace_all)
  # The CLI links it (src/cli/CMakeLists.txt): `retrace bag import`, `retrace sim record --bag`.
else()
  message(STATUS "rosbag_storage not found: no bag commands")
endif()

if(RETRACE_BUILD_TESTS)
  include(GoogleTest)
  add_executable(retrace_ros_tests tests/test_ros_convert.cpp tests/test_ros_safety.cpp)
  target_link_libraries(retrace_ros_tests PRIVATE retrace_ros GTest::gtest_main)
  gtest_discover_tests(retrace_ros_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ros)
endif()

if(RETRACE_BUILD_SIM)
  find_package(CLI11 REQUIRED)
  add_library(retrace_ros_sim STATIC src/sim_report.cpp)
  target_link_libraries(retrace_ros_sim PUBLIC retrace_ros_flags nlohmann_json::nlohmann_json
                        PRIVATE retrace_sim retrace_options)
  add_executable(retrace_sim_robot src/sim_robot.cpp)
  target_link_libraries(retrace_sim_robot PRIVATE retrace_ros retrace_ros_sim CLI11::CLI11)
  set_target_properties(retrace_sim_robot PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

  if(RETRACE_BUILD_TESTS)
    find_program(RETRACE_ROSMASTER rosmaster)
    if(RETRACE_ROSMASTER)
      add_test(NAME ros_hallway_closed_loop
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_closed_loop.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/closed-loop)
      add_test(NAME ros_pause_and_scan_dropout
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_pause_and_scan_dropout.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/scan-dropout)
      add_test(NAME ros_node_parameters
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_node_parameters.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/parameters)
      add_test(NAME ros_hallway_free_run
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_free_run.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/free-run)
      add_test(NAME ros_shutdown_paths
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_shutdown_paths.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/shutdown)
      add_test(NAME ros_fault_injection
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_fault_injection.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/faults)
      add_test(NAME ros_mission
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_mission.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/mission)
      add_test(NAME ros_late_laser
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_late_laser.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/late-laser)
      add_test(NAME ros_camera_mount
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_camera_mount.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/camera-mount)
      # One ROS graph at a time: serial, with the ros label (ctest -L ros).
      set_tests_properties(ros_hallway_closed_loop ros_pause_and_scan_dropout ros_node_parameters
                           ros_hallway_free_run ros_shutdown_paths ros_fault_injection ros_mission
                           ros_late_laser ros_camera_mount PROPERTIES
                           LABELS ros ENVIRONMENT "EGL_PLATFORM=surfaceless" TIMEOUT 400 RUN_SERIAL TRUE)
      # Whole simulated drives through a ROS graph are also `slow`: left out of .ci/run's
      # sanitizer phase (see there). The parameter checks are not.
      set_property(TEST ros_hallway_closed_loop ros_pause_and_scan_dropout ros_hallway_free_run
                   ros_shutdown_paths ros_fault_injection ros_mission ros_late_laser
                   ros_camera_mount APPEND PROPERTY LABELS slow)
    else()
      message(STATUS "rosmaster not found: the ROS closed-loop tests are not added")
    endif()
    if(TARGET retrace_ros_bag)
      add_test(NAME ros_bag_round_trip
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_bag_round_trip.sh
                       ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test-out/bag)
      set_tests_properties(ros_bag_round_trip PROPERTIES LABELS ros TIMEOUT 300
                           ENVIRONMENT "EGL_PLATFORM=surfaceless")
    endif()
  endif()
endif()
