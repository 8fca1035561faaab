"""The paper's four actions (section IV) and the Twist that carries each out.

The MLP has 4 outputs, one per action: 0 keep the direction of movement, 1 turn left 30 degrees,
2 turn right 30 degrees, 3 turn 180 degrees. The action is the argmax of the outputs (ties go to
the lowest index); with ``epsilon > 0`` a seeded random action is taken instead with that
probability (off by default: the paper does not explore).

Mapping to ``geometry_msgs/Twist`` (REP 103: +angular.z turns left): a turn of ``angle`` radians
is spread over the control period, ``angular.z = angle / control_period``, clipped to
``max_angular``; if the clip bites, the rest of the turn continues over the next control periods
(:class:`TurnExecutor`) and no new decision is taken meanwhile. Keep and the 30-degree turns drive
forward at ``linear_speed`` while turning; the 180-degree turn is made in place (linear 0).
"""
from dataclasses import dataclass
import enum
import math

import numpy as np

from sim_node.params import spec
from sim_node.timing import CONTROL_PERIOD


class Action(enum.IntEnum):
    """The four actions, indexed like the MLP's outputs."""

    KEEP = 0
    LEFT = 1
    RIGHT = 2
    BACK = 3


N_ACTIONS = len(Action)
TURN_ANGLE = {
    Action.KEEP: 0.0,
    Action.LEFT: math.radians(30.0),
    Action.RIGHT: -math.radians(30.0),
    Action.BACK: math.pi,
}


def select_action(outputs, epsilon=0.0, rng=None):
    """Action from the MLP outputs: argmax, or with probability epsilon a uniform random one."""
    y = np.asarray(outputs, dtype=float)
    if y.shape != (N_ACTIONS,) or not np.all(np.isfinite(y)):
        raise ValueError('need %d finite outputs, got %r' % (N_ACTIONS, outputs))
    if epsilon > 0.0:
        if rng is None:
            raise ValueError('exploration needs a numpy Generator')
        if rng.random() < epsilon:
            return Action(int(rng.integers(N_ACTIONS)))
    return Action(int(np.argmax(y)))


@dataclass(frozen=True)
class TwistLimits:
    """Speeds used to carry out actions (m/s, rad/s) and the control period (s)."""

    linear_speed: float = spec(0.5, 'Forward speed while keeping or turning 30 degrees (m/s).',
                               min=1e-3, max=10.0)
    # the sim's max_angular and control_period (sim_node.params.SimConfig): the controller must
    # carry out a turn as the sim limits it
    max_angular: float = 2.0 * math.pi
    control_period: float = CONTROL_PERIOD

    def __post_init__(self):
        for name in ('linear_speed', 'max_angular', 'control_period'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError('%s must be finite and > 0, got %r' % (name, v))


class TurnExecutor:
    """Carries out one action over as many control periods as the angular limit needs."""

    def __init__(self, limits=TwistLimits()):
        self.limits = limits
        self._remaining = 0.0
        self._linear = 0.0

    @property
    def busy(self):
        """True while a turn started earlier still has angle left to do."""
        return abs(self._remaining) > 1e-9

    def start(self, action):
        """Begin ``action``; return the (linear, angular) of its first control period."""
        action = Action(action)
        self._remaining = TURN_ANGLE[action]
        self._linear = 0.0 if action is Action.BACK else self.limits.linear_speed
        return self.next()

    def next(self):
        """(linear, angular) for the next control period of the current action."""
        lim = self.limits
        w_max = lim.max_angular
        angular = max(-w_max, min(w_max, self._remaining / lim.control_period))
        self._remaining -= angular * lim.control_period
        if abs(self._remaining) < 1e-9:
            self._remaining = 0.0
        return self._linear, angular

    def cancel(self):
        """Drop what is left of the current turn (new episode, stale input)."""
        self._remaining = 0.0
