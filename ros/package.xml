<?xml version="1.0"?>
<!-- Makes this folder a ROS package named legofn, so that roslaunch finds legofn_node here
     (export ROS_PACKAGE_PATH=<repository>/ros:$ROS_PACKAGE_PATH). Nothing is built. -->
<package format="2">
  <name>legofn</name>
  <version>0.1.0</version>
  <description>LeGO-LOAM-FN live SLAM node (legofn ros)</description>
  <maintainer email="legofn@example.org">LeGO-LOAM-FN</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>rospy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
</package>
