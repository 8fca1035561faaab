"""The hybrid policy of section IV: rules near obstacles, goal seeking far from everything, and
the learned model in between.

Zones, from the 12 sector distances (m) and the target distance (m):

* ``rule``: an obstacle nearer than ``obstacle_near`` in the front half (sectors at -90..+90
  degrees). The rule turns away from a blocked front (toward the freer side, 180 degrees when
  both sides are blocked too); with the front free it heads for the target if that turn keeps
  clear of obstacles, else keeps its direction.
* ``goal_seek``: nothing nearer than ``obstacle_far`` in the front half and the target farther
  than ``target_far``: "the robot selects the direction of movement to target" (section IV),
  with the same four actions (keep within ``heading_tolerance``, 180 degrees beyond
  ``back_bearing``, otherwise 30 degrees toward it).
* ``model``: everywhere else; the learner's outputs choose the action.

The paper gives no numbers for these thresholds; the defaults suit a 0.2 m robot at 0.5 m/s.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.navigation.actions import Action

RULE = 'rule'
GOAL_SEEK = 'goal_seek'
MODEL = 'model'
MANEUVER = 'maneuver'
MODES = (RULE, GOAL_SEEK, MODEL, MANEUVER)

# Sector j is centred on body angle -pi + j * pi / 6: 6 is straight ahead, 9 is left (+90 deg).
FRONT = (5, 6, 7)
LEFT = (7, 8, 9)
RIGHT = (3, 4, 5)
FRONT_HALF = (3, 4, 5, 6, 7, 8, 9)
# The sector an action leads into, to check a turn toward the target keeps clear.
_HEADING_SECTOR = {Action.KEEP: 6, Action.LEFT: 7, Action.RIGHT: 5, Action.BACK: 0}


@dataclass(frozen=True)
class PolicyConfig:
    """Thresholds of the hybrid policy (metres, radians)."""

    obstacle_near: float = spec(0.7, 'Rules act when an obstacle in the front half is nearer '
                                '(m).', min=0.0, max=100.0)
    obstacle_far: float = spec(1.8, 'Goal seeking needs the front half clear to this distance '
                               '(m).', min=0.0, max=100.0)
    target_far: float = spec(2.0, 'Goal seeking needs the target farther than this (m).',
                             min=0.0, max=1000.0)
    heading_tolerance: float = spec(math.radians(15.0), 'Goal seeking keeps its direction '
                                    'within this bearing (rad).', min=0.0, max=math.pi)
    back_bearing: float = spec(math.radians(120.0), 'Goal seeking turns 180 degrees beyond '
                               'this bearing (rad).', min=0.0, max=math.pi)

    def __post_init__(self):
        for name in ('obstacle_near', 'obstacle_far', 'target_far', 'heading_tolerance',
                     'back_bearing'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError('%s must be finite and >= 0, got %r' % (name, v))
        if self.obstacle_far < self.obstacle_near:
            raise ValueError('obstacle_far must be >= obstacle_near')
        if not self.heading_tolerance < self.back_bearing <= math.pi:
            raise ValueError('need heading_tolerance < back_bearing <= pi')


def choose_mode(sectors, target_distance, config=PolicyConfig()):
    """Which part of the hybrid system acts: RULE, GOAL_SEEK or MODEL."""
    front_half = float(np.min(np.asarray(sectors)[list(FRONT_HALF)]))
    if front_half < config.obstacle_near:
        return RULE
    if front_half > config.obstacle_far and target_distance > config.target_far:
        return GOAL_SEEK
    return MODEL


def goal_seek_action(bearing, config=PolicyConfig()):
    """The action that turns toward a target at ``bearing`` (rad, relative to the heading)."""
    if abs(bearing) <= config.heading_tolerance:
        return Action.KEEP
    if abs(bearing) > config.back_bearing:
        return Action.BACK
    return Action.LEFT if bearing > 0.0 else Action.RIGHT


def rule_action(sectors, bearing, config=PolicyConfig()):
    """The simple obstacle rule: turn away from a blocked front, else head for the target."""
    d = np.asarray(sectors, dtype=float)
    near = config.obstacle_near
    if float(np.min(d[list(FRONT)])) < near:
        left, right = float(np.min(d[list(LEFT)])), float(np.min(d[list(RIGHT)]))
        if max(left, right) < near:
            return Action.BACK
        return Action.LEFT if left >= right else Action.RIGHT
    wanted = goal_seek_action(bearing, config)
    if d[_HEADING_SECTOR[wanted]] >= near:
        return wanted
    return Action.KEEP
