# Held-out (never tuned on): a U inside a U. The outer U opens toward the start (west), the
# inner U, with the goal inside it, opens the other way (east). Driving at the goal ends against
# the base of the inner U; the robot has to go round one inner arm through the 2.6 m channel
# between the two U's, along the outer U's base, and come into the inner U from the east.
name: double_u
size: [20.0, 20.0]
robot:
  radius: 0.2
  start: [3.0, 10.0, 0.0]
  start_jitter: [1.0, 2.0, 0.5]
goal: {position: [13.0, 10.0], radius: 0.5}
obstacles:
  - {type: box, center: [11.0, 10.0], size: [0.4, 4.4]}    # inner base, facing the start
  - {type: box, center: [13.0, 12.0], size: [4.4, 0.4]}    # inner upper arm
  - {type: box, center: [13.0, 8.0], size: [4.4, 0.4]}     # inner lower arm; opens at x = 15.2
  - {type: box, center: [17.6, 10.0], size: [0.4, 10.4]}   # outer base (east)
  - {type: box, center: [12.8, 15.0], size: [10.0, 0.4]}   # outer upper arm
  - {type: box, center: [12.8, 5.0], size: [10.0, 0.4]}    # outer lower arm; opens at x = 7.8
