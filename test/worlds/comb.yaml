# Tuning maze (tests only): a wall between start and goal, open at its far east end, with three
# teeth hanging south from it: the bays between them are dead ends on the straight line.
name: comb
size: [16.0, 12.0]
robot: {radius: 0.2, start: [2.5, 1.5, 1.57], start_jitter: [1.0, 0.5, 0.8]}
goal: {position: [3.0, 10.0], radius: 0.5}
obstacles:
  - {type: box, center: [6.5, 6.0], size: [13.0, 0.3]}    # open at x 13-16
  - {type: box, center: [4.5, 4.6], size: [0.3, 2.8]}     # teeth
  - {type: box, center: [8.0, 4.6], size: [0.3, 2.8]}
  - {type: box, center: [11.0, 4.6], size: [0.3, 2.8]}
