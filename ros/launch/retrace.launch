<?xml version="1.0"?>
<!-- retrace_node on a robot. With the Debian packages (no catkin workspace) the build directory is
     the package: ROS_PACKAGE_PATH=$PWD/build roslaunch ros/launch/retrace.launch map_path:=route.rmap
     Parameters not set here keep the defaults the node prints at start; any key of its config
     (e.g. repeat/planner/speed) may be added below as a <param> or in a rosparam YAML. -->
<launch>
  <arg name="map_path" default="route.rmap"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="use_depth" default="false"/>
  <arg name="config" default=""/>  <!-- optional YAML with the node's parameter tree -->
  <arg name="sim" default="false"/>  <!-- true: run on /clock (e.g. retrace_sim_robot, bags) -->
  <arg name="rviz" default="false"/>
  <param name="/use_sim_time" value="$(arg sim)"/>

  <node pkg="retrace" type="retrace_node" name="retrace_node" output="screen" required="true">
    <param name="map_path" value="$(arg map_path)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="use_depth" value="$(arg use_depth)"/>
    <rosparam if="$(eval config != '')" command="load" file="$(arg config)"/>
    <!-- Topics (remap to the robot's): -->
    <remap from="camera/left/image_raw" to="camera/left/image_raw"/>
    <remap from="camera/left/camera_info" to="camera/left/camera_info"/>
    <remap from="camera/right/image_raw" to="camera/right/image_raw"/>
    <remap from="camera/right/camera_info" to="camera/right/camera_info"/>
    <remap from="camera/depth/image_raw" to="camera/depth/image_raw"/>
    <remap from="odom" to="odom"/>
    <remap from="scan" to="scan"/>
    <remap from="cmd_vel" to="cmd_vel"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(dirname)/../rviz/retrace.rviz"/>
</launch>
