# Tuning maze (tests only): four vertical corridors about 3 m wide joined at alternating ends.
name: zigzag
size: [16.0, 13.0]
robot: {radius: 0.2, start: [2.0, 2.0, 0.6], start_jitter: [0.7, 0.7, 0.6]}
goal: {position: [14.0, 2.0], radius: 0.5}
obstacles:
  - {type: box, center: [4.0, 5.0], size: [0.3, 10.0]}    # open at the north (y 10-13)
  - {type: box, center: [8.0, 8.0], size: [0.3, 10.0]}    # open at the south (y 0-3)
  - {type: box, center: [12.0, 5.0], size: [0.3, 10.0]}   # open at the north
