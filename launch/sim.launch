<?xml version="1.0"?>
<!-- Simulation of the TIAGo base: stage_sim_node (scan_raw, odom, tf, /clock, map, ground truth).
     Sets use_sim_time: every node started after it runs on the simulator's clock.
     The navigation server (move_base) joins with nav:=true. -->
<launch>
  <arg name="world" default="lab_group_vs_single" doc="a name in worlds/ (e.g. airport_terminal) or a yaml path"/>
  <arg name="seed" default="0" doc="random seed (people, noise)"/>
  <arg name="speedup" default="1.0" doc="real-time factor; 0 = as fast as possible"/>
  <arg name="sim_config" default="$(find social_active_perception)/config/sim.yaml" doc="sensor/robot/physics yaml"/>
  <arg name="start_paused" default="false"/>
  <arg name="nav" default="false" doc="also start nav_server_node (move_base action server)"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="social_active_perception" type="stage_sim_node" name="stage_sim" output="screen" required="true">
    <param name="world" value="$(arg world)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="speedup" value="$(arg speedup)"/>
    <param name="config" value="$(arg sim_config)"/>
    <param name="start_paused" value="$(arg start_paused)"/>
  </node>

  <include if="$(arg nav)" file="$(find social_active_perception)/launch/nav_server.launch"/>
</launch>
