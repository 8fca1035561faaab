# Held-out (never tuned on): a small serpentine maze in a 12 x 12 m room. Three corridors about
# 3.6 m wide, joined at alternating ends, with a dead-end pocket in the middle corridor: the
# goal is straight ahead of the start through two walls, and the way there is about three
# times the straight line.
name: maze
size: [12.0, 12.0]
robot:
  radius: 0.2
  start: [2.0, 2.0, 0.785]
  start_jitter: [0.8, 0.8, 0.5]
goal: {position: [9.5, 10.0], radius: 0.5}
obstacles:
  - {type: box, center: [4.5, 4.0], size: [9.0, 0.3]}     # lower wall, open at its east end
  - {type: box, center: [7.5, 8.0], size: [9.0, 0.3]}     # upper wall, open at its west end
  - {type: box, center: [6.0, 6.6], size: [0.3, 2.8]}     # pocket: hangs from the upper wall
