# Thesis 6.2 test configuration "queue of targets" in the 7.85 m x 2.55 m test area of the
# Autonomous Robotics Laboratory (thesis 6.1, Figure 6.1 red box), bounded by white panels.
# Map frame: the test area spans x in [0, 7.85], y in [0, 2.55]; the robot starts at the left
# end looking along +x, like the reference frame of Figure 6.3.
name: lab_queue
description: "Thesis 6.2 (3) queue of three people (leg radius = template mean) along the robot's line of sight, slightly zig-zag, so that from the start pose the nearest person hides one leg of each of the two behind (checked in test_sim_worlds)."
bounds: [-0.5, -0.5, 8.35, 3.05]
resolution: 0.05
robot:
  start: [0.7, 1.275, 0.0]
walls:
  - points: [[0.0, 0.0], [7.85, 0.0], [7.85, 2.55], [0.0, 2.55]]
    closed: true
people:
  - {kind: queue, positions: [[3.4, 1.275], [4.1, 1.495], [4.8, 1.355]], yaw: 0.0, leg_radius: 0.0666}
