# Tuning maze (tests only): two walls across the room, each passable only through a narrow
# opening (1.1 m and 1.0 m) at one end, and a post that narrows the middle room to 1.2 m.
name: narrows
size: [14.0, 10.0]
robot: {radius: 0.2, start: [2.0, 5.0, 0.0], start_jitter: [0.8, 2.0, 0.8]}
goal: {position: [12.0, 5.0], radius: 0.5}
obstacles:
  - {type: box, center: [5.0, 4.45], size: [0.3, 8.9]}    # opening at y 8.9-10
  - {type: box, center: [9.0, 5.5], size: [0.3, 9.0]}     # opening at y 0-1.0
  - {type: box, center: [7.0, 4.2], size: [2.0, 0.3]}     # a shelf in the middle room
