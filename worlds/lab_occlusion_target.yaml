# Thesis 6.2 test configuration "occlusion to target" in the 7.85 m x 2.55 m test area of the
# Autonomous Robotics Laboratory (thesis 6.1, Figure 6.1 red box), bounded by white panels.
# Map frame: the test area spans x in [0, 7.85], y in [0, 2.55]; the robot starts at the left
# end looking along +x, like the reference frame of Figure 6.3.
name: lab_occlusion_target
description: "Thesis 6.2 (4) occlusion to target: a small desk hides the right leg of a standing person facing the robot."
bounds: [-0.5, -0.5, 8.35, 3.05]
resolution: 0.05
robot:
  start: [0.7, 1.275, 0.0]
walls:
  - points: [[0.0, 0.0], [7.85, 0.0], [7.85, 2.55], [0.0, 2.55]]
    closed: true
obstacles:
  - {kind: small_desk, center: [3.9, 1.57], size: [0.4, 0.6]}
people:
  - {kind: standing, position: [4.5, 1.275], yaw: 3.14159, leg_radius: 0.0666}
