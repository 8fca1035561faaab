# A U-shaped trap in front of the goal: the goal sits inside the U, whose opening faces away
# from the start. Driving straight at the goal ends against the base of the U (a local minimum
# of the distance to the goal); the robot has to go round an arm and come in from behind.
name: u_trap
size: [20.0, 20.0]
robot:
  radius: 0.2
  start: [3.0, 10.0, 0.0]
  start_jitter: [1.0, 2.0, 0.5]
goal: {position: [14.5, 10.0], radius: 0.5}
obstacles:
  - {type: box, center: [12.0, 10.0], size: [0.4, 6.4]}   # base of the U, facing the start
  - {type: box, center: [14.2, 13.0], size: [4.4, 0.4]}   # upper arm
  - {type: box, center: [14.2, 7.0], size: [4.4, 0.4]}    # lower arm; opening at x = 16.4
