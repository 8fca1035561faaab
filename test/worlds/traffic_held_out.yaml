# Held-out scene (tests only; nobody tunes on it): a box sliding to and fro in a 2 m corridor, a disc crossing before it and one circling near the goal.
name: traffic_held_out
size: [14.0, 10.0]
robot: {radius: 0.2, start: [1.5, 5.0, 0.0], start_jitter: [0.4, 0.8, 0.3]}
goal: {position: [12.5, 5.0], radius: 0.5}
obstacles:
  - {type: box, center: [7.0, 3.8], size: [4.0, 0.4]}      # corridor walls, x 5 .. 9, y 4 .. 6
  - {type: box, center: [7.0, 6.2], size: [4.0, 0.4]}
  - {type: box, center: [5.6, 5.0], size: [0.6, 0.8],       # slides along the corridor and back
     motion: {waypoints: [[8.4, 5.0]], speed: 0.3}}
  - {type: circle, center: [3.2, 1.0], radius: 0.35,        # crosses the way, y 1 .. 9 and back
     motion: {waypoints: [[3.2, 9.0]], speed: 0.5, loop: false}}
  - {type: polygon, points: [[10.2, 1.2], [10.8, 1.2], [10.5, 1.8]],   # round a 1.2 x 7 m loop
     motion: {waypoints: [[10.5, 8.4], [11.7, 8.4], [11.7, 1.4]], speed: 0.7, loop: true}}
