# Paper Fig. 3: one obstacle between the start and the target.
name: one_obstacle
size: [20.0, 20.0]                 # walls around [0,w] x [0,h]
robot:
  radius: 0.2
  start: [2.0, 2.0, 0.0]           # x, y, yaw
  start_jitter: [1.0, 1.0, 3.1416] # uniform +- per episode, seeded
goal: {position: [18.0, 18.0], radius: 0.5}
obstacles:
  - {type: circle, center: [10.0, 10.0], radius: 2.5}
