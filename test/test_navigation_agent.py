"""The shared control step: decisions, award pairing by key, bad input."""
import math

import numpy as np
import pytest

from uhlm_ros.learners.base import Learner
from uhlm_ros.navigation.agent import Agent, AgentConfig, STOP
from uhlm_ros.navigation.policy import GOAL_SEEK, MODEL, RULE

META = (-math.pi, math.pi / 6, 0.0, 6.0)


class FakeLearner(Learner):
    """Outputs prefer one action; records every learning call."""

    learns = True
    n_clusters = 0
    vigilance = 0.0

    def __init__(self, prefer=1):
        self.prefer = prefer
        self.calls = []

    def predict(self, x):
        y = np.full(4, 0.1)
        y[self.prefer] = 0.9
        return y

    def learn(self, x, award, y=None):
        self.calls.append((np.array(x), award, np.array(y)))
        return ('learned', award)


def decide(agent, key, ranges, pose=(5.0, 5.0, 0.0), goal=(6.0, 5.0)):
    return agent.decide(key, ranges, *META, pose, goal)


def test_model_zone_uses_learner_and_pairs_awards_by_key():
    learner = FakeLearner(prefer=2)
    agent = Agent(learner)
    d1 = decide(agent, 't1', np.full(12, 6.0))         # target 1 m away: model zone
    assert d1.mode == MODEL and d1.action == 2
    assert d1.angular < 0 and d1.outputs[2] == pytest.approx(0.9)
    d2 = decide(agent, 't2', np.full(12, 6.0))
    assert agent.expects_award('t1') and agent.expects_award('t2')
    # awards arrive out of order: each goes to its own step's record
    assert agent.apply_award('t2', -1).award == -1
    assert agent.apply_award('t1', 1).info == ('learned', 1)
    assert [c[1] for c in learner.calls] == [-1, 1]
    # a duplicate or unknown award teaches nothing
    assert agent.apply_award('t1', 1) is None
    assert agent.apply_award('nope', 1) is None
    assert len(learner.calls) == 2
    assert d2.key == 't2'


def test_rule_and_goal_seek_steps_do_not_learn():
    learner = FakeLearner()
    agent = Agent(learner, AgentConfig(rules='simple'))
    far = decide(agent, 'a', np.full(12, 6.0), goal=(15.0, 5.0))
    assert far.mode == GOAL_SEEK and far.action == 0
    blocked = np.full(12, 6.0)
    blocked[6] = 0.3
    near = decide(agent, 'b', blocked)
    assert near.mode == RULE
    assert agent.apply_award('a', 1) is None and agent.apply_award('b', 1) is None
    assert learner.calls == []


def test_bad_scans_stop_the_robot():
    agent = Agent(FakeLearner())
    for ranges in ([], [math.nan] * 12, [-5.0] * 12):
        d = decide(agent, 'k', ranges)
        assert d.mode == STOP and d.linear == 0.0 and d.angular == 0.0 and d.reason
    d = agent.decide('k', np.ones(12), -math.pi, math.pi / 6, 0.0, -1.0, (0, 0, 0), (1, 1))
    assert d.mode == STOP
    d = decide(agent, 'k', np.ones(12), pose=(math.nan, 0.0, 0.0))
    assert d.mode == STOP


def test_end_episode_forgets_pending_records():
    learner = FakeLearner()
    agent = Agent(learner)
    decide(agent, 'x', np.full(12, 6.0))
    agent.end_episode()
    assert agent.apply_award('x', 1) is None


def test_pending_is_bounded():
    agent = Agent(FakeLearner(), AgentConfig(max_pending=3, rules='simple'))
    for k in range(5):
        decide(agent, k, np.full(12, 6.0))
    assert not agent.expects_award(0) and not agent.expects_award(1)
    assert agent.expects_award(4)


def test_invalid_award_value_raises():
    agent = Agent(FakeLearner())
    decide(agent, 'x', np.full(12, 6.0))
    for bad in (math.nan, math.inf, -math.inf, 'x', None):
        with pytest.raises(ValueError):
            agent.apply_award('x', bad)
    assert agent.expects_award('x')          # a refused award loses nothing
    assert agent.apply_award('x', 0.25).award == 0.25   # any finite award is accepted
