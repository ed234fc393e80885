# Thesis 6.2 test configuration "occlusion to object" in the 7.85 m x 2.55 m test area of the
# Autonomous Robotics Laboratory (thesis 6.1, Figure 6.1 red box), bounded by white panels.
# Map frame: the test area spans x in [0, 7.85], y in [0, 2.55]; the robot starts at the left
# end looking along +x, like the reference frame of Figure 6.3.
name: lab_occlusion_object
description: "Thesis 6.2 (5) occlusion to object: the small desk with a pole next to it, no people (the pole must end up a true negative)."
bounds: [-0.5, -0.5, 8.35, 3.05]
resolution: 0.05
robot:
  start: [0.7, 1.275, 0.0]
walls:
  - points: [[0.0, 0.0], [7.85, 0.0], [7.85, 2.55], [0.0, 2.55]]
    closed: true
obstacles:
  - {kind: small_desk, center: [3.9, 1.57], size: [0.4, 0.6]}
  - {kind: pole, center: [4.5, 1.2]}
people: []
