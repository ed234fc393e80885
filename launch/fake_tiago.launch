<?xml version="1.0"?>
<!-- A fake TIAGo (scripts/fake_tiago_node, ros/fake_tiago.py) standing in for the robot's driver,
     localisation and move_base on this machine: /scan_raw (TiM571 +-110 deg, 15 Hz) of a walled room
     with three standing people at 2, 3 and 5 m, tf map -> odom -> base_footprint -> base_laser_link,
     a latched /map, /mobile_base_controller/odom and a scriptable /move_base action.
       roslaunch social_active_perception fake_tiago.launch
       roslaunch social_active_perception tiago.launch dry_run:=true        (in a second shell)
     At run time: rostopic pub -1 /fake_tiago/move_base_mode std_msgs/String abort   (succeed | abort | hang | reject)
                  rostopic pub -1 /fake_tiago/scan_enabled std_msgs/Bool false       (stop the laser)
                  rostopic pub -1 /fake_tiago/tf_enabled std_msgs/Bool false         (stop /tf)
                  rostopic pub -1 /fake_tiago/localised std_msgs/Bool false          (stop map -> odom) -->
<launch>
  <arg name="publish_map" default="true" doc="publish a latched /map of the room"/>
  <arg name="move_base_mode" default="succeed" doc="succeed | abort | hang | reject"/>
  <arg name="move_base_delay" default="1.0" doc="s from accepting a goal to its end"/>
  <arg name="teleport" default="true" doc="put the robot at a goal that succeeds"/>
  <arg name="tf_delay" default="0.0" doc="s: stamp /tf this much in the past (a stale tf)"/>
  <arg name="localised" default="true" doc="publish tf map -> odom (false: as before AMCL is initialised)"/>
  <arg name="noise_sigma" default="0.01" doc="m, range noise"/>
  <arg name="amcl_pose_std" default="0.0" doc="m; > 0: also publish /amcl_pose with this std"/>
  <arg name="seed" default="0"/>

  <node pkg="social_active_perception" type="fake_tiago_node" name="fake_tiago" output="screen">
    <param name="publish_map" value="$(arg publish_map)"/>
    <param name="move_base_mode" value="$(arg move_base_mode)"/>
    <param name="move_base_delay" value="$(arg move_base_delay)"/>
    <param name="teleport" value="$(arg teleport)"/>
    <param name="tf_delay" value="$(arg tf_delay)"/>
    <param name="localised" value="$(arg localised)"/>
    <param name="noise_sigma" value="$(arg noise_sigma)"/>
    <param name="amcl_pose_std" value="$(arg amcl_pose_std)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>
</launch>
