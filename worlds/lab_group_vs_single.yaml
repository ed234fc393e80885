# Thesis 6.2 test configuration "group vs. single target" in the 7.85 m x 2.55 m test area of the
# Autonomous Robotics Laboratory (thesis 6.1, Figure 6.1 red box), bounded by white panels.
# Map frame: the test area spans x in [0, 7.85], y in [0, 2.55]; the robot starts at the left
# end looking along +x, like the reference frame of Figure 6.3.
name: lab_group_vs_single
description: "Thesis 6.2 (2) group vs single target: a group of two people talking and one person alone."
bounds: [-0.5, -0.5, 8.35, 3.05]
resolution: 0.05
robot:
  start: [0.7, 1.275, 0.0]
walls:
  - points: [[0.0, 0.0], [7.85, 0.0], [7.85, 2.55], [0.0, 2.55]]
    closed: true
people:
  - {kind: group, positions: [[3.8, 0.75], [4.45, 0.75]], leg_radius: 0.0666}
  - {kind: standing, position: [5.9, 1.85], yaw: 3.14159, leg_radius: 0.0666}
