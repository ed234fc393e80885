<?xml version="1.0"?>
<!-- Headless RViz recording against the running system (simulator or robot): record_rviz starts
     Xvfb on a free display, rviz (software OpenGL) and ffmpeg, and writes <out>/rviz.mp4, PNG
     snapshots and recording.json. duration 0 = until roslaunch shuts down (Ctrl-C: the MP4 is
     finalised, Xvfb / rviz / ffmpeg are stopped). The video starts once RViz has drawn its view.
       roslaunch social_active_perception record.launch out:=/tmp/rec duration:=60 snapshots:=10,30
       roslaunch social_active_perception record.launch fixed_frame:=odom plan_topic:=/move_base/GlobalPlanner/plan
     Empty view arguments keep rviz/active_perception.rviz's values (fixed frame map, view following
     base_footprint, 80 px/m, plan on move_base/plan). -->
<launch>
  <arg name="out" default="" doc="output folder (empty: runs/rviz-TIMESTAMP in the package)"/>
  <arg name="duration" default="0" doc="s of wall-clock time; 0 = until shutdown"/>
  <arg name="snapshots" default="" doc="comma-separated wall-clock times (s) of PNG snapshots"/>
  <arg name="fps" default="10"/>
  <arg name="size" default="1280x720"/>
  <arg name="config" default="$(find social_active_perception)/rviz/active_perception.rviz"/>
  <arg name="fixed_frame" default="" doc="RViz fixed frame (empty: the config's, map; odom works without a map; auto: map if localised within 5 s, else odom)"/>
  <arg name="target_frame" default="" doc="frame the top-down view follows (empty: the config's, base_footprint; '&lt;Fixed Frame&gt;' = a fixed view)"/>
  <arg name="center" default="" doc="view centre X,Y in m (an offset from target_frame when one is followed; empty: the config's)"/>
  <arg name="scale" default="" doc="view scale in px per m (empty: the config's)"/>
  <arg name="plan_topic" default="" doc="nav_msgs/Path shown as the planned path (empty: the config's move_base/plan; PAL: /move_base/GlobalPlanner/plan)"/>
  <arg name="required" default="false" doc="shut the whole launch down when the recording ends"/>

  <node pkg="social_active_perception" type="record_rviz" name="record_rviz" output="screen"
        required="$(arg required)"
        args="--out='$(arg out)' --duration=$(arg duration) --snapshots='$(arg snapshots)' --fps=$(arg fps) --size=$(arg size) --config='$(arg config)' --fixed-frame='$(arg fixed_frame)' --target-frame='$(arg target_frame)' --center='$(arg center)' --scale='$(arg scale)' --plan-topic='$(arg plan_topic)'"/>
</launch>
