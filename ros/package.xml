<?xml version="1.0"?>
<!-- ROS manifest. CMake copies it into the build directory, which then is the package `retrace`
     for roslaunch (ROS_PACKAGE_PATH=build): its executables retrace_node and retrace_sim_robot. -->
<package format="2">
  <name>retrace</name>
  <version>0.1.0</version>
  <description>Visual teach-and-repeat navigation on a topo-metric graph map</description>
  <maintainer email="retrace@example.org">Retrace</maintainer>
  <license>BSD-3-Clause</license>
  <depend>roscpp</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_srvs</depend>
  <depend>visualization_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>message_filters</depend>
</package>
