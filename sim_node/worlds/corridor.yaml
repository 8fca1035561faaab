# A narrow L-shaped corridor, 1.5 m wide (robot diameter 0.4 m): east along the bottom, then a
# left turn north to the goal. Everything else is solid.
name: corridor
size: [20.0, 20.0]
robot:
  radius: 0.2
  start: [1.0, 1.75, 0.0]
  start_jitter: [0.3, 0.2, 0.3]
goal: {position: [16.75, 18.5], radius: 0.5}
obstacles:
  - {type: box, center: [8.75, 0.5], size: [17.5, 1.0]}    # below the east leg (y < 1.0)
  - {type: box, center: [8.0, 11.25], size: [16.0, 17.5]}  # inside of the L: x < 16, y > 2.5
  - {type: box, center: [18.75, 10.0], size: [2.5, 20.0]}  # outside of the L: x > 17.5
