"""The control loop (navigation/loop.py): one observation's steps in the lockstep graph's order
over a duck-typed world, the stamps' gap between episodes, and the one loop the headless runner
and the Gymnasium environment share."""
import math
import subprocess
import sys
from types import SimpleNamespace

import gymnasium as gym
import numpy as np

from uhlm_ros.experiments.headless import run_headless, RunConfig
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym.adapter import build_learner, run_learner
from uhlm_ros.navigation import agent as agent_module
from uhlm_ros.navigation.award import AwardConfig
from uhlm_ros.navigation.loop import ControlLoop, key_of

PERIOD = 0.5


class LineWorld:
    """A robot on a line toward a goal at x = 5: each step moves it by linear * PERIOD; an
    episode reaches the goal after ``length`` steps; ``contacts`` are steps that touch."""

    angle_min, angle_increment, range_min, range_max = -math.pi, math.pi / 6, 0.0, 6.0
    control_period = PERIOD
    goal = (5.0, 0.0)

    def __init__(self, length=3, contacts=()):
        self.length, self.contacts = length, set(contacts)
        self.tick, self.episode, self.steps, self.x = 0, -1, 0, 0.0
        self.done, self.outcome = True, None

    @property
    def time(self):
        return self.tick * PERIOD

    @property
    def pose(self):
        return (self.x, 0.0, 0.0)

    def scan(self):
        return np.full(12, 6.0)

    def reset(self):
        if self.episode >= 0:
            self.tick += 1          # as World: a reset takes one control period
        self.episode += 1
        self.steps, self.x, self.done, self.outcome = 0, 0.0, False, None

    def step(self, linear, angular):
        self.tick += 1
        self.steps += 1
        self.x += linear * PERIOD
        if self.steps == self.length:
            self.done, self.outcome = True, 'goal'
        return SimpleNamespace(collided=self.steps in self.contacts)


class Calls:
    """An Agent that writes down what the loop asks of it."""

    def __init__(self):
        self.learner = SimpleNamespace(n_clusters=7, vigilance_=0.5)
        self.calls = []

    def apply_award(self, key, value):
        self.calls.append(('learn', key, value))
        return 'learned %d' % key

    def decide(self, key, ranges, angle_min, angle_inc, range_min, range_max, pose, goal):
        self.calls.append(('decide', key))
        return SimpleNamespace(linear=1.0, angular=0.0)

    def end_episode(self):
        self.calls.append(('end',))


def _episode(loop):
    loop.begin_episode()
    steps = []
    while not steps or not steps[-1].observation.done:
        steps.append(loop.run_step())
    loop.end_episode()
    return steps


def test_one_step_judges_k_minus_1_learns_then_decides_k_then_acts():
    world, agent = LineWorld(length=3), Calls()
    loop = ControlLoop(world, agent, AwardConfig(goal_award=10.0, collision_award=-5.0))
    world.contacts = {2}
    steps = _episode(loop)
    keys = [s.observation.key for s in steps]
    assert keys == [key_of(t * PERIOD) for t in range(4)]
    assert steps[0].observation.award is None and steps[0].learned is None
    awards = [s.observation.award for s in steps[1:]]
    assert [a.key for a in awards] == keys[:-1]              # observation k judges step k-1
    assert [a.components['collision'] for a in awards] == [0.0, -5.0, 0.0]
    assert [a.components['goal'] for a in awards] == [0.0, 0.0, 10.0]
    assert [s.learned for s in steps[1:]] == ['learned %d' % k for k in keys[:-1]]
    expected = [('decide', keys[0])]
    for a, k in zip(awards, keys[1:]):
        expected += [('learn', a.key, a.value), ('decide', k)]
    assert agent.calls == expected + [('end',)]
    assert [s.result is None for s in steps] == [False, False, False, True]   # terminal: none
    assert world.steps == 3 and all(s.clusters == 7 and s.vigilance == 0.5 for s in steps)
    assert [(s.observation.episode, s.observation.step) for s in steps] == \
        [(0, 0), (0, 1), (0, 2), (0, 3)]


def test_episodes_are_two_periods_apart_in_the_stamps():
    """World's reset takes one period; the loop adds the sim node's extra one."""
    world, agent = LineWorld(length=2), Calls()
    loop = ControlLoop(world, agent, AwardConfig())
    first = _episode(loop)
    second = _episode(loop)
    period = key_of(PERIOD)
    assert second[0].observation.key - first[-1].observation.key == 2 * period
    assert second[0].observation.award is None      # never judged across episodes
    assert world.time == (len(first) + len(second) - 1) * PERIOD    # world time: one period


def test_the_loop_imports_neither_rclpy_nor_the_simulator():
    code = ('import sys, uhlm_ros.navigation.loop; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "pymunk")]; '
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_gym_and_the_headless_runner_stamp_the_same_observations(monkeypatch):
    """Both run the same loop: the Agent sees the same keys, across episodes too."""
    keys = []
    decide = agent_module.Agent.decide

    def spy(self, key, *args):
        keys.append(key)
        return decide(self, key, *args)

    monkeypatch.setattr(agent_module.Agent, 'decide', spy)
    run_headless(RunConfig(world='one_obstacle', episodes=3, seed=0, learner='rules',
                           controller={'rules': 'simple'}))
    headless, keys[:] = sorted(set(keys)), []
    env = gym.make('UHLMNav-v0', control='hybrid', rules='simple')
    run_learner(env, build_learner('rules', seed=0, rules='simple'), 3, seed=0)
    assert sorted(set(keys)) == headless and len(headless) > 100
