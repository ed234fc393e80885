<?xml version="1.0"?>
<!-- Demo (started by `make demo` / scripts/run_demo on its own roscore): a scan source and the
     perception part. source:=bag plays a real recording (its /scan remapped to scan_raw);
     source:=synthetic publishes a fixed synthetic TIAGo scan. Grows into the full simulated
     active-perception run (simulator, detector, policy, headless RViz recording). -->
<launch>
  <arg name="source" default="synthetic" doc="bag | synthetic"/>
  <arg name="bag" default="" doc="bag file to play when source:=bag"/>
  <arg name="bag_scan_topic" default="/scan" doc="LaserScan topic inside the bag"/>
  <arg name="rate" default="4.0" doc="bag playback speed factor"/>
  <arg name="preset" default="thesis" doc="leg classifier preset: thesis | adaptive"/>

  <include file="$(find social_active_perception)/launch/perception.launch">
    <arg name="scan" value="scan_raw"/>
    <arg name="preset" value="$(arg preset)"/>
  </include>

  <node if="$(eval source == 'bag')" pkg="rosbag" type="play" name="scan_player" required="false"
        args="--quiet --rate=$(arg rate) --delay=2 $(arg bag) --topics $(arg bag_scan_topic)">
    <remap from="$(arg bag_scan_topic)" to="scan_raw"/>
  </node>
  <node if="$(eval source == 'synthetic')" pkg="social_active_perception" type="synthetic_scan_node"
        name="synthetic_scan_publisher"/>
</launch>
