<?xml version="1.0"?>
<!-- Simulation navigation: nav_server_node serves the move_base action (A* on the inflated map,
     pure pursuit, obstacle stop from the scan) and drives mobile_base_controller/cmd_vel.
     On the real TIAGo PAL's move_base serves the same action instead; do not start this there. -->
<launch>
  <arg name="config" default="$(find social_active_perception)/config/navigation.yaml"
       doc="YAML with the node's private parameters"/>
  <arg name="map" default="map" doc="nav_msgs/OccupancyGrid topic (latched)"/>
  <arg name="odom" default="mobile_base_controller/odom" doc="nav_msgs/Odometry topic"/>
  <arg name="scan" default="scan_raw" doc="sensor_msgs/LaserScan for the obstacle stop"/>
  <arg name="cmd_vel" default="mobile_base_controller/cmd_vel" doc="geometry_msgs/Twist output"/>
  <arg name="algorithm" default="astar" doc="global planner: astar | dijkstra"/>

  <node pkg="social_active_perception" type="nav_server_node" name="nav_server" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <param name="planner/algorithm" value="$(arg algorithm)"/>
    <remap from="map" to="$(arg map)"/>
    <remap from="odom" to="$(arg odom)"/>
    <remap from="scan" to="$(arg scan)"/>
    <remap from="cmd_vel" to="$(arg cmd_vel)"/>
  </node>
</launch>
