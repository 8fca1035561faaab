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


def _drive_cluttered(prepare, rules, steps=400, max_angular=None):
    """Decisions of an Agent driving the cluttered world, with or without prepare() before each
    decide() (as the lockstep controller calls it while the critic judges). ``max_angular``
    below a 30-degree turn per period makes turns multi-step maneuvers."""
    from sim_node.world import World
    from uhlm_ros.learners import make
    from uhlm_ros.navigation.actions import TwistLimits
    world = World('cluttered', seed=3)
    world.reset()
    limits = TwistLimits() if max_angular is None else TwistLimits(max_angular=max_angular)
    agent = Agent(make('random', seed=1), AgentConfig(rules=rules, limits=limits), seed=2)
    meta = (world.angle_min, world.angle_increment, world.range_min, world.range_max)
    out = []
    for k in range(steps):
        scan, pose = world.scan(), world.pose
        if prepare:
            agent.prepare(k, scan, *meta, pose, world.goal)
        d = agent.decide(k, scan, *meta, pose, world.goal)
        out.append((d.mode, d.action, d.linear, d.angular))
        world.step(d.linear, d.angular)
        if world.done:
            world.reset()
            agent.end_episode()
    goal_map = agent.follower.goal_map
    return out, (goal_map.replans if goal_map is not None else None)


@pytest.mark.parametrize('rules,max_angular', [('map', None), ('map', 0.6),
                                               ('boundary', None), ('simple', None)])
def test_prepare_before_decide_changes_no_decision(rules, max_angular):
    """prepare() does decide()'s learning-free part early: the same decisions and the same
    number of plans as decide() alone (no observation marked twice, none marked that decide
    would not have marked: during a multi-step turn it leaves the map alone)."""
    alone = _drive_cluttered(False, rules, max_angular=max_angular)
    early = _drive_cluttered(True, rules, max_angular=max_angular)
    assert early == alone
    assert len({a for _, a, _, _ in alone[0]}) > 1             # it did drive
    if max_angular is not None:
        assert any(m == 'maneuver' for m, _, _, _ in alone[0])


def test_a_prepared_result_is_used_only_for_its_own_observation():
    """prepare() for one observation, decide() for another: decide computes afresh."""
    from sim_node.world import World
    from uhlm_ros.learners import make
    world = World('one_obstacle', seed=0)
    world.reset()
    agent = Agent(make('rules'), AgentConfig(rules='map'))
    meta = (world.angle_min, world.angle_increment, world.range_min, world.range_max)
    scan, pose = world.scan(), world.pose
    agent.prepare(1, scan, *meta, pose, world.goal)
    assert agent._take_prepared(2, scan, pose, world.goal) is None       # another key
    agent.prepare(1, scan, *meta, pose, world.goal)
    assert agent._take_prepared(1, scan, pose, (0.0, 0.0)) is None       # another goal
    agent.prepare(1, scan, *meta, pose, world.goal)
    assert agent._take_prepared(1, scan, pose, world.goal) is not None
    assert agent._take_prepared(1, scan, pose, world.goal) is None       # taken once
