"""One control step of the robot, shared by the controller node and the headless runner.

``decide`` turns an observation (scan, pose, goal) into a command and, when the learned model
chose it, remembers (features, outputs, pose) under the observation's key. ``apply_award`` takes
the critic's award for a key and runs the learner's step for exactly that record; an award for
a key with no record (a rule step, a step of an earlier episode, a duplicate) teaches nothing.
This is the paper's delay note: "outputs of MLP must be obtained in previous step".

Rule bases (``AgentConfig.rules``):

* ``simple``: today's rules exactly (:mod:`uhlm_ros.navigation.policy`): the rule zone turns
  away from a blocked front, goal seeking far from everything, the model zone in between.
* ``boundary``: the boundary follower of :mod:`uhlm_ros.navigation.boundary`. Its
  *model zone* is where the learner keeps real decisions whose value the critic can measure,
  while the rule base stays complete whatever the learner picks:

  a. in go mode, the band where the front half is between ``obstacle_near`` and
     ``obstacle_far`` (or the target is nearer than ``target_far``): the learner may steer early
     (keep, left or right), provided the chosen heading stays within ``model_max_bearing`` of the
     goal and does not lead into a sector nearer than ``obstacle_near``; a 180-degree turn or a
     refused choice falls back to the rule's goal seeking. Every carried-out model step moves
     the robot toward the goal, so hit distances still decrease (completeness of the leave
     rule);
  b. at a hit point, the side to follow: LEFT = turn left, go round with the obstacle on the
     right; RIGHT = the mirror; KEEP or BACK = the rule base's own choice.

  The agent calls ``learner.predict(x)`` with the 15-vector at these steps exactly as in the
  simple rule base (the learner hears first the decision's kind and the rule's own action,
  ``note_decision(kind, default)``, and the pose and goal, ``note_place(pose, goal)``), and
  remembers the record for the award only when the action carried out is the learner's
  choice (mode ``model``); otherwise the step is a rule step. A learner without a
  model (``rules``) leaves every decision to the rule base: the "rules" condition.

* ``map`` (the default): the boundary follower steering for the plan of an episode map
  (:mod:`uhlm_ros.navigation.episode_map`; ``BoundaryFollower.sense_goal``): before anything
  else the goal is replaced by the map's virtual goal (the planned path length along the
  planned bearing), so the rules, the band test and the learner's 15-vector (features 12 and 13)
  all see the plan; the model zone is the same as for ``boundary``, with the planned bearing
  as the learner's goal input. Without a path on the map the true goal is used (``boundary``).
  ``note_place`` hands the learner the true goal. With ``map.memory`` the agent keeps a map
  memory beside the episode map (:mod:`uhlm_ros.navigation.map_memory`): at the end of each
  episode of a run that is not frozen it is handed the episode map's own beam end points, and
  each new episode's map starts from the points it remembers.
* ``none``: no rule base: the model zone covers everything (no rule zone, no goal seeking),
  so the learner decides every step: the learner in charge, as a deep-RL baseline is (the
  Gymnasium environment's ``control='agent'``). A departure from section IV, whose hybrid always
  keeps the rules near obstacles; it is how the sample-efficiency study asks what a learner
  learns on its own. A learner without a model (``rules``) seeks the goal everywhere.
* ``bug2``: the textbook Bug2 (:mod:`uhlm_ros.navigation.bug2`) decides every step from the
  sectors, pose and goal; there is no model zone and the learner is never asked.

The learner is called through the interface of :class:`~uhlm_ros.learners.base.Learner`
alone.

Order inside one step, identical in the ROS graph (lockstep) and the headless runner:
observation k arrives -> the critic judges step k-1 -> ``apply_award(k-1)`` -> ``decide(k)``.
"""
from collections import OrderedDict
from dataclasses import dataclass, field
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners.base import check_finite_award
from uhlm_ros.navigation.actions import (Action, select_action, TURN_ANGLE, TurnExecutor,
                                         TwistLimits)
from uhlm_ros.navigation.boundary import (BoundaryConfig, BoundaryFollower, LEFT_SIDE,
                                          RIGHT_SIDE)
from uhlm_ros.navigation.bug2 import Bug2, Bug2Config
from uhlm_ros.navigation.episode_map import MapConfig
from uhlm_ros.navigation.features import FeatureConfig, make_features, reduce_scan
from uhlm_ros.navigation.features import target_geometry, wrap_angle
from uhlm_ros.navigation.map_memory import MapMemory
from uhlm_ros.navigation.policy import (choose_mode, GOAL_SEEK, goal_seek_action, MANEUVER,
                                        MODEL, PolicyConfig, RULE, rule_action)

STOP = 'stop'
RULE_BASES = ('simple', 'boundary', 'map', 'bug2', 'none')
# The side a learner's action picks at a hit point (KEEP and BACK: the rule base's choice).
_SIDE_OF_ACTION = {Action.LEFT: RIGHT_SIDE, Action.RIGHT: LEFT_SIDE}
_ACTION_OF_SIDE = {RIGHT_SIDE: Action.LEFT, LEFT_SIDE: Action.RIGHT}


@dataclass(frozen=True)
class AgentConfig:
    """Everything the agent needs besides the learner."""

    features: FeatureConfig = field(default_factory=FeatureConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    limits: TwistLimits = field(default_factory=TwistLimits)
    epsilon: float = spec(0.0, 'Probability of a seeded random action in the model zone.',
                          min=0.0, max=1.0)
    max_pending: int = 256
    rules: str = spec('map', 'Rule base: simple (the paper-literal rules: turn away from a '
                      'blocked front), boundary (boundary following with a leave rule), map (the '
                      'boundary rules steering along the shortest path on a map of the episode, '
                      'unknown cells free; the default), bug2 (the textbook Bug2, no model '
                      'zone) or none (no rules: the learner decides every step).',
                      choices=RULE_BASES)
    boundary: BoundaryConfig = field(default_factory=BoundaryConfig)
    model_max_bearing: float = spec(math.radians(75.0), 'Boundary rules: a model step in the '
                                    'band must keep the goal within this bearing (rad).',
                                    min=1e-3, max=math.pi / 2)
    map: MapConfig = field(default_factory=MapConfig)
    bug2: Bug2Config = field(default_factory=Bug2Config)

    def __post_init__(self):
        if self.rules not in RULE_BASES:
            raise ValueError('rules must be one of %s, got %r' % (RULE_BASES, self.rules))
        if not (math.isfinite(self.model_max_bearing) and
                0.0 < self.model_max_bearing <= math.pi / 2):
            raise ValueError('model_max_bearing must be in (0, pi/2]')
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
    award: float
    info: object


class Agent:
    """Hybrid controller around one learner (:class:`~uhlm_ros.learners.base.Learner`) and, on
    ``rules: map``, the episode map and its map memory."""

    def __init__(self, learner, config=None, seed=None, memory=None):
        self.learner = learner
        config = config if config is not None else AgentConfig()
        # the map memory (rules: map, map.memory): given to carry a run's state over, else new
        self.memory = memory if memory is not None else MapMemory(config.map.memory_radius,
                                                                  config.map.memory_max)
        self.rng = np.random.default_rng(seed)
        self.turn = TurnExecutor(config.limits)
        self._pending = OrderedDict()
        self._last_key = None      # the last observation decided (its award may be wanted)
        self.follower = BoundaryFollower(config.policy, config.boundary)
        self.bug2 = Bug2(config.bug2, config.policy, config.boundary)
        self._true_goal = None
        self._prepared = None      # prepare()'s result for the next decide()
        self.config = config              # hands the thresholds to the follower and the learner

    @property
    def config(self):
        """The AgentConfig; setting it (a parameter change) reaches the boundary follower, the
        episode map and Bug2."""
        return self._config

    @config.setter
    def config(self, config):
        self._config = config
        self._prepared = None
        follower = self.follower
        follower.policy, follower.config = config.policy, config.boundary
        follower.use_map(config.map if config.rules == 'map' else None)
        self._prime_map()
        self.bug2.configure(config.bug2, config.policy, config.boundary)

    def prepare(self, key, ranges, angle_min, angle_increment, range_min, range_max, pose,
                goal):
        """Do now the part of ``decide(key, ...)`` that no learning changes: the scan's sectors
        and, on ``rules: boundary|map``, the goal the rules steer for (the episode map marks the
        scan and replans). The lockstep controller calls it as observation ``key`` arrives,
        while the critic judges the previous step; ``decide`` with the same arguments then takes
        the result instead of computing it (the same answer, in the same order of the map's
        updates: nothing is done where ``decide`` would not reach the map). Optional: ``decide``
        alone does everything."""
        self._prepared = None
        try:
            sectors = reduce_scan(ranges, angle_min, angle_increment, range_min, range_max)
        except ValueError:
            return
        if sectors.n_valid == 0 or self.turn.busy or self.config.rules in (
                'simple', 'none', 'bug2') or not all(
                math.isfinite(v) for v in (*pose, goal[0], goal[1])):
            return
        virtual = self.follower.sense_goal(sectors.distances, range_max, pose, goal)
        self._prepared = (key, ranges, tuple(pose), (goal[0], goal[1]), sectors, virtual)

    def _take_prepared(self, key, ranges, pose, goal):
        """prepare()'s (sectors, virtual goal) for exactly these arguments, else None."""
        prepared, self._prepared = self._prepared, None
        if prepared is None or prepared[0] != key or prepared[1] is not ranges or \
                prepared[2] != tuple(pose) or prepared[3] != (goal[0], goal[1]):
            return None
        return prepared[4], prepared[5]

    def decide(self, key, ranges, angle_min, angle_increment, range_min, range_max, pose, goal):
        """Command for the observation ``key``. Never raises for bad sensor data: it stops."""
        self._last_key = key
        prepared = self._take_prepared(key, ranges, pose, goal)
        try:
            sectors = prepared[0] if prepared is not None else reduce_scan(
                ranges, angle_min, angle_increment, range_min, range_max)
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
        if self.config.rules == 'bug2':
            # Bug2 decides every step: no model zone, no learner asked
            action = self.bug2.act(sectors.distances, pose, goal)
            linear, angular = self.turn.start(action)
            return Decision(key, RULE, int(action), linear, angular)
        # a place situation (note_place) is taken relative to the true goal, also where the
        # rules see the map's plan instead
        self._true_goal = (float(goal[0]), float(goal[1]))
        if self.config.rules not in ('simple', 'none'):
            # rules: map: the goal the rules and the learner see is the episode map's plan
            goal = prepared[1] if prepared is not None else self.follower.sense_goal(
                sectors.distances, range_max, pose, goal)
            distance, bearing = target_geometry(pose, goal)
            return self._decide_boundary(key, sectors.distances, range_max, pose, goal,
                                         distance, bearing)
        # rules: none: the model zone everywhere (the learner in charge)
        mode = MODEL if self.config.rules == 'none' else choose_mode(
            sectors.distances, distance, self.config.policy)
        outputs = None
        if mode == RULE:
            action = rule_action(sectors.distances, bearing, self.config.policy)
        elif mode == GOAL_SEEK:
            action = goal_seek_action(bearing, self.config.policy)
        else:
            x = make_features(sectors.distances, range_max, pose, goal, self.config.features)
            # the simple base's model zone: its rule is goal seeking
            self.learner.note_decision('band', int(goal_seek_action(bearing,
                                                                    self.config.policy)))
            self.learner.note_place(tuple(pose), self._true_goal)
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

    def _decide_boundary(self, key, d, range_max, pose, goal, distance, bearing):
        follower = self.follower
        kind, action, reason = follower.plan(d, pose, goal)
        mode, outputs = RULE, None
        if kind == 'hit' and follower.rule_decides_side(pose):
            # Just after a leave, or back at an earlier hit point: the rule's side (a learner
            # overriding the reversal could undo the rule base's completeness).
            action = follower.act_hit(d, pose, goal)
        elif kind == 'hit':
            rule_side = follower.default_side(d, pose, goal)
            x, y, chosen = self._consult(d, range_max, pose, goal, 'hit',
                                         _ACTION_OF_SIDE[rule_side])
            side = None if y is None else _SIDE_OF_ACTION.get(chosen)
            action = follower.act_hit(d, pose, goal, side)
            if y is not None:
                outputs = tuple(float(v) for v in y)
                if side is not None and action == chosen:
                    mode = MODEL
                    self._keep(key, x, y, pose)
        elif kind == 'go':
            zone = choose_mode(d, distance, self.config.policy)
            if zone == GOAL_SEEK:
                mode = GOAL_SEEK
            elif zone == MODEL and not reason:
                x, y, chosen = self._consult(d, range_max, pose, goal, 'band', action)
                if y is not None:
                    outputs = tuple(float(v) for v in y)
                    if self._band_allowed(chosen, d, bearing):
                        action, mode = chosen, MODEL
                        self._keep(key, x, y, pose)
        follower.note_command(pose, action)
        linear, angular = self.turn.start(action)
        return Decision(key, mode, int(action), linear, angular, outputs, reason)

    def _consult(self, d, range_max, pose, goal, kind, default):
        """Ask the learner: (features, outputs or None, chosen action or None). The learner
        hears first which decision this is (``'hit'``: the side, ``'band'``: early steering)
        and the rule base's own action for it, then where it is taken and the true goal."""
        x = make_features(d, range_max, pose, goal, self.config.features)
        self.learner.note_decision(kind, int(default))
        self.learner.note_place(tuple(pose), self._true_goal)
        y = self.learner.predict(x)
        if y is None:
            return x, None, None
        return x, y, select_action(y, self.config.epsilon, self.rng)

    def _band_allowed(self, action, d, bearing):
        """A band choice the rule base accepts: forward, toward the goal, into a free sector."""
        if action == Action.BACK:
            return False
        after = float(wrap_angle(bearing - TURN_ANGLE[action]))
        sector = {Action.KEEP: 6, Action.LEFT: 7, Action.RIGHT: 5}[action]
        return abs(after) < self.config.model_max_bearing and \
            d[sector] >= self.config.policy.obstacle_near

    def _keep(self, key, x, y, pose):
        if self.learner.learns:
            self._remember(key, (x, np.asarray(y, dtype=float), tuple(pose)))

    def expects_award(self, key):
        """True when the award of ``key`` will be learned from: a record waits for it, or it is
        the last decided step and the learner sums rule steps' awards into its transition
        (semi-MDP credit, ``wants_rule_awards``). The lockstep controller waits for exactly these
        awards before deciding, so it learns in the headless runner's order."""
        if key in self._pending:
            return True
        return (key is not None and key == self._last_key and self.learner.learns
                and bool(self.learner.wants_rule_awards))

    def apply_award(self, key, award):
        """Learn from the award of step ``key``; None when that step has nothing to learn."""
        award = check_finite_award(award)
        record = self._pending.pop(key, None)
        if key == self._last_key:
            self._last_key = None          # its award has come: nothing more to wait for
        if record is None:
            if self.learner.learns:     # a rule step's award: part of the learner's transition
                self.learner.award_only(award)
            return None
        if award == int(award):
            award = int(award)     # the paper's -1/0/+1 stay integers
        x, y, pose = record
        info = self.learner.learn(x, award, y)
        return Learned(key, pose, award, info)

    def end_episode(self):
        """Drop records no award can reach any more and any unfinished turn; tell the learner
        (a learner with episode state, such as Q-learning, completes it)."""
        self._pending.clear()
        self._last_key = None
        self._prepared = None
        self.turn.cancel()
        goal_map = self.follower.goal_map
        if goal_map is not None and self.config.map.memory and not self.learner.frozen:
            # a frozen run neither adds nor forgets; forget first: the indices are the prior's
            self.memory.forget(goal_map.forgotten_prior())
            self.memory.learn(goal_map.episode_marks())
        self.follower.reset()
        self.bug2.reset()
        self.learner.end_episode()
        self._prime_map()

    def _prime_map(self):
        """rules: map with ``map.memory``: the next episode's map starts from the obstacle points
        the map memory holds. Only between episodes (a map whose episode has started is left
        alone)."""
        goal_map = self.follower.goal_map
        if goal_map is None or goal_map.shape is not None:
            return
        points = self.memory_points()
        if points is not None and len(points):
            goal_map.set_prior(points)

    def memory_points(self):
        """The obstacle points (N x 2) the map memory holds when ``map.memory`` is on, else
        None (off, or nothing remembered yet): what each new episode's map starts from."""
        return self.memory.points() if self.config.map.memory else None

    def _remember(self, key, record):
        self._pending[key] = record
        while len(self._pending) > self.config.max_pending:
            self._pending.popitem(last=False)

    def _stop(self, key, reason):
        self.turn.cancel()
        return Decision(key, STOP, -1, 0.0, 0.0, None, reason)


__all__ = ['Agent', 'AgentConfig', 'Decision', 'Learned', 'STOP', 'MODEL', 'RULE', 'GOAL_SEEK',
           'MANEUVER']
