# Thesis 4.2 / 4.4.1 "crowded environment": only people (standing at different distances and
# positions, Figures 4.2-4.3, plus a few walking), no obstacles but the far room walls.
name: crowded_people_only
description: "Thesis 4.4.1 crowded people-only scene: 16 standing people at 1-9 m from the robot and 6 walking, in an empty 14 x 12 m room."
bounds: [-0.5, -0.5, 14.5, 12.5]
resolution: 0.05
robot:
  start: [1.5, 6.0, 0.0]
walls:
  - points: [[0.0, 0.0], [14.0, 0.0], [14.0, 12.0], [0.0, 12.0]]
    closed: true
people:
  - {kind: standing, positions: [[3.0, 6.3], [3.5, 4.8], [4.2, 7.6]], yaw: 3.14159}
  - {kind: standing, positions: [[5.0, 5.5], [5.6, 3.6], [6.0, 8.4], [6.3, 6.6]], yaw: 2.6}
  - {kind: standing, positions: [[7.4, 4.6], [7.8, 9.6], [8.2, 7.2], [8.8, 2.8]], yaw: 3.6}
  - {kind: standing, positions: [[9.6, 5.8], [10.0, 8.8], [10.6, 3.8], [11.2, 6.8], [11.8, 10.0]], yaw: 3.14159}
  - {kind: crowd, count: 6, area: [2.5, 1.0, 13.0, 11.0], n_waypoints: 4}
