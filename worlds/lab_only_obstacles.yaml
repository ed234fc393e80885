# Thesis 6.2 test configuration "only obstacles" in the 7.85 m x 2.55 m test area of the
# Autonomous Robotics Laboratory (thesis 6.1, Figure 6.1 red box), bounded by white panels.
# Map frame: the test area spans x in [0, 7.85], y in [0, 2.55]; the robot starts at the left
# end looking along +x, like the reference frame of Figure 6.3.
name: lab_only_obstacles
description: "Thesis 6.2 (1) only obstacles: bin, small desk, pole and two cones, no people."
bounds: [-0.5, -0.5, 8.35, 3.05]
resolution: 0.05
robot:
  start: [0.7, 1.275, 0.0]
walls:
  - points: [[0.0, 0.0], [7.85, 0.0], [7.85, 2.55], [0.0, 2.55]]
    closed: true
obstacles:
  - {kind: bin, center: [2.6, 0.55]}
  - {kind: cone, center: [3.5, 1.95]}
  - {kind: small_desk, center: [4.6, 1.55], size: [0.4, 0.6]}
  - {kind: pole, center: [5.5, 0.75]}
  - {kind: cone, center: [6.7, 1.5]}
people: []
