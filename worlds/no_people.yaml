# Thesis 4.4.2 "no people environment": a simple room with a few box and cylinder obstacles
# (Figures 4.10-4.11), used to count false positives.
name: no_people
description: "Thesis 4.4.2 simple environment without people: a 10 x 8 m room with boxes, cylinders, a table and a bin."
bounds: [-0.5, -0.5, 10.5, 8.5]
resolution: 0.05
robot:
  start: [1.5, 4.0, 0.0]
walls:
  - points: [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]]
    closed: true
obstacles:
  - {kind: box, center: [4.0, 2.0]}
  - {kind: box, center: [6.5, 5.8], size: [1.0, 1.0], yaw: 0.6}
  - {kind: cylinder, center: [5.0, 4.5]}
  - {kind: cylinder, center: [8.0, 2.8], radius: 0.35}
  - {kind: table, center: [7.8, 6.8]}
  - {kind: bin, center: [3.0, 6.8]}
  - {kind: pole, center: [6.0, 1.2]}
people: []
