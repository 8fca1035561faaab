# Four robots whose straight ways cross in the middle: two east-west, two north-south (an extension: several robots in one world).
name: crossing
size: [12.0, 12.0]
robots:
  - {name: robot1, radius: 0.2, start: [1.5, 5.4, 0.0], start_jitter: [0.3, 0.2, 0.2],
     goal: {position: [10.5, 5.4], radius: 0.5}}
  - {name: robot2, radius: 0.2, start: [10.5, 6.6, 3.1416], start_jitter: [0.3, 0.2, 0.2],
     goal: {position: [1.5, 6.6], radius: 0.5}}
  - {name: robot3, radius: 0.2, start: [6.6, 1.5, 1.5708], start_jitter: [0.2, 0.3, 0.2],
     goal: {position: [6.6, 10.5], radius: 0.5}}
  - {name: robot4, radius: 0.2, start: [5.4, 10.5, -1.5708], start_jitter: [0.2, 0.3, 0.2],
     goal: {position: [5.4, 1.5], radius: 0.5}}
