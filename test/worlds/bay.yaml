# Tuning scene (tests only): a bay open toward the start; the goal lies behind its back wall.
name: bay
size: [16.0, 16.0]
robot: {radius: 0.2, start: [2.0, 8.0, 0.0], start_jitter: [0.8, 2.0, 0.5]}
goal: {position: [13.5, 8.0], radius: 0.5}
obstacles:
  - {type: box, center: [10.0, 8.0], size: [0.4, 6.0]}
  - {type: box, center: [8.0, 11.0], size: [4.4, 0.4]}
  - {type: box, center: [8.0, 5.0], size: [4.4, 0.4]}
