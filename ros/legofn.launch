<?xml version="1.0"?>
<!-- LeGO-LOAM-FN on a robot. With ROS_PACKAGE_PATH including this folder:
       roslaunch ros/legofn.launch sensor:=rs16 points_topic:=/points_raw out:=$PWD/runs/robot
     The node saves the run folder on `rosservice call /legofn/save` and when it stops. -->
<launch>
  <arg name="sensor" default="auto"
       doc="sensor preset (rs16, vlp16, hdl32, hdl64, os1-64, ...) or YAML file; auto: from the first 3 scans"/>
  <arg name="points_topic" default="/points_raw" doc="sensor_msgs/PointCloud2 topic"/>
  <arg name="config" default="" doc="YAML file overriding the default configuration"/>
  <arg name="out" default=""
       doc="run folder (absolute path; empty: runs/ros-TIME under ROS_HOME, where roslaunch starts nodes)"/>
  <arg name="rviz" default="false" doc="also start rviz with ros/legofn.rviz"/>

  <node pkg="legofn" type="legofn_node" name="legofn" output="screen" required="true"
        args="--sensor '$(arg sensor)' --points-topic '$(arg points_topic)' --config '$(arg config)' --out '$(arg out)'"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(dirname)/legofn.rviz"/>
</launch>
