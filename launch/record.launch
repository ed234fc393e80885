<?xml version="1.0"?>
<!-- Headless RViz recording against the running system (simulator or robot): record_rviz starts
     Xvfb on a free display, rviz (software OpenGL) and ffmpeg, and writes <out>/rviz.mp4, PNG
     snapshots and recording.json. duration 0 = until roslaunch shuts down (Ctrl-C: the MP4 is
     finalised, Xvfb / rviz / ffmpeg are stopped).
       roslaunch social_active_perception record.launch out:=/tmp/rec duration:=60 snapshots:=10,30 -->
<launch>
  <arg name="out" default="" doc="output folder (empty: runs/rviz-TIMESTAMP in the package)"/>
  <arg name="duration" default="0" doc="s of wall-clock time; 0 = until shutdown"/>
  <arg name="snapshots" default="" doc="comma-separated wall-clock times (s) of PNG snapshots"/>
  <arg name="fps" default="10"/>
  <arg name="size" default="1280x720"/>
  <arg name="config" default="$(find social_active_perception)/rviz/active_perception.rviz"/>
  <arg name="required" default="false" doc="shut the whole launch down when the recording ends"/>

  <node pkg="social_active_perception" type="record_rviz" name="record_rviz" output="screen"
        required="$(arg required)"
        args="--out '$(arg out)' --duration $(arg duration) --snapshots '$(arg snapshots)' --fps $(arg fps) --size $(arg size) --config $(arg config)"/>
</launch>
