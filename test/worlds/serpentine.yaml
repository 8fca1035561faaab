# Tuning scene (tests only): a serpentine of three corridors in a 14 x 11 m room, mirrored
# with respect to the held-out maze (it opens west first), without a pocket.
name: serpentine
size: [14.0, 11.0]
robot: {radius: 0.2, start: [12.0, 1.8, 2.36], start_jitter: [0.8, 0.6, 0.5]}
goal: {position: [2.0, 9.3], radius: 0.5}
obstacles:
  - {type: box, center: [8.5, 3.6], size: [11.0, 0.3]}
  - {type: box, center: [5.5, 7.3], size: [11.0, 0.3]}
