# Simulation navigation (nav_server_node, a move_base_msgs/MoveBaseAction server like PAL's
# move_base). Loaded into the node's private namespace. Units SI (m, rad, s). These values are
# also the defaults in code (PlannerConfig, FollowerConfig, VelocityLimits, NavServerNode).

action_name: move_base          # action namespace (relative); the plan goes to <action_name>/plan
global_frame: map               # goals are accepted here; other frames are transformed with tf2
robot_base_frame: base_footprint
odom_frame: odom
controller_frequency: 20.0      # Hz, cmd_vel rate while a goal runs
transform_tolerance: 0.5        # s, the newest map -> base_footprint must not be older
tf_timeout: 5.0                 # s without a robot pose (or goal transform) -> ABORTED
map_timeout: 5.0                # s to wait for the first map when a goal arrives -> ABORTED
scan_timeout: 0.5               # s, older scans are ignored (obstacle stop inactive, logged)
obstacle_stop: true             # use the scan to slow down / stop before obstacles ahead
odom_fallback: true             # pose = last map->odom (+) newest odom when map->base_footprint is missing
max_map_cells: 16777216         # a map with more cells (width x height) is ignored, the last good one kept (4096 x 4096)

planner:
  algorithm: astar              # astar (8-connected, octile heuristic) | dijkstra (same cost, no heuristic)
  robot_radius: 0.35            # m, inflation: TIAGo base 0.275 + 0.075 path-tracking margin (the obstacle stop sweeps 0.295)
  cost_weight: 1.0              # cost gradient near obstacles: c = 1 + w (1 - (d - r) / cost_distance)^2; 0 = off
  cost_distance: 0.5            # m beyond the inflation where the gradient fades to 0
  unknown_is_occupied: true     # -1 cells are obstacles
  prune: true                   # line-of-sight pruning of the cell path
  prune_margin: 0.1             # m of clearance beyond robot_radius a shortcut must keep
  replan_after: 1.0             # s blocked before replanning round the scan's obstacles off the map (0 = never)
  max_replans: 2                # replans per goal
  scan_obstacle_range: 3.0      # m, scan points this close to the robot are considered ...
  scan_obstacle_off_map: 0.2    # m, ... when farther than this from every map obstacle (people, unmapped objects)
  scan_obstacle_radius: 0.45    # m, such a point blocks a disc of this radius in the replan

controller:
  max_vel_x: 0.5                # m/s cruise (hard limit below: 1.0)
  max_vel_theta: 1.5707963267948966  # rad/s cruise (90 deg/s; hard limit 120 deg/s)
  lookahead_min: 0.3            # m, pure pursuit look-ahead = clip(lookahead_time * v, min, max)
  lookahead_max: 1.0            # m
  lookahead_time: 1.5           # s
  rotate_angle: 0.8726646259971648   # rad (50 deg): rotate in place when the look-ahead is further off
  k_v: 1.5                      # 1/s, linear slow-down near the goal (v <= k_v * distance)
  k_w: 2.0                      # 1/s, heading gain of in-place rotations
  decel_fraction: 0.6           # fraction of the deceleration limits the braking profiles use
  xy_tolerance: 0.1             # m, goal position tolerance
  yaw_tolerance: 0.1            # rad, goal yaw tolerance
  approach_fraction: 0.5        # start the final rotation within xy_tolerance * this
  footprint_radius: 0.275       # m, TIAGo base radius: the obstacle stop sweeps a disc of footprint_radius + side_margin
  stop_distance: 0.15           # m, the robot does not advance with less free travel than this before its disc touches a scan point
  obstacle_min_points: 2        # scan points needed in the box to count as an obstacle (one noisy return is not)
  side_margin: 0.02             # m, the swept disc's radius = footprint_radius + this
  blocked_timeout: 5.0          # s blocked (free travel < stop_distance) -> ABORTED
  scan_median_window: 5         # beams (odd, 1 = off): running median of the ranges the obstacle stop sees (drops noise outliers)
  stuck_timeout: 10.0           # s without moving stuck_distance or turning stuck_angle -> ABORTED
  stuck_distance: 0.05          # m
  stuck_angle: 0.1              # rad
  timeout: 120.0                # s per goal (0 = none) -> ABORTED
  # Slowing near people: scan points the map does not explain (people; planner/scan_obstacle_off_map)
  # cap the forward speed at people_creep_speed + decel * c / people_speed, c = their clearance to the
  # footprint, so the robot can brake to the creep speed before a person beside it steps into it.
  people_speed: 1.0             # m/s a person may step towards the robot (0 = off: obstacle stop only)
  people_creep_speed: 0.1       # m/s the robot may keep right beside a person

limits:                         # TIAGo mobile_base_controller; enforced on every published command
  v_min: -0.2                   # m/s
  v_max: 1.0                    # m/s
  w_max: 2.0943951023931953     # rad/s (120 deg/s)
  a_max: 1.0                    # m/s^2
  alpha_max: 2.0943951023931953 # rad/s^2 (120 deg/s^2)
