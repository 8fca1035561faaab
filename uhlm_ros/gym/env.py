"""``UHLMNav-v0``: the project's world, features, actions and critic as a Gymnasium environment.

One control period runs the headless runner's steps with the same code
(:class:`~uhlm_ros.navigation.loop.ControlLoop`): the observation of step k passes through
:mod:`uhlm_ros.navigation.wire`; the :class:`~uhlm_ros.navigation.award.Critic` judges step k-1
from it; the :class:`~uhlm_ros.navigation.agent.Agent` decides step k; the
:class:`~sim_node.world.World` steps with the command. The Gymnasium agent takes the place of
the learner (it learns outside, so the loop's learning step is not run here): wherever the Agent
would ask its learner (the model zone), the environment hands the observation out and carries
out the action it gets back through the Agent's own
:class:`~uhlm_ros.navigation.actions.TurnExecutor` (the paper's four actions and their Twist).

* ``control='agent'`` (default): the model zone covers everything (no rules, no goal seeking):
  the Gymnasium agent decides every step, like a plain deep-RL baseline.
* ``control='hybrid'``: the paper's hybrid system (section IV): the rules act near obstacles and
  goal seeking far from everything, inside ``step``; the Gymnasium agent decides in the model
  zone only, exactly where the headless runner calls its learner.

One ``step`` lasts from one decision of the Gymnasium agent to the next (or to the end of the
episode): one control period with the default limits, more when a turn spans several periods
(``max_angular`` below 2 pi rad/s) or, with ``control='hybrid'``, when rule or goal-seeking
periods follow. The reward is the sum of the critic's awards of those periods;
``info['award']`` holds its components and the award of the decision's own period (the one the
project's learners learn from). See ``docs/gym.md`` for the spaces, the options and ``info``.
"""
import copy
import dataclasses
import math
import time

import gymnasium
from gymnasium import spaces
import numpy as np

from sim_node.params import SimConfig, table
from sim_node.world import load_world, World
from sim_node.worldfile import WorldError
from uhlm_ros.learners.base import Learner
from uhlm_ros.navigation.actions import N_ACTIONS
from uhlm_ros.navigation.agent import Agent, MODEL
from uhlm_ros.navigation.award import COMPONENTS
from uhlm_ros.navigation.features import make_features, N_FEATURES, reduce_scan
from uhlm_ros.navigation.features import target_geometry
from uhlm_ros.navigation.loop import ControlLoop
from uhlm_ros.params import (agent_config, award_config, check_values, CRITIC_PARAMS, Param,
                             RUNTIME_PARAMS)

ENV_ID = 'UHLMNav-v0'
OBSERVATIONS = ('features', 'scan')
ACTIONS = ('discrete', 'twist')
CONTROLS = ('agent', 'hybrid')

# The environment's own options (the others are the sim's, the controller's and the critic's).
ENV_OPTIONS = (
    Param('world', 'one_obstacle', 'Shipped world name or path of a world file.'),
    Param('observation', 'features', 'features: the paper\'s 15-vector; scan: the raw scan '
          'plus distance and bearing to the target and the heading.', choices=OBSERVATIONS),
    Param('action', 'discrete', 'discrete: the paper\'s four actions; twist: (linear, angular) '
          'in [-1, 1] as fractions of max_linear and max_angular, for one control period.',
          choices=ACTIONS),
    Param('control', 'agent', 'agent: the Gymnasium agent decides every step; hybrid: rules '
          'and goal seeking act outside the model zone.', choices=CONTROLS),
)
# World keyword arguments: the sim node's own rows (one default and range for both).
SIM_OPTIONS = table(SimConfig)
# Controller parameters that shape the Agent: all but the node's own (the learner, its file,
# timeouts) and exploration (the Gymnasium agent's business). control_period and max_angular
# are the sim's options too and set both, as in the headless runner.
NODE_ONLY = ('learner', 'seed', 'model_file', 'save_period', 'award_timeout', 'input_timeout',
             'startup_wait', 'startup_step_readers', 'epsilon', 'control_period', 'max_angular')
AGENT_OPTIONS = tuple(p for p in RUNTIME_PARAMS if p.name not in NODE_ONLY)
AGENT_KEYS = tuple(p.name for p in AGENT_OPTIONS)
# What the Agent needs in both controls: the features and the speed of the four actions; the
# rest (zones, rules) exists only in the hybrid.
HYBRID_ONLY = tuple(k for k in AGENT_KEYS
                    if k not in ('target_distance_scale', 'target_direction', 'linear_speed'))
OPTIONS = ENV_OPTIONS + SIM_OPTIONS + AGENT_OPTIONS + CRITIC_PARAMS
TURNS = (1, 2, 3)   # the turning actions (runlog's TURN_ACTIONS)


class OptionError(ValueError):
    """An option of ``UHLMNav-v0`` that cannot be used (raised at ``gymnasium.make``)."""


ABSTAIN = object()   # the learner's answer "no outputs" (a learner without a model)


class _External(Learner):
    """The Agent's learner while the environment runs: it records the features the Agent feeds
    its learner and answers with the Gymnasium agent's action as one-hot outputs (neutral
    outputs while the environment only probes whether the Agent asks). It learns nothing, so
    the Agent keeps no record; the rest of the learner interface is the base's no-ops."""

    name = 'gym'
    learns = False
    vigilance = math.nan

    def __init__(self):
        self.asked = None
        self.answer = None
        self.noted = None

    def note_decision(self, kind, default):
        """The Agent names the decision (``'hit'``: the side at a hit point, ``'band'``: early
        steering) and the rule base's own action for it; handed on in ``info`` so that a
        learner driven through the adapter hears it too, as under the Agent."""
        self.noted = (str(kind), int(default))

    def predict(self, x):
        self.asked = x
        if self.answer is ABSTAIN:
            return None                   # as a learner without a model
        if self.answer is None:
            return np.zeros(N_ACTIONS)    # argmax: KEEP; no random draw (epsilon is 0)
        y = np.zeros(N_ACTIONS)
        y[self.answer] = 1.0
        return y


def _state_of(agent):
    """The Agent's per-step state: the attributes of its turn executor and (where the rule
    base has one) its boundary follower. The probe restores it."""
    parts = [agent.turn, getattr(agent, 'follower', None)]
    # Containers are copied one level (the follower's hit list and trail grow in place).
    return [(obj, {k: v.copy() if isinstance(v, (dict, list)) else v
                   for k, v in vars(obj).items()}) for obj in parts if obj is not None]


def _restore(state):
    for obj, attrs in state:
        vars(obj).clear()
        vars(obj).update(attrs)


def _options(kwargs):
    """Every option, defaults overridden by ``kwargs``; OptionError names the bad one."""
    by_name = {p.name: p for p in OPTIONS}
    unknown = sorted(set(kwargs) - set(by_name))
    if unknown:
        raise OptionError('%s: unknown option(s) %s (options: %s)' % (
            ENV_ID, ', '.join(unknown), ', '.join(by_name)))
    values = {}
    for name, p in by_name.items():
        value = kwargs.get(name, p.default)
        if isinstance(p.default, bool):
            ok = isinstance(value, (bool, np.bool_))
        elif isinstance(p.default, int):
            ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        elif isinstance(p.default, float):
            ok = isinstance(value, (int, float, np.integer, np.floating)) and \
                not isinstance(value, bool)
            value = float(value) if ok else value
        else:
            ok = isinstance(value, str) or (name == 'world' and hasattr(value, '__fspath__'))
        if not ok:
            raise OptionError('%s: option %s must be of type %s, got %r' % (
                ENV_ID, name, type(p.default).__name__, value))
        reason = p.check(value) if name != 'world' else ''
        if reason:
            raise OptionError('%s: %s' % (ENV_ID, reason))
        values[name] = value
    if values['control'] == 'agent':
        given = sorted(k for k in HYBRID_ONLY if k in kwargs)
        if given:
            raise OptionError("%s: %s only appl%s with control='hybrid'" % (
                ENV_ID, ', '.join(given), 'ies' if len(given) == 1 else 'y'))
    if values['action'] == 'twist':
        if values['control'] == 'hybrid':
            # The rule base keeps state about the actions carried out (the boundary
            # follower): a free twist in its model zone has no meaning there.
            raise OptionError("%s: action='twist' needs control='agent' (the hybrid's rules "
                              "work with the four actions)" % ENV_ID)
        if 'linear_speed' in kwargs:
            raise OptionError("%s: linear_speed only applies with action='discrete'" % ENV_ID)
    return values


class UHLMNavEnv(gymnasium.Env):
    """The robot world of uhlm_ros as a Gymnasium environment (see the module docstring)."""

    metadata = {'render_modes': ['rgb_array'], 'render_fps': 2}

    def __init__(self, render_mode=None, **options):
        if render_mode not in (None, 'rgb_array'):
            raise OptionError("%s: render_mode must be None or 'rgb_array', got %r"
                              % (ENV_ID, render_mode))
        self.render_mode = render_mode
        v = _options(options)
        self.options = v
        try:
            self.spec_world = load_world(v['world'])
        except WorldError as exc:
            raise OptionError('%s: world %s' % (ENV_ID, exc)) from None
        self._sim = {p.name: v[p.name] for p in SIM_OPTIONS}
        try:   # World validates its arguments (e.g. range_min < range_max) once here
            World(self.spec_world, seed=0, **self._sim)
        except ValueError as exc:
            raise OptionError('%s: %s' % (ENV_ID, exc)) from None
        controller = {k: v[k] for k in AGENT_KEYS}
        controller.update(control_period=v['control_period'], max_angular=v['max_angular'])
        try:
            cfg = agent_config(check_values(RUNTIME_PARAMS, controller))
        except ValueError as exc:
            raise OptionError('%s: %s' % (ENV_ID, exc)) from None
        # The controller's own configuration (its zones and rule thresholds), before the
        # model zone is widened below: what a learner that acts everywhere (bug2) is given.
        self.controller_config = dataclasses.replace(cfg, epsilon=0.0)
        if v['control'] == 'agent':
            # The model zone everywhere: the Agent's rule base ``none`` (the headless runner's
            # ``rules: none``, the same code).
            cfg = dataclasses.replace(cfg, rules='none')
        self.agent_config = dataclasses.replace(cfg, epsilon=0.0)
        try:
            self.award_config = award_config(check_values(
                CRITIC_PARAMS, {p.name: v[p.name] for p in CRITIC_PARAMS}))
        except ValueError as exc:
            raise OptionError('%s: %s' % (ENV_ID, exc)) from None
        self.action_space = self._action_space()
        self.observation_space = self._observation_space()
        self.metadata = dict(self.metadata, render_fps=1.0 / v['control_period'])
        self.world = None
        self._learner = _External()
        self.agent = None
        self.loop = None              # the world, critic, pairer and Agent, stepped in order
        self._pending = None          # the observation waiting for the Gymnasium agent
        self._probe = None            # (guessed action, the Agent's decision, its state after)
        self._guess = 0               # the last discrete answer (an action or ABSTAIN)
        self._speculate = self.options['action'] == 'discrete'
        self._abstain = False
        self._ended = None            # (obs, info) of an episode that ended inside reset()
        self._trail = []

    # ------------------------------------------------------------------ spaces
    def _action_space(self):
        if self.options['action'] == 'discrete':
            return spaces.Discrete(N_ACTIONS)
        # Normalised (Gymnasium's advice for Box actions): (linear / max_linear,
        # angular / max_angular), each in [-1, 1].
        return spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def _observation_space(self):
        if self.options['observation'] == 'features':
            return spaces.Box(0.0, 1.0, (N_FEATURES,), dtype=np.float64)
        n = self.options['n_beams']
        diagonal = math.hypot(*self.spec_world.size)
        low = np.concatenate([np.full(n, self.options['range_min']), [0.0, -math.pi, -math.pi]])
        high = np.concatenate([np.full(n, self.options['range_max']),
                               [diagonal, math.pi, math.pi]])
        return spaces.Box(low, high, dtype=np.float64)

    # ------------------------------------------------------------------ episodes
    def reset(self, *, seed=None, options=None):
        """Start an episode. With ``seed`` a fresh World of that seed starts its episode 0 (the
        headless runner's first episode with that seed); without, the next episode of the
        current World (the headless runner's next episode)."""
        super().reset(seed=seed)
        self._ended = None
        self._guess = 0
        self._abstain = False
        if options:
            raise OptionError('%s: reset takes no options, got %r' % (ENV_ID, options))
        if seed is not None or self.world is None:
            world_seed = seed if seed is not None else int(self.np_random.integers(2 ** 31))
            self.world = World(self.spec_world, seed=int(world_seed), **self._sim)
            self.agent = Agent(self._learner, self.agent_config, seed=int(world_seed))
            self.loop = ControlLoop(self.world, self.agent, self.award_config)
        self.loop.begin_episode()
        # What the gap in the stamps makes the nodes do: forget the last episode's records.
        self.loop.end_episode()
        self._wall0 = time.perf_counter()
        self._start = self.world.pose
        self._turns = 0
        self._awards = [0, 0]            # awards > 0, awards < 0 this episode
        self._trail = [self.world.pose[:2]]
        obs, info = self._run(None)
        if self.world.done:
            self._ended = (obs.copy(), info)
        return obs, info

    def step(self, action):
        if self._ended is not None:
            # The episode ended before the Gymnasium agent's first decision (rules or goal
            # seeking finished it inside reset): this step reports that end; the action is
            # not used.
            self.action_space.contains(action)
            (obs, info), self._ended = self._ended, None
            info = copy.deepcopy(info)
            reward = info['award']['value']
            return (obs, reward, self.world.outcome in ('goal', 'collision'),
                    self.world.outcome == 'timeout', info)
        if self.world is None or self._pending is None:
            raise RuntimeError('%s: call reset() before step() (the episode has ended)'
                               % ENV_ID)
        return self._run(action)

    # ------------------------------------------------------------------ the loop
    def _decide_with(self, action):
        """The Agent's decision for the pending observation, now with the Gymnasium agent's
        discrete action as its learner's answer: the Agent maps it to a Twist through its
        TurnExecutor, or (a rule base may refuse a learner's choice) carries out its own."""
        if not (type(action) is int and 0 <= action < N_ACTIONS) and \
                not self.action_space.contains(action):
            raise ValueError('%s: action must be an integer in [0, %d), got %r'
                             % (ENV_ID, N_ACTIONS, action))
        action = int(action)
        guess, probed, after = self._probe
        if self._abstain:
            self._abstain, action = False, ABSTAIN
        # The next probe's guess: this answer (a learner that abstained, such as ``rules``,
        # likely abstains again; a policy often repeats its action).
        self._guess = action
        if action is guess or action == guess:
            # The probe already answered with this very action: its decision stands (the
            # Agent is deterministic given its state, the observation and the answer).
            _restore(after)
            return probed
        learner = self._learner
        learner.answer, learner.asked = action, None
        try:
            d = self.loop.decide(self._pending)
        finally:
            learner.answer = None
        if learner.asked is None:       # the probe said it would ask: a broken promise
            raise RuntimeError('%s: the Agent did not ask for the action it was asked for'
                               % ENV_ID)
        return d

    def sectors(self):
        """The 12 sector distances (m) of the observation waiting for an action, reduced from
        its scan as the Agent reduces it (for a learner that reads sectors, pose and goal
        instead of the 15-vector: bug2 through the adapter)."""
        if self._pending is None:
            raise RuntimeError('%s: no observation waits for an action' % ENV_ID)
        return reduce_scan(self._pending.ranges, *self.loop.scan_meta).distances

    def abstain(self):
        """Make the next ``step`` answer the Agent as a learner without a model would (no
        outputs: the Agent's own rule acts and the step's action is not used). For the learner
        adapter, so the ``rules`` learner runs exactly as in the headless runner."""
        if self.options['action'] != 'discrete':
            raise ValueError('%s: abstain() needs discrete actions' % ENV_ID)
        self._abstain = True

    def _twist(self, action):
        """(linear, angular) of a normalised twist action."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError('%s: a twist action is (linear, angular), got %r'
                             % (ENV_ID, action))
        self.agent.turn.cancel()
        scale = (self.options['max_linear'], self.options['max_angular'])
        # Clipped to [-1, 1]; a non-finite value passes on: the World replaces the command by
        # (0, 0) and says so (info['invalid_command']).
        return tuple(float(np.clip(x, -1.0, 1.0)) * scale[i] if math.isfinite(x) else float(x)
                     for i, x in enumerate(a))

    def _run(self, action):
        """Carry out ``action`` (None at reset) and the periods after it until the Gymnasium
        agent has to decide again or the episode ends."""
        loop, world, agent = self.loop, self.world, self.agent
        awards, progress, visible = [], 0.0, False
        components = dict.fromkeys(COMPONENTS, 0.0)
        first = None
        periods = 0
        invalid = False
        collided = False
        accepted = False
        if action is not None:
            if self.options['action'] == 'discrete':
                d = self._decide_with(action)
                accepted = d.mode == MODEL
                if d.action in TURNS:
                    self._turns += 1
                linear, angular = d.linear, d.angular
            else:
                linear, angular = self._twist(action)
                accepted = True
            result = loop.act(linear, angular)
            invalid, collided = result.invalid_command, result.collided
            periods = 1
            self._trail.append(world.pose[:2])
        while True:
            # The observation, and the award of the period before it (the events' components
            # added by the loop's pairer, in the sim's order).
            observation = loop.observe()
            award = observation.award
            if award is not None:
                for name, v in award.components.items():
                    components[name] += float(v)
                awards.append(award.value)
                progress += award.progress
                visible = award.visible
                if award.value > 0:
                    self._awards[0] += 1
                elif award.value < 0:
                    self._awards[1] += 1
                if first is None and action is not None and periods == 1:
                    first = award.value
            # The Agent answers every observation, the terminal one too, as in the runner. A
            # probe: if it asks its learner, the Gymnasium agent must answer, so what the probe
            # changed is undone and the Agent decides again in the next step().
            # The probe answers with a guess, the last action (policies often repeat one); if
            # the guess is the action, step() keeps the probe's decision, else it decides anew.
            learner = self._learner
            learner.asked = learner.noted = None
            learner.answer = self._guess if self._speculate else None
            state = _state_of(agent)
            try:
                d = loop.decide(observation)
            finally:
                learner.answer = None
            asked = learner.asked is not None
            if observation.done:
                break
            if asked:
                guess = self._guess if self._speculate else None
                self._probe = (guess, d, _state_of(agent))
                _restore(state)
                break
            if d.action in TURNS:
                self._turns += 1
            result = loop.act(d.linear, d.angular)
            invalid |= result.invalid_command
            collided |= result.collided
            periods += 1
            self._trail.append(world.pose[:2])
        self._pending = None if world.done else observation
        x = self._learner.asked if asked else None
        noted = self._learner.noted if asked else None
        pose, goal = observation.pose, observation.goal
        obs = self._observation(observation.ranges, pose, goal, x)
        reward = float(sum(awards))
        # rest: the awards of the periods after the decision's own (rule, goal-seeking and
        # maneuver periods), in order; the Agent gives them to a learner's award_only.
        rest = tuple(float(a) for a in (awards[1:] if first is not None else awards))
        info = self._info(pose, goal, accepted, asked, periods, dict(
            value=reward, decision=float(first) if first is not None else 0.0,
            judged=first is not None, rest=rest, progress=float(progress),
            visible=bool(visible), periods=len(awards), components=components), invalid,
            collided, noted)
        if action is None:
            return obs, info
        terminated = world.outcome in ('goal', 'collision')
        truncated = world.outcome == 'timeout'
        return obs, reward, terminated, truncated, info

    def _observation(self, ranges, pose, goal, x):
        if self.options['observation'] == 'features':
            if x is None:
                range_max = self.loop.scan_meta[3]
                sectors = reduce_scan(ranges, *self.loop.scan_meta)
                x = make_features(sectors.distances, range_max, pose, goal,
                                  self.agent_config.features)
            return np.asarray(x, dtype=np.float64)
        # REP 117: +inf (no return) reads range_max, -inf (too close) range_min.
        lo, hi = self.observation_space.low, self.observation_space.high
        r = np.where(ranges == np.inf, hi[0], np.where(ranges == -np.inf, lo[0], ranges))
        r = np.nan_to_num(r, nan=hi[0])
        distance, bearing = target_geometry(pose, goal)
        obs = np.concatenate([r, [distance, bearing, pose[2]]])
        return np.clip(obs, lo, hi)

    def _info(self, pose, goal, accepted, asked, periods, award, invalid, collided, noted):
        w = self.world
        distance, bearing = target_geometry(pose, goal)
        info = dict(pose=np.array(pose), goal=np.array(goal), outcome=w.outcome,
                    episode_number=w.episode, steps=w.steps, accepted=bool(accepted),
                    model_zone=bool(asked),
                    decision_kind=noted[0] if noted else None,
                    rule_action=noted[1] if noted else -1,
                    periods=periods, award=award, target_distance=distance,
                    target_bearing=bearing, collided=bool(collided),
                    invalid_command=bool(invalid))
        if w.done:
            info['episode_row'] = self._episode_row()
        return info

    def _episode_row(self):
        """The per-episode figures of the run folder's episodes.csv (runlog.EpisodeRow names;
        the learner's cluster counts are left to whoever knows the learner)."""
        w = self.world
        gx, gy = w.goal
        straight = math.hypot(gx - self._start[0], gy - self._start[1])
        length = w.path_length
        return dict(episode=w.episode, outcome=w.outcome, success=w.outcome == 'goal',
                    steps=w.steps, sim_time=w.episode_time, path_length=length,
                    straight_line=straight,
                    path_ratio=length / straight if straight > 0 else math.nan,
                    collisions=w.collisions, turns=self._turns,
                    turns_per_m=self._turns / length if length > 0 else math.nan,
                    awards_pos=self._awards[0], awards_neg=self._awards[1],
                    wall_time=time.perf_counter() - self._wall0)

    # ------------------------------------------------------------------ rendering
    def render(self):
        """An RGB image (H x W x 3, uint8) of the world and this episode's path, drawn with
        :func:`sim_node.plotting.draw_world`; None without ``render_mode='rgb_array'``."""
        if self.render_mode != 'rgb_array':
            return None
        from matplotlib import patches
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from sim_node.plotting import draw_world
        fig = Figure(figsize=(4, 4), dpi=80)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        draw_world(ax, self.spec_world)
        if self.world is not None:
            xy = np.asarray(self._trail, dtype=float).reshape(-1, 2)
            ax.plot(xy[:, 0], xy[:, 1], color='tab:purple', linewidth=1.2, zorder=5)
            x, y, yaw = self.world.pose
            r = self.spec_world.robot_radius
            ax.add_patch(patches.Circle((x, y), r, color='tab:purple', zorder=6))
            ax.plot([x, x + 2.5 * r * math.cos(yaw)], [y, y + 2.5 * r * math.sin(yaw)],
                    color='black', zorder=7)
        ax.set_title('%s: episode %d' % (self.spec_world.name,
                                         self.world.episode if self.world else -1))
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        self.world = None
        self._pending = None
        self._ended = None
