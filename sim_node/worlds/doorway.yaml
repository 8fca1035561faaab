# A door on the short way to the goal, closed in episodes 0-4, open from 5; the long way round is open.
name: doorway
size: [12.0, 8.0]
robot:
  radius: 0.2
  start: [2.0, 4.0, 0.0]
  start_jitter: [0.5, 0.5, 0.3]
goal: {position: [10.0, 4.0], radius: 0.5}
obstacles:
  - {type: box, center: [6.0, 1.7], size: [0.3, 3.4]}     # wall below the door, y 0 .. 3.4
  - {type: box, center: [6.0, 5.5], size: [0.3, 1.8]}     # wall above it, y 4.6 .. 6.4
doors:                                                    # the gap y 6.4 .. 8 stays open
  - {name: door1, center: [6.0, 4.0], size: [0.3, 1.2], closed_until_episode: 5}
