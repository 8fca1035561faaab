"""One control step of the robot, shared by the controller node and the headless runner.

``decide`` turns an observation (scan, pose, goal) into a command and, when the learned model
chose it, remembers (features, outputs, pose) under the observation's key. ``apply_award`` takes
the critic's award for a key and runs the learner's step for exactly that record; an award for
a key with no record (a rule step, a step of an earlier episode, a duplicate) teaches nothing.
This is the paper's delay note: "outputs of MLP must be obtained in previous step".

Order inside one step, identical in the ROS graph (lockstep) and the headless runner:
observation k arrives -> the critic judges step k-1 -> ``apply_award(k-1)`` -> ``decide(k)``.
"""
from collections import OrderedDict
from dataclasses import dataclass, field
import math

import numpy as np

from uhlm_ros.navigation.actions import select_action, TurnExecutor, TwistLimits
from uhlm_ros.navigation.features import FeatureConfig, make_features, reduce_scan
from uhlm_ros.navigation.features import target_geometry
from uhlm_ros.navigation.policy import (choose_mode, GOAL_SEEK, goal_seek_action, MANEUVER,
                                        MODEL, PolicyConfig, RULE, rule_action)

STOP = 'stop'


def _ignore(award):
    return None


@dataclass(frozen=True)
class AgentConfig:
    """Everything the agent needs besides the learner."""

    features: FeatureConfig = field(default_factory=FeatureConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    limits: TwistLimits = field(default_factory=TwistLimits)
    epsilon: float = 0.0
    max_pending: int = 256

    def __post_init__(self):
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError('epsilon must be in [0, 1], got %r' % (self.epsilon,))
        if self.max_pending < 1:
            raise ValueError('max_pending must be >= 1')


@dataclass(frozen=True)
class Decision:
    """What to do for one observation. ``action`` is -1 when no new action was chosen."""

    key: object
    mode: str
    action: int
    linear: float
    angular: float
    outputs: tuple = None
    reason: str = ''


@dataclass(frozen=True)
class Learned:
    """A learning step run for the record of ``key``: where the robot was, what the model did."""

    key: object
    pose: tuple
    award: int
    info: object


class Agent:
    """Hybrid controller around one learner (see :mod:`uhlm_ros.navigation.learners`)."""

    def __init__(self, learner, config=None, seed=None):
        self.learner = learner
        self.config = config if config is not None else AgentConfig()
        self.rng = np.random.default_rng(seed)
        self.turn = TurnExecutor(self.config.limits)
        self._pending = OrderedDict()

    def decide(self, key, ranges, angle_min, angle_increment, range_min, range_max, pose, goal):
        """Command for the observation ``key``. Never raises for bad sensor data: it stops."""
        try:
            sectors = reduce_scan(ranges, angle_min, angle_increment, range_min, range_max)
        except ValueError as exc:
            return self._stop(key, 'bad scan: %s' % exc)
        if sectors.n_valid == 0:
            return self._stop(key, 'scan has no valid reading')
        if not all(math.isfinite(v) for v in (*pose, goal[0], goal[1])):
            return self._stop(key, 'pose or goal not finite')
        if self.turn.busy:
            linear, angular = self.turn.next()
            return Decision(key, MANEUVER, -1, linear, angular)
        distance, bearing = target_geometry(pose, goal)
        mode = choose_mode(sectors.distances, distance, self.config.policy)
        outputs = None
        if mode == RULE:
            action = rule_action(sectors.distances, bearing, self.config.policy)
        elif mode == GOAL_SEEK:
            action = goal_seek_action(bearing, self.config.policy)
        else:
            x = make_features(sectors.distances, range_max, pose, goal, self.config.features)
            y = self.learner.predict(x)
            if y is None:      # a learner without a model (rules only) seeks the goal here
                action = goal_seek_action(bearing, self.config.policy)
            else:
                outputs = tuple(float(v) for v in y)
                action = select_action(y, self.config.epsilon, self.rng)
                if self.learner.learns:
                    self._remember(key, (x, np.asarray(y, dtype=float), tuple(pose)))
        linear, angular = self.turn.start(action)
        return Decision(key, mode, int(action), linear, angular, outputs)

    def expects_award(self, key):
        """True when a record waits for the award of ``key``."""
        return key in self._pending

    def apply_award(self, key, award):
        """Learn from the award of step ``key``; None when that step has nothing to learn."""
        if award not in (-1, 0, 1):
            raise ValueError('award must be -1, 0 or 1, got %r' % (award,))
        record = self._pending.pop(key, None)
        if record is None:
            if self.learner.learns:     # a rule step's award: part of the learner's transition
                getattr(self.learner, 'award_only', _ignore)(award)
            return None
        award = int(award)
        x, y, pose = record
        info = self.learner.learn(x, award, y)
        return Learned(key, pose, award, info)

    def end_episode(self):
        """Drop records no award can reach any more and any unfinished turn; tell the learner
        (a learner with episode state, such as Q-learning, completes it)."""
        self._pending.clear()
        self.turn.cancel()
        end = getattr(self.learner, 'end_episode', None)
        if end is not None:
            end()

    def _remember(self, key, record):
        self._pending[key] = record
        while len(self._pending) > self.config.max_pending:
            self._pending.popitem(last=False)

    def _stop(self, key, reason):
        self.turn.cancel()
        return Decision(key, STOP, -1, 0.0, 0.0, None, reason)


__all__ = ['Agent', 'AgentConfig', 'Decision', 'Learned', 'STOP', 'MODEL', 'RULE', 'GOAL_SEEK',
           'MANEUVER']
