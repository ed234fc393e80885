# Thesis 5.9 "Simulated World": the airport terminal used for policy learning (Figure 5.39).
# A 50 x 30 m hall (map frame, origin at the south-west corner): check-in counters with queues
# along the north wall, an info point, vending machines on the east wall, benches (chairs) with
# people waiting next to them, a queue at the elevator in the west wall, family / friend groups
# (standing and walking), single people walking between random waypoints (social force model),
# and a private staff room in the south-east corner. 48 moving agents, 95 people in all.
name: airport_terminal
description: "Thesis 5.9 airport terminal: 50 x 30 m hall, check-in rows with queues, info point, vending machines, benches with waiting people, elevator queue, family/friend groups, 48 walking agents, a private room."
bounds: [-1.0, -1.0, 51.0, 31.0]
resolution: 0.05
robot:
  start: [24.0, 11.0, 0.0]
walls:
  - points: [[0.0, 0.0], [50.0, 0.0], [50.0, 30.0], [0.0, 30.0]]
    closed: true
  # private room (staff only), south-east corner, door at x 44-45.5
  - [[38.0, 0.0], [38.0, 6.0], [44.0, 6.0]]
  - [[45.5, 6.0], [50.0, 6.0]]
  # elevator shaft niche in the west wall
  - [[0.0, 13.8], [1.2, 13.8], [1.2, 14.4]]
  - [[1.2, 15.6], [1.2, 16.2], [0.0, 16.2]]
obstacles:
  # check-in islands (north): counters with a bag belt, and queue barriers
  - {kind: counter, center: [8.0, 27.0], size: [6.0, 0.8]}
  - {kind: counter, center: [20.0, 27.0], size: [6.0, 0.8]}
  - {kind: counter, center: [32.0, 27.0], size: [6.0, 0.8]}
  - {kind: box, center: [6.6, 23.6], size: [0.1, 4.0]}
  - {kind: box, center: [18.6, 23.6], size: [0.1, 4.0]}
  - {kind: box, center: [30.6, 23.6], size: [0.1, 4.0]}
  # info point
  - {kind: counter, center: [40.0, 15.0], size: [2.4, 1.0]}
  # vending machines on the east wall
  - {kind: vending_machine, center: [49.5, 9.0], size: [0.8, 0.9]}
  - {kind: vending_machine, center: [49.5, 10.2], size: [0.8, 0.9]}
  - {kind: vending_machine, center: [49.5, 11.4], size: [0.8, 0.9]}
  # benches of the waiting area
  - {kind: bench, center: [10.0, 7.0], size: [3.0, 0.5]}
  - {kind: bench, center: [10.0, 9.5], size: [3.0, 0.5]}
  - {kind: bench, center: [16.0, 7.0], size: [3.0, 0.5]}
  - {kind: bench, center: [16.0, 9.5], size: [3.0, 0.5]}
  # pillars, plants, bins
  - {kind: pillar, center: [14.0, 18.0]}
  - {kind: pillar, center: [26.0, 18.0]}
  - {kind: pillar, center: [38.0, 21.0]}
  - {kind: pillar, center: [30.0, 5.0]}
  - {kind: plant, center: [2.0, 2.0]}
  - {kind: plant, center: [36.5, 1.5]}
  - {kind: bin, center: [22.0, 3.0]}
  - {kind: bin, center: [44.0, 20.0]}
  - {kind: cone, center: [34.0, 12.0]}
  # private room furniture
  - {kind: table, center: [43.0, 3.0]}
  - {kind: cabinet, center: [49.5, 2.0], yaw: 1.5708}
people:
  # check-in: staff behind each counter, a queue of five in front of each
  - {kind: standing, positions: [[8.0, 28.2], [20.0, 28.2], [32.0, 28.2]], yaw: -1.5708}
  - {kind: queue, positions: [[7.4, 25.6], [7.4, 24.9], [7.4, 24.2], [7.5, 23.5], [7.3, 22.8]], yaw: 1.5708}
  - {kind: queue, positions: [[19.4, 25.6], [19.4, 24.9], [19.5, 24.2], [19.3, 23.5]], yaw: 1.5708}
  - {kind: queue, positions: [[31.4, 25.6], [31.4, 24.9], [31.4, 24.2], [31.5, 23.5], [31.4, 22.8], [31.3, 22.1]], yaw: 1.5708}
  # info point: the operator and two people waiting
  - {kind: standing, position: [40.0, 16.0], yaw: -1.5708}
  - {kind: queue, positions: [[40.0, 13.8], [40.1, 13.1]], yaw: 1.5708}
  # vending machines: people buying something
  - {kind: standing, positions: [[48.4, 9.0], [48.5, 11.4]], yaw: 0.0}
  # waiting area: people standing next to the benches
  - {kind: standing, positions: [[8.0, 8.25], [12.3, 8.3], [14.2, 10.4], [17.8, 6.1]], yaw: 0.5}
  - {kind: group, center: [13.0, 12.5], count: 3}
  # elevator queue (facing the elevator door at x = 1.2)
  - {kind: queue, positions: [[2.0, 15.0], [2.7, 15.05], [3.4, 14.95], [4.1, 15.1], [4.8, 15.0]], yaw: 3.14159}
  # families / friends talking
  - {kind: group, center: [24.0, 15.5], count: 3}
  - {kind: group, center: [33.0, 8.5], count: 4}
  - {kind: group, positions: [[21.0, 21.0], [21.7, 21.2]]}
  - {kind: group, center: [44.0, 25.0], count: 2, radius: 0.4}
  # the private room: an employee
  - {kind: standing, position: [41.5, 3.0], yaw: 0.0}
  # families / friends walking together (groups keep together)
  - {kind: walking, group_size: 3, waypoints: [[5.0, 19.0], [36.0, 19.0], [36.0, 12.5], [5.0, 12.5]]}
  - {kind: walking, group_size: 2, waypoints: [[46.0, 28.0], [46.0, 8.0], [28.0, 8.0], [28.0, 28.0]], spacing: 0.7}
  - {kind: walking, group_size: 2, waypoints: [[3.0, 4.0], [35.0, 4.0], [35.0, 2.0], [3.0, 2.0]], spacing: 0.7}
  # a few singles with fixed routes (to the check-in, the info point, the private room)
  - {kind: walking, waypoints: [[12.0, 14.0], [12.0, 21.0], [25.0, 21.0]]}
  - {kind: walking, waypoints: [[44.7, 4.0], [44.7, 9.0], [38.0, 13.0], [44.7, 9.0]]}
  - {kind: walking, waypoints: [[24.0, 24.0], [24.0, 13.0]], loop: true}
  # single people walking around the hall
  - {kind: crowd, count: 38, area: [2.0, 2.0, 48.0, 22.0], n_waypoints: 4}
