# Tuning scene (tests only): a wall across the room with one off-axis gap of 1.4 m.
name: gap_wall
size: [16.0, 16.0]
robot: {radius: 0.2, start: [3.0, 8.0, 0.0], start_jitter: [1.0, 2.0, 3.14]}
goal: {position: [13.0, 8.0], radius: 0.5}
obstacles:
  - {type: box, center: [8.0, 5.3], size: [0.4, 10.6]}
  - {type: box, center: [8.0, 14.0], size: [0.4, 4.0]}
