"""The control period, the one number every side of the loop must agree on (no dependencies).

The simulator steps the world by it, the controller spreads a turn over it, the critic and the
headless runner derive stamps and episode gaps from it. Everything that needs a default imports
it from here, so there is exactly one.
"""
CONTROL_PERIOD = 0.5   # sim seconds per control step (one observation, one command)
