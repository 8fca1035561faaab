# Paper Fig. 4: several obstacles of each kind between the start and the target.
name: multi_obstacle
size: [20.0, 20.0]
robot:
  radius: 0.2
  start: [2.0, 2.0, 0.0]
  start_jitter: [1.0, 1.0, 3.1416]
goal: {position: [18.0, 18.0], radius: 0.5}
obstacles:
  - {type: circle, center: [7.0, 6.0], radius: 1.5}
  - {type: circle, center: [12.0, 11.0], radius: 2.0}
  - {type: circle, center: [16.5, 14.5], radius: 1.0}
  - {type: box, center: [5.0, 13.0], size: [1.0, 4.0], angle: 0.3}
  - {type: box, center: [15.0, 6.0], size: [4.0, 1.0], angle: -0.4}
  - {type: polygon, points: [[10.0, 15.5], [13.0, 15.5], [11.5, 18.0]]}
  - {type: polygon, points: [[2.5, 8.0], [4.0, 7.5], [4.5, 9.0], [3.0, 9.8]]}
