# Tuning maze (tests only): four rooms, each door 1.4 m wide and off the straight line. Start
# in the south-west room, goal in the north-east room; the way is south-west -> north-west (door
# at the far west) -> north-east (door at the far north). The south-east room is a dead end.
name: rooms
size: [14.0, 14.0]
robot: {radius: 0.2, start: [3.0, 3.0, 0.785], start_jitter: [1.0, 1.0, 0.8]}
goal: {position: [11.0, 11.0], radius: 0.5}
obstacles:
  - {type: box, center: [7.0, 4.2], size: [0.3, 5.6]}     # SW | SE, door at y 0-1.4
  - {type: box, center: [7.0, 9.8], size: [0.3, 5.6]}     # NW | NE, door at y 12.6-14
  - {type: box, center: [4.2, 7.0], size: [5.6, 0.3]}     # SW | NW, door at x 0-1.4
  - {type: box, center: [10.5, 7.0], size: [7.0, 0.3]}    # SE | NE, closed
