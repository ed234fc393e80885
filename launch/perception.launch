<?xml version="1.0"?>
<!-- Perception (thesis ch. 4): template leg classifier + the perception pipeline (config/perception.yaml).
     The classifier reads ~scan (LaserScan, default scan_raw) and publishes scan_likely, scan_undefined,
     points_likely, points_undefined (preset `preset`: the points the policy and RViz use). dr_spaam_node
     reads the same raw scan and runs the pipeline named by `pipeline` (the one the experiments and
     detect_bag / evaluate_detector measure; a hybrid pipeline computes scan_likely itself) and publishes
     detections (DetectedPeople), dr_spaam_detections (PoseArray), dr_spaam_rviz (Marker), all in the
     same namespace; a pipeline with the tracker (e.g. pipeline:=dr_spaam+track hybrid:=false) also
     people_tracked (TrackedPeople, in fixed_frame) and people_tracked_rviz (MarkerArray). -->
<launch>
  <arg name="scan" default="scan_raw" doc="input LaserScan topic (TIAGo: /scan_raw)"/>
  <arg name="classifier_config" default="$(find social_active_perception)/config/leg_classifier.yaml"
       doc="YAML with the ~classifier parameters"/>
  <arg name="preset" default="thesis"
       doc="leg classifier preset of leg_classifier_node: thesis | adaptive | denoised | approach (leg_classifier.PRESETS; overrides config/leg_classifier.yaml's preset)"/>
  <arg name="detector" default="true" doc="start the detector node (dr_spaam_node, the perception pipeline)"/>
  <arg name="pipeline" default=""
       doc="config/perception.yaml pipeline of the detector node ('' = the YAML's default); ignored with hybrid:=true"/>
  <arg name="hybrid" default="true"
       doc="the thesis' hybrid: true = pipeline hybrid_PRESET (the network on scan_likely of `preset`), false = `pipeline`"/>
  <arg name="checkpoint" default="" doc="detector checkpoint (relative to the package, or absolute); '' = the pipeline's"/>
  <arg name="conf_thresh" default="" doc="minimum confidence of a published detection; '' = the pipeline's (thesis 0.35)"/>
  <arg name="static_scene" default="false"
       doc="pipeline option: true = scale confidences down on static scene (occupancy-age grid in odom from tf; a person standing still 2 s becomes scene too); false = the pipeline's own (on only for +static)"/>
  <arg name="fixed_frame" default="odom"
       doc="fixed frame of the static scene and the tracker (tf fixed_frame &lt;- scan frame at the scan stamp); people_tracked is published in it"/>
  <arg name="veto_preset" default=""
       doc="pipeline option: a leg classifier preset whose groups longer than 1 m (walls) veto detections (late fusion, docs/RESULTS.md veto_*); empty = the pipeline's fusion"/>
  <arg name="respawn" default="false" doc="restart the perception nodes if they die"/>

  <node pkg="social_active_perception" type="leg_classifier_node" name="leg_classifier" output="screen"
        respawn="$(arg respawn)">
    <rosparam command="load" file="$(arg classifier_config)"/>
    <param name="classifier/preset" value="$(arg preset)"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>

  <node if="$(arg detector)" pkg="social_active_perception" type="dr_spaam_node" name="dr_spaam" output="screen"
        respawn="$(arg respawn)" respawn_delay="1">
    <param name="pipeline" value="$(eval ('hybrid_' + arg('preset')) if arg('hybrid') else arg('pipeline'))" type="str"/>
    <param if="$(eval arg('checkpoint') != '')" name="checkpoint" value="$(arg checkpoint)" type="str"/>
    <param if="$(eval arg('conf_thresh') != '')" name="conf_thresh" value="$(arg conf_thresh)" type="double"/>
    <param if="$(arg static_scene)" name="static_scene" value="true"/>
    <param name="fixed_frame" value="$(arg fixed_frame)" type="str"/>
    <param name="veto_preset" value="$(arg veto_preset)" type="str"/>
    <remap from="scan" to="$(arg scan)"/>
  </node>
</launch>
