# Thesis 4.4.3 "simple office with people" (after the simple office of [9], Figures 3.4, 4.12,
# 4.15): a corridor with three offices (desks, chairs, cabinets), standing and walking people.
name: simple_office
description: "Thesis 4.4.3 simple office with people: 14 x 9 m, a corridor along y = 3.5-5.5 with three offices to the north and an open-plan area to the south, furniture, 6 standing and 3 walking people."
bounds: [-0.5, -0.5, 14.5, 9.5]
resolution: 0.05
robot:
  start: [1.2, 4.5, 0.0]
walls:
  - points: [[0.0, 0.0], [14.0, 0.0], [14.0, 9.0], [0.0, 9.0]]
    closed: true
  # offices to the north (y 5.5-9), doors 1 m wide
  - [[0.0, 5.5], [2.0, 5.5]]
  - [[3.0, 5.5], [6.5, 5.5]]
  - [[7.5, 5.5], [10.0, 5.5]]
  - [[11.0, 5.5], [14.0, 5.5]]
  - [[4.7, 5.5], [4.7, 9.0]]
  - [[9.3, 5.5], [9.3, 9.0]]
  # open-plan area to the south (y 0-3.5), a half-height partition with two openings
  - [[0.0, 3.5], [3.5, 3.5]]
  - [[5.0, 3.5], [9.5, 3.5]]
  - [[11.0, 3.5], [14.0, 3.5]]
obstacles:
  - {kind: desk, center: [2.3, 8.3]}
  - {kind: chair, center: [2.3, 7.5]}
  - {kind: cabinet, center: [0.5, 6.2], yaw: 1.5708}
  - {kind: desk, center: [7.0, 8.3]}
  - {kind: chair, center: [6.6, 7.5]}
  - {kind: plant, center: [8.8, 6.0]}
  - {kind: table, center: [11.8, 7.6]}
  - {kind: chair, center: [11.0, 7.6]}
  - {kind: chair, center: [12.6, 7.6]}
  - {kind: desk, center: [2.0, 1.2]}
  - {kind: desk, center: [6.0, 1.2]}
  - {kind: desk, center: [10.0, 1.2]}
  - {kind: chair, center: [2.0, 2.0]}
  - {kind: chair, center: [6.0, 2.0]}
  - {kind: bin, center: [13.4, 3.0]}
people:
  - {kind: standing, position: [3.4, 7.4], yaw: -1.2}
  - {kind: group, positions: [[11.2, 6.4], [12.2, 6.5]]}
  - {kind: standing, position: [8.0, 2.3], yaw: 3.0}
  - {kind: standing, position: [12.5, 1.5], yaw: 2.4}
  - {kind: standing, position: [7.0, 4.1], yaw: 1.57}
  - {kind: walking, waypoints: [[2.5, 4.2], [12.5, 4.2], [12.5, 4.9], [2.5, 4.9]]}
  - {kind: walking, waypoints: [[10.3, 4.5], [10.3, 2.4], [4.3, 2.4], [4.3, 4.5]]}
  - {kind: walking, waypoints: [[13.0, 4.6], [7.0, 4.6], [7.0, 7.2], [7.0, 4.6]]}
