<?xml version="1.0"?>
<!-- Perception: template leg classifier (thesis ch. 4). The DR-SPAAM detector joins here (issue 4).
     Reads ~scan (LaserScan, default scan_raw) and publishes scan_likely, scan_undefined,
     points_likely, points_undefined in the same namespace. -->
<launch>
  <arg name="scan" default="scan_raw" doc="input LaserScan topic (TIAGo: /scan_raw)"/>
  <arg name="classifier_config" default="$(find social_active_perception)/config/leg_classifier.yaml"
       doc="YAML with the ~classifier parameters"/>
  <arg name="preset" default="thesis" doc="leg classifier preset: thesis | adaptive"/>

  <node pkg="social_active_perception" type="leg_classifier_node" name="leg_classifier" output="screen">
    <rosparam command="load" file="$(arg classifier_config)"/>
    <param name="classifier/preset" value="$(arg preset)"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>
</launch>
