<?xml version="1.0"?>
<!-- The real TIAGo / TIAGo++: perception (leg classifier + detector) and the active-perception
     policy on the robot's own topics. No simulator and no nav_server: the robot's driver publishes
     /scan_raw, /mobile_base_controller/odom and tf; PAL's localisation publishes /map and
     map -> odom; PAL's move_base serves the /move_base action. (launch/fake_tiago.launch stands in
     for all of them on a machine without a robot.)
       roslaunch social_active_perception tiago.launch dry_run:=true           (perceive + decide only)
       roslaunch social_active_perception tiago.launch rviz:=true              (also RViz on this display)
       roslaunch social_active_perception tiago.launch record:=true record_out:=/tmp/run1   (headless MP4)
       roslaunch social_active_perception tiago.launch dry_run:=true pipeline:=geometric    (the floor)
     Nodes: leg_classifier (scan -> scan_likely, scan_undefined, points_likely, points_undefined),
     the detector (perception.launch: detections of the config/perception.yaml pipeline `pipeline`), active_perception_policy (policy/decision,
     policy/goal, policy/clusters, policy/memory, policy/status; goals to move_base unless dry_run,
     and only when policy/goal_safety.py allows; policy/pause pauses). -->
<launch>
  <arg name="scan" default="/scan_raw" doc="the base laser (TIAGo: /scan_raw, Listing 5.1)"/>
  <arg name="odom" default="/mobile_base_controller/odom" doc="wheel odometry (the policy itself uses tf map -> base_footprint)"/>
  <arg name="map" default="/map" doc="OccupancyGrid of PAL's localisation (map_server, latched)"/>
  <arg name="move_base" default="/move_base" doc="PAL's move_base action"/>
  <arg name="scenario" default="DISCOVER" doc="DISCOVER | DANGER (thesis Eq 5.8)"/>
  <arg name="policy" default="deterministic" doc="deterministic | learned | dqn (with model)"/>
  <arg name="model" default="" doc="checkpoint of policy learned | dqn"/>
  <arg name="preset" default="social_confirm_auto"
       doc="config/policy.yaml preset (default: the recommended one of config/experiments.yaml, chosen on the tune range): social_confirm_auto | social (Table 5.23 distances + map-aware goals: goals land in free, reachable space of PAL's map) | thesis_examples | table_5_23 | social_confirm_auto | ..."/>

  <!-- Perception. The detector (dr_spaam_node) runs ONE pipeline of config/perception.yaml, named by
       `pipeline`; '' = that file's `default:` (the recommended pipeline, whichever it names), so the
       robot runs what the evaluation recommends without an edit here. The leg classifier's preset
       `classifier_preset` gives the LIKELY / UNDEFINED clouds (points_likely / points_undefined) the
       policy and RViz use. The floor (README TIAGo section): pipeline:=geometric (no learning), or
       classifier_preset:=approach (the default) with pipeline:=dr_spaam (DR-SPAAM on the raw scan).
       The thesis' hybrid is pipeline:=thesis (or hybrid_<classifier preset>); the thesis classifier
       preset's 0.01 m grouping finds no leg beyond ~2 m with TIAGo's 1/3 deg beams. -->
  <arg name="pipeline" default=""
       doc="config/perception.yaml pipeline of the detector (dr_spaam_node ~pipeline): '' = the YAML's default | dr_spaam | drow3 | thesis | leg_pairs | geometric | hybrid_PRESET | gated_PRESET | veto_PRESET | template_PRESET"/>
  <arg name="classifier_preset" default="approach" doc="leg_classifier_node preset (the LIKELY / UNDEFINED clouds): approach | thesis | adaptive | denoised (leg_classifier.PRESETS)"/>
  <arg name="detector" default="true" doc="start the detector node (false: only the leg classifier's clouds)"/>
  <!-- Overrides of single keys of the pipeline ('' = the pipeline's own value). Kept for old command
       lines; prefer a named pipeline. hybrid:=true = pipeline:=hybrid_<classifier_preset>. -->
  <arg name="hybrid" default="false" doc="legacy: true = pipeline hybrid_CLASSIFIER_PRESET (the network on the classifier's scan_likely); overrides `pipeline`"/>
  <arg name="checkpoint" default="" doc="override: detector checkpoint (relative to the package, or absolute); '' = the pipeline's"/>
  <arg name="conf_thresh" default="" doc="override: minimum confidence of a published detection and of the policy's people; '' = the pipeline's (the policy: 0.35)"/>
  <arg name="static_scene" default="false" doc="override: true = scale confidences down on static scene; false = the pipeline's own"/>
  <arg name="veto_preset" default="" doc="override: leg classifier preset whose long groups veto detections (late fusion); '' = the pipeline's fusion"/>

  <arg name="dry_run" default="false" doc="only perceive and publish decisions: no goal is sent to move_base"/>
  <arg name="max_actions" default="20"/>
  <arg name="max_time" default="600.0" doc="s"/>
  <arg name="log_file" default="" doc="JSON-lines step log of the policy (empty: none)"/>
  <arg name="leg_footprint" default="true" doc="the policy reads the raw scan for the outline of the people's legs (footprint veto of config/policy.yaml confirmation)"/>
  <!-- Goal safety (policy/goal_safety.py; policy_node's ~parameters of the same names) -->
  <arg name="require_map" default="true" doc="no goal before a map arrived on the map topic"/>
  <arg name="max_scan_age" default="0.5" doc="s: no goal when the newest scan (and classified scan) is older"/>
  <arg name="max_tf_age" default="1.0" doc="s: no goal when tf map -> base_footprint is older"/>
  <arg name="max_position_std" default="0.0" doc="m: > 0 also requires /amcl_pose with sqrt(max(var_x, var_y)) below it (0 = off)"/>
  <arg name="max_aborts" default="5" doc="navigation failures in a row (back-off 2, 4, 8, ... s between) that stop the goals"/>
  <arg name="result_timeout" default="60.0" doc="s: a goal without a result is cancelled"/>
  <arg name="pause_topic" default="policy/pause" doc="std_msgs/Bool, true = pause (cancels the active goal), false = resume; e.g. the robot's e-stop state"/>

  <!-- RViz -->
  <arg name="rviz" default="false" doc="start RViz with rviz/active_perception.rviz on $DISPLAY"/>
  <arg name="record" default="false" doc="record RViz headlessly (record_rviz: Xvfb + ffmpeg) until shutdown"/>
  <arg name="record_out" default="" doc="folder of the recording (empty: runs/rviz-TIMESTAMP in the package)"/>
  <arg name="fixed_frame" default="auto" doc="RViz fixed frame; auto: map if tf map -> base_footprint is fresh within 5 s of RViz's start (localised), else odom (rviz_fixed_frame)"/>
  <arg name="plan_topic" default="/move_base/GlobalPlanner/plan" doc="nav_msgs/Path of the planner shown in RViz (PAL's global planner)"/>
  <arg name="footprint_diameter" default="0.55" doc="m, TIAGo base footprint (radius 0.275 m) drawn in RViz"/>
  <arg name="use_sim_time" default="false" doc="true only to replay a bag with --clock or to try this file on the simulator"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <include file="$(find social_active_perception)/launch/perception.launch">
    <arg name="scan" value="$(arg scan)"/>
    <arg name="preset" value="$(arg classifier_preset)"/>
    <arg name="detector" value="$(arg detector)"/>
    <arg name="pipeline" value="$(arg pipeline)"/>
    <arg name="hybrid" value="$(arg hybrid)"/>
    <arg name="checkpoint" value="$(arg checkpoint)"/>
    <arg name="conf_thresh" value="$(arg conf_thresh)"/>
    <arg name="static_scene" value="$(arg static_scene)"/>
    <arg name="veto_preset" value="$(arg veto_preset)"/>
  </include>

  <node pkg="social_active_perception" type="policy_node" name="active_perception_policy" output="screen">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="policy" value="$(arg policy)"/>
    <param name="model" value="$(arg model)" type="str"/>
    <param name="preset" value="$(arg preset)"/>
    <param name="dry_run" value="$(arg dry_run)"/>
    <param name="max_actions" value="$(arg max_actions)"/>
    <param name="max_time" value="$(arg max_time)"/>
    <param if="$(eval arg('conf_thresh') != '')" name="conf_thresh" value="$(arg conf_thresh)" type="double"/>
    <param name="log_file" value="$(arg log_file)" type="str"/>
    <param name="map_frame" value="map"/>
    <param name="base_frame" value="base_footprint"/>
    <param name="move_base_action" value="$(arg move_base)"/>
    <param name="leg_footprint" value="$(arg leg_footprint)"/>
    <param name="require_map" value="$(arg require_map)"/>
    <param name="max_scan_age" value="$(arg max_scan_age)"/>
    <param name="max_tf_age" value="$(arg max_tf_age)"/>
    <param name="max_position_std" value="$(arg max_position_std)"/>
    <param name="max_aborts" value="$(arg max_aborts)"/>
    <param name="result_timeout" value="$(arg result_timeout)"/>
    <remap from="scan" to="$(arg scan)"/>
    <remap from="map" to="$(arg map)"/>
    <remap from="odom" to="$(arg odom)"/>
    <remap from="policy/pause" to="$(arg pause_topic)"/>
  </node>

  <!-- RViz on the workstation's display, with the footprint disc (a latched, frame-locked Marker) -->
  <group if="$(arg rviz)">
    <node pkg="social_active_perception" type="rviz_fixed_frame" name="rviz"
          args="--frame $(arg fixed_frame) -- -d $(find social_active_perception)/rviz/active_perception.rviz">
      <remap from="move_base/plan" to="$(arg plan_topic)"/>
    </node>
    <node pkg="rostopic" type="rostopic" name="rviz_footprint"
          args="pub -l footprint_marker visualization_msgs/Marker '{header: {frame_id: base_footprint}, ns: footprint, id: 0, type: 3, action: 0, pose: {position: {z: -0.05}, orientation: {w: 1.0}}, scale: {x: $(arg footprint_diameter), y: $(arg footprint_diameter), z: 0.02}, color: {r: 1.0, g: 0.65, b: 0.0, a: 0.45}, frame_locked: true}'"/>
  </group>

  <!-- Headless recording (publishes its own footprint marker) -->
  <include if="$(arg record)" file="$(find social_active_perception)/launch/record.launch">
    <arg name="out" value="$(arg record_out)"/>
    <arg name="fixed_frame" value="$(arg fixed_frame)"/>
    <arg name="plan_topic" value="$(arg plan_topic)"/>
  </include>
</launch>
