# Two discs crossing the straight way to the goal, back and forth at 0.4 and 0.6 m/s (an extension: a moving world).
name: traffic
size: [12.0, 8.0]
robot:
  radius: 0.2
  start: [1.5, 4.0, 0.0]
  start_jitter: [0.3, 0.3, 0.2]
goal: {position: [10.5, 4.0], radius: 0.5}
obstacles:
  - {type: circle, center: [4.0, 1.0], radius: 0.4,       # up from y = 1 to 7 and back
     motion: {waypoints: [[4.0, 7.0]], speed: 0.4, loop: false}}
  - {type: circle, center: [7.5, 7.0], radius: 0.4,       # down from y = 7 to 1 and back
     motion: {waypoints: [[7.5, 1.0]], speed: 0.6, loop: false}}
