"""One robot's control loop in-process: the steps of one observation, in the order the lockstep
graph runs them, written once for the headless runner and the Gymnasium environment.

Per observation k (the sim node publishes the scan and the odometry of step k; the critic judges
step k-1; the controller learns from that award, then decides step k):

1. **observe** (:meth:`ControlLoop.observe`): the pose and the ranges pass through
   :mod:`~uhlm_ros.navigation.wire` (yaw through a quaternion, float32 ranges), exactly what the
   nodes receive over DDS; the goal and whether the target is visible;
2. **judge k-1** (in ``observe``): the :class:`~uhlm_ros.navigation.award.Critic` judges step
   k-1 from observation k, and the :class:`~uhlm_ros.navigation.award.EventPairer` adds the
   goal and collision components of the events stamped k (fed before the observation, as the
   sim publishes them);
3. **learn** (:meth:`ControlLoop.learn`): the :class:`~uhlm_ros.navigation.agent.Agent` learns
   from that award;
4. **decide k** (:meth:`ControlLoop.decide`): the Agent answers the observation, the terminal
   one too (the controller cannot know in-band that it is terminal);
5. **act** (:meth:`ControlLoop.act`): the world steps with the command. After the terminal
   observation no command is applied.

:meth:`ControlLoop.run_step` composes the five. Stamps: an observation's key is its sim time in
nanoseconds, plus the sim node's gap between episodes: it leaves one extra control period
before an episode's first observation, so the keys of two episodes are never one step apart.

Pure: no rclpy and no simulator import. The world is passed in and used through what
:class:`sim_node.world.World` offers: ``time``, ``pose``, ``scan()``, ``goal``, ``done``,
``outcome``, ``episode``, ``steps``, ``reset()``, ``step(linear, angular)`` (a result with
``collided``), ``control_period`` and the scan's ``angle_min``, ``angle_increment``,
``range_min`` and ``range_max``.

Several robots in one world: one ControlLoop per robot, its ``world`` the
:class:`sim_node.world.Robot` (which offers all of the above but ``reset()`` and ``step()``).
The caller resets the World and starts each loop with ``begin_episode(reset=False,
last_key=...)`` (the last observation of any robot, so all share the sim's stamps), runs
each robot's ``run_step(act=False)``, steps the World once for all of them
(``World.step_all``) and hands each loop its own result with :meth:`ControlLoop.stepped`.
With one robot that is exactly ``begin_episode()`` and ``run_step()``.
"""
from dataclasses import dataclass

import numpy as np

from uhlm_ros.navigation.award import Award, Critic, EventPairer, target_visible
from uhlm_ros.navigation.wire import as_float32, through_odometry


def key_of(sim_time):
    """Stamp key (ns) of an observation at ``sim_time`` seconds."""
    return int(round(sim_time * 1e9))


@dataclass(frozen=True, eq=False)
class Observation:
    """Observation ``key`` as the nodes receive it, with the award judged from it.

    ``episode`` and ``step``: the world's episode number and steps taken so far; ``award``: the
    award of step k-1 (with the events' components), None where nothing is judged (the first
    observation of an episode); ``done``: the terminal observation (no command follows)."""

    key: int
    episode: int
    step: int
    pose: tuple
    ranges: np.ndarray
    goal: tuple
    visible: bool
    award: Award
    done: bool


@dataclass(frozen=True, eq=False)
class Step:
    """One run of the loop: the observation (and its award), the learning step that award ran
    (None: nothing learned), the learner's cluster count and vigilance after learning and
    before deciding, the Agent's decision, and the world's step result (None after the
    terminal observation)."""

    observation: Observation
    learned: object
    clusters: int
    vigilance: float
    decision: object
    result: object


class ControlLoop:
    """The world, the critic, the event pairer and the agent of one robot, stepped in the
    lockstep graph's order (see the module docstring)."""

    def __init__(self, world, agent, award_config):
        self.world = world
        self.agent = agent
        self.critic = Critic(award_config)
        self.pairer = EventPairer(award_config)
        self.visible_margin = award_config.visible_margin
        # LaserScan metadata travels as float32 too.
        self.scan_meta = tuple(float(v) for v in as_float32(
            [world.angle_min, world.angle_increment, world.range_min, world.range_max]))
        self._period = key_of(world.control_period)
        self._offset = 0            # the sim node's extra periods between episodes, summed (ns)
        self._last_key = None       # the last observation's key
        self._collided = False      # the last step touched something

    @property
    def last_key(self):
        """The key of this loop's last observation (None before the first)."""
        return self._last_key

    def begin_episode(self, reset=True, last_key=None):
        """Start the world's next episode: the sim node's gap in the stamps (at least two
        periods after the last observation), a fresh critic. ``reset=False``: the caller has
        already reset the world (one World shared by several robots' loops); ``last_key``: the
        world's last observation when it was not this loop's (several robots: the robot that
        ended last), so that every robot's stamps stay the sim's."""
        world = self.world
        if reset:
            world.reset()
        last = self._last_key if last_key is None else last_key
        if last is not None:
            self._offset += max(0, last + 2 * self._period
                                - (key_of(world.time) + self._offset))
        self.critic.reset()
        self._collided = False

    def end_episode(self):
        """What the gap in the stamps makes the controller do at the next episode's first
        observation: the Agent forgets the records no award can reach and tells the learner."""
        self.agent.end_episode()

    def observe(self):
        """Observation k, and the award of step k-1 judged from it."""
        world = self.world
        key = key_of(world.time) + self._offset
        pose = through_odometry(world.pose)
        ranges = as_float32(world.scan())
        goal = world.goal
        angle_min, angle_inc = self.scan_meta[:2]
        visible = target_visible(ranges, angle_min, angle_inc, pose, goal, self.visible_margin)
        done = world.done
        # The sim's order: the collision and the episode's goal event, then the observation.
        if self._collided:
            self.pairer.event(key, 'collision')
        if done and world.outcome == 'goal':
            self.pairer.event(key, 'goal')
        award = self.critic.observe(key, pose, goal, visible)
        if award is not None:
            award = self.pairer.judged(key, award)
        self._last_key = key
        return Observation(key, world.episode, world.steps, pose, ranges, goal, visible, award,
                           done)

    def learn(self, award):
        """The Agent learns from ``award`` (None: nothing was judged); the learning step run,
        or None."""
        if award is None:
            return None
        return self.agent.apply_award(award.key, award.value)

    def decide(self, observation):
        """The Agent's decision for ``observation``."""
        o = observation
        return self.agent.decide(o.key, o.ranges, *self.scan_meta, o.pose, o.goal)

    def act(self, linear, angular):
        """The world steps with the command (m/s, rad/s); its step result."""
        return self.stepped(self.world.step(linear, angular))

    def stepped(self, result):
        """Take the step result of this loop's robot, computed elsewhere (``World.step_all``
        for several robots); returns it."""
        self._collided = result.collided
        return result

    def run_step(self, act=True):
        """Observe (and judge k-1), learn, decide k and, unless the observation is terminal
        or ``act`` is False (the caller steps the world and hands the result to
        :meth:`stepped`), act: one :class:`Step`."""
        observation = self.observe()
        learned = self.learn(observation.award)
        learner = self.agent.learner
        clusters, vigilance = learner.n_clusters, learner.vigilance_
        decision = self.decide(observation)
        result = None
        if act and not observation.done:
            result = self.act(decision.linear, decision.angular)
        return Step(observation, learned, clusters, vigilance, decision, result)


__all__ = ['ControlLoop', 'key_of', 'Observation', 'Step']
