<?xml version="1.0"?>
<!-- retrace_node on a robot. With the Debian packages (no catkin workspace) the build directory is
     the package: ROS_PACKAGE_PATH=$PWD/build roslaunch ros/launch/retrace.launch map_path:=route.rmap
     A relative map_path (and vocabulary) is resolved against the directory roslaunch was started
     in (working_dir), not $ROS_HOME.
     Parameters not set here keep the defaults the node prints at start; any key of its config
     (e.g. repeat/planner/speed) may be added below as a <param> or in a rosparam YAML.
     clear_params: a rejected or stale parameter of an earlier launch never reaches this one. -->
<launch>
  <arg name="map_path" default="route.rmap"/>
  <arg name="working_dir" default="$(optenv PWD)"/>
  <arg name="base_frame" default="base_link"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="map_frame" default="retrace_map"/>  <!-- published as a child of odom_frame -->
  <arg name="use_depth" default="false"/>
  <arg name="config" default=""/>  <!-- optional YAML with the node's parameter tree -->
  <arg name="sim" default="false"/>  <!-- true: run on /clock (e.g. retrace_sim_robot, bags) -->
  <arg name="rviz" default="false"/>
  <!-- The robot's topics: the node reads rectified images (image_rect, D = 0 in camera_info).
       Remap them here, e.g. left_image:=/stereo/left/image_rect_color. -->
  <arg name="left_image" default="camera/left/image_rect"/>
  <arg name="left_info" default="camera/left/camera_info"/>
  <arg name="right_image" default="camera/right/image_rect"/>
  <arg name="right_info" default="camera/right/camera_info"/>
  <!-- Depth registered to the left camera: same size and intrinsics as the left image
       (depth_image_proc/register, or the driver's depth_registered topic). -->
  <arg name="depth_image" default="camera/depth_registered/image_rect"/>
  <arg name="odom" default="odom"/>
  <arg name="scan" default="scan"/>
  <arg name="cmd_vel" default="cmd_vel"/>
  <param name="/use_sim_time" value="$(arg sim)"/>

  <node pkg="retrace" type="retrace_node" name="retrace_node" output="screen" required="true"
        clear_params="true">
    <param name="map_path" value="$(arg map_path)"/>
    <param name="working_dir" value="$(arg working_dir)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="use_depth" value="$(arg use_depth)"/>
    <rosparam if="$(eval config != '')" command="load" file="$(arg config)"/>
    <remap from="camera/left/image_rect" to="$(arg left_image)"/>
    <remap from="camera/left/camera_info" to="$(arg left_info)"/>
    <remap from="camera/right/image_rect" to="$(arg right_image)"/>
    <remap from="camera/right/camera_info" to="$(arg right_info)"/>
    <remap from="camera/depth_registered/image_rect" to="$(arg depth_image)"/>
    <remap from="odom" to="$(arg odom)"/>
    <remap from="scan" to="$(arg scan)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(dirname)/../rviz/retrace.rviz"/>
</launch>
