# Tuning maze (tests only): a square spiral. The goal is at the centre; the start is outside,
# beside the goal's straight line, and the way in winds round twice (corridors about 2 m).
name: spiral
size: [14.0, 14.0]
robot: {radius: 0.2, start: [1.5, 7.0, 0.0], start_jitter: [0.6, 2.0, 0.8]}
goal: {position: [7.0, 7.0], radius: 0.5}
obstacles:
  - {type: box, center: [7.0, 11.0], size: [8.3, 0.3]}    # outer ring, top; open at the west
  - {type: box, center: [11.0, 7.0], size: [0.3, 8.3]}    # outer ring, east
  - {type: box, center: [7.0, 3.0], size: [8.3, 0.3]}     # outer ring, bottom
  - {type: box, center: [3.0, 8.0], size: [0.3, 6.3]}     # outer ring, west; door at y 3-5
  - {type: box, center: [7.0, 9.0], size: [4.3, 0.3]}     # inner ring, top
  - {type: box, center: [9.0, 6.0], size: [0.3, 6.3]}     # inner ring, east; ends at y 3
  - {type: box, center: [6.0, 5.0], size: [2.3, 0.3]}     # inner ring, bottom; door at x 7-9
  - {type: box, center: [5.0, 7.0], size: [0.3, 4.3]}     # inner ring, west
