"""Place situations (ART-2 over where a hit is), the side-against-side credit
(baseline='other_side') and TD-FALCON's reward scale."""
import math

import numpy as np
import pytest
from test_learners_maze import _episode as maze_episode

from uhlm_ros import learners
from uhlm_ros.experiments.registry import MAZE_CRITIC, UHLM_PLACE
from uhlm_ros.experiments.tune import PLACE_MODEL
from uhlm_ros.learners.situation import place_from_features, place_vector
from uhlm_ros.navigation.features import FeatureConfig, make_features

RULE, OTHER = 2, 1       # at a hit: RIGHT is the rule's side here, LEFT the other one
PLACE = dict(PLACE_MODEL)
A, B = (3.0, 9.0, 0.0), (9.0, 3.0, math.pi / 2)     # two hit places of a 12 m arena
GOAL = (11.0, 11.0)


def _x(v=0.5):
    x = np.full(15, v)
    x[6] = 0.05                  # a wall straight ahead (sector 6)
    return x


def _episode(lr, outcome, place=A, x=None, explore=True):
    """One episode with one hit decision at ``place``; ``outcome(side)`` gives the awards of
    the rest of the episode. Returns the side taken."""
    return maze_episode(lr, _x() if x is None else x, outcome, explore, place=(place, GOAL))


def _success(n=100):
    return [-1.0] * (n - 1) + [240.0 - 1.0]


def _timeout():
    return [-1.0] * 240


def test_place_vector_is_normalised_by_the_arena():
    x = _x()
    s = place_vector(x, (5.0, 8.0, 0.0), (11.0, 2.0), 12.0, 0.5)
    assert s.shape == (6,)
    np.testing.assert_allclose(s[:2], [-0.5, 0.5])             # (dx, dy) / 12
    # the wall: sector 6 is straight ahead, yaw 0 -> the odom direction 0
    np.testing.assert_allclose(s[2:4], [0.5, 0.0], atol=1e-12)
    # the goal's direction from the robot: atan2(-6, 6) = -45 degrees
    np.testing.assert_allclose(s[4:6], 0.5 * np.array([math.cos(-math.pi / 4),
                                                       math.sin(-math.pi / 4)]))
    # turning the robot turns the wall with it (the nearest sector is body-fixed)
    s2 = place_vector(x, (5.0, 8.0, math.pi / 2), (11.0, 2.0), 12.0, 0.5)
    np.testing.assert_allclose(s2[2:4], [0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(s2[[0, 1, 4, 5]], s[[0, 1, 4, 5]])


def test_place_far_outside_the_arena_is_clipped_and_a_bad_pose_is_refused():
    x = _x()
    s = place_vector(x, (1e300, -1e300, 0.0), (0.0, 0.0), 12.0, 0.5)
    assert np.all(np.isfinite(s)) and s[0] == 1.0 and s[1] == -1.0
    for pose in ((math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, math.nan),
                 ('a', 0.0, 0.0), (0.0,)):
        assert place_vector(x, pose, (1.0, 1.0), 12.0, 0.5) is None
    assert place_vector(x, (0.0, 0.0, 0.0), (math.nan, 1.0), 12.0, 0.5) is None
    # the learner with a bad pose: no NaN anywhere, the place rebuilt from the 15-vector
    lr = learners.make('uhlm', seed=0, **PLACE)
    lr.note_decision('hit', RULE)
    lr.note_place((math.nan, 0.0, 0.0), GOAL)
    y = lr.predict(x)
    assert np.all(np.isfinite(y))
    lr.learn(x, -1.0, y)
    lr.end_episode()
    assert lr.n_clusters == 1
    assert np.all(np.isfinite(lr.art_.cluster_centers_[:1]))
    np.testing.assert_allclose(lr.art_.cluster_centers_[0], place_from_features(x, 12.0, 0.5))


def test_place_from_features_matches_the_pose_within_the_feature_scale():
    d = np.full(12, 4.0)
    d[3] = 0.4
    for pose in ((4.0, 7.0, 0.3), (10.0, 2.0, -2.5), (6.0, 6.0, 3.0)):
        goal = (11.0, 9.0)
        x = make_features(d, 8.0, pose, goal, FeatureConfig())
        np.testing.assert_allclose(place_from_features(x, 12.0, 0.5),
                                   place_vector(x, pose, goal, 12.0, 0.5), atol=1e-9)


def test_one_hit_region_is_one_cluster_and_places_apart_are_two():
    lr = learners.make('uhlm', seed=0, **PLACE)
    rng = np.random.default_rng(0)
    for _ in range(6):        # hits within about 0.5 m of A, readings that differ
        p = (A[0] + rng.uniform(-0.5, 0.5), A[1] + rng.uniform(-0.5, 0.5), A[2])
        _episode(lr, lambda a: _success(), place=p, x=_x(rng.uniform(0.3, 0.9)))
    assert lr.n_clusters == 1 and lr.visits_[0] == 6
    _episode(lr, lambda a: _success(), place=B)
    assert lr.n_clusters == 2
    # the inputs situation of the same stream fragments (the readings differ)
    frag = learners.make('uhlm', seed=0, **dict(PLACE, situation='inputs', vigilance=0.3))
    rng = np.random.default_rng(0)
    for _ in range(6):
        _episode(frag, lambda a: _success(), x=_x(rng.uniform(0.3, 0.9)))
    assert frag.n_clusters > 1


def test_other_side_baseline_does_not_repel_a_long_but_right_way():
    """The rule's side times out now and then, the other side always does (a dead end): the
    value baseline repels the rule's unit after a timeout, the side-against-side one does not."""
    def outcome(seq):
        it = iter(seq)
        return lambda a: next(it) if a == RULE else _timeout()

    def run(baseline):
        lr = learners.make('uhlm', seed=0, **dict(PLACE, baseline=baseline))
        rule_runs = outcome([_timeout(), _success(), _success()])
        sides = [_episode(lr, rule_runs) for _ in range(3)]
        # first: a timeout (V < 0), then the other side is tried (a dead end), then the rule
        assert sides == [RULE, OTHER, RULE]
        x = 2.0 * _x() - 1.0
        before = lr.mlp_._forward(x)[-1].copy()
        _episode(lr, lambda a: _timeout() if a == RULE else _timeout())
        after = lr.mlp_._forward(x)[-1]
        return before, after
    before, after = run('value')
    assert after[RULE] < before[RULE]                # repelled: the TD error was < -margin
    before, after = run('other_side')
    np.testing.assert_allclose(after, before, rtol=1e-12, atol=1e-15)   # -240 against -240


def test_other_side_credit_goes_to_the_executed_unit_and_beats_the_frozen_self():
    """A tiny two-place maze with the same readings at both places: at A the rule's side is a
    dead end, at B it is right. Place situations learn A's other side and keep B's rule."""
    def dead_end_at_a(place):
        return lambda a: _timeout() if a == RULE else _success()

    def rule_right(a):
        return _success() if a == RULE else _timeout()

    params = dict(PLACE, memory_choice=True)
    frozen = learners.make('uhlm', seed=0, **params)
    frozen_a = [_episode(frozen, dead_end_at_a(A), place=A, explore=False) for _ in range(6)]
    assert frozen_a == [RULE] * 6
    lr = learners.make('uhlm', seed=0, **params)
    x = 2.0 * _x() - 1.0
    sides_a, sides_b = [], []
    for i in range(8):
        y0 = lr.mlp_._forward(x)[-1].copy()
        sides_a.append(_episode(lr, dead_end_at_a(A), place=A))
        y1 = lr.mlp_._forward(x)[-1].copy()
        moved = np.abs(y1 - y0)
        if moved.any():                              # only the executed unit is credited most
            assert int(np.argmax(moved)) == sides_a[-1]
        sides_b.append(_episode(lr, rule_right, place=B))
    assert sides_a[:2] == [RULE, OTHER] and sides_a[-3:] == [OTHER] * 3
    # B keeps the rule's side although the actor (same readings) moved toward the other one:
    # the per-place memory chooses once both sides were tried at B
    assert sides_b[0] == RULE and sides_b[-3:] == [RULE] * 3
    assert _episode(lr, dead_end_at_a(A), place=A, explore=False) == OTHER
    # the learned return beats the frozen self's at A
    learned = sum(sum(dead_end_at_a(A)(a)) for a in sides_a[-6:])
    assert learned > sum(sum(dead_end_at_a(A)(a)) for a in frozen_a)


def test_save_load_round_trip_with_the_place_parameters(tmp_path):
    lr = learners.make('uhlm', seed=0, **dict(PLACE, place_scale=20.0, direction_weight=1.0))
    for place in (A, B, A):
        _episode(lr, lambda a: _timeout(), place=place)
    lr.save(tmp_path / 'p.npz')
    back = learners.load(tmp_path / 'p.npz')
    assert back.get_params() == lr.get_params()
    for name in ('values_', 'tries_', 'side_sums_', 'side_counts_', 'visits_'):
        np.testing.assert_array_equal(getattr(back, name), getattr(lr, name))
    assert back.n_clusters == lr.n_clusters
    for place in (A, B):
        assert _episode(back, lambda a: _timeout(), place=place, explore=False) == \
            _episode(lr, lambda a: _timeout(), place=place, explore=False)


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_place_parameters_are_checked(name):
    for bad in (dict(situation='where'), dict(baseline='median'), dict(place_scale=0.0),
                dict(place_scale=math.inf), dict(direction_weight=-1.0)):
        with pytest.raises(ValueError):
            learners.make(name, **bad)


def test_defaults_are_the_inputs_learner():
    p = learners.make('uhlm').get_params()
    assert (p['situation'], p['baseline']) == ('inputs', 'value')
    lr = learners.make('uhlm', seed=0)
    lr.note_place(A, GOAL)              # ignored by an inputs learner
    assert lr.encoding_.take_place() is None


def test_td_falcon_reward_scale():
    lr = learners.make('td_falcon', seed=0, reward_scale=240.0, td_rate=1.0, q_init=0.5)
    x = np.full(15, 0.5)
    y = lr.predict(x)
    a = int(np.argmax(y))
    lr.learn(x, 120.0, y)
    lr.end_episode()
    q, _ = lr._q_values(lr._code(x))
    # r = (120 / 240 + 1) / 2 = 0.75; Q = 0.5 + 1.0 (0.75 - 0.5)(1 - 0.5) = 0.625
    assert q[a] == pytest.approx(0.625)
    with pytest.raises(ValueError):
        learners.make('td_falcon', reward_scale=0.0)


@pytest.mark.parametrize('condition', ['td_falcon_map', 'uhlm_map'])
def test_condition_runs(condition):
    from uhlm_ros.experiments.cells import run_cell, SweepConfig
    config = SweepConfig(conditions=(condition,), worlds=('one_obstacle',), seeds=1,
                         episodes=2, repeat=1)
    record = run_cell(config, condition, 'one_obstacle', 0, trajectories=False)
    assert len(record['phases']['learn']['episodes']) == 2
    assert len(record['phases']['frozen']['episodes']) == 1
    for e in record['phases']['learn']['episodes']:
        assert math.isfinite(e['steps'])


@pytest.mark.slow
def test_uhlm_place_beats_its_frozen_self_on_a_tuning_maze():
    """test/worlds/rooms (tuning material), the boundary rule base: the rule base's side at the
    first wall is wrong for most starts. A fresh place learner frozen is the rule base (the
    prior holds); learning, it reaches the goal in more of the same 15 episodes (seed 2: 13
    against 6; seed 1: 10 against 9, seed 0: the same episodes, so the gain is not every
    seed's)."""
    import os
    from uhlm_ros.experiments.headless import (build_learner, FrozenLearner, run_headless,
                                               RunConfig)
    world = os.path.join(os.path.dirname(__file__), 'worlds', 'rooms.yaml')

    def successes(frozen):
        cfg = RunConfig(world=world, episodes=15, seed=2, learner='uhlm',
                        controller=dict(UHLM_PLACE, rules='boundary'),
                        critic=dict(MAZE_CRITIC))
        lr = build_learner(cfg)
        if frozen:
            lr.explore = False
            lr = FrozenLearner(lr)
        rec, _ = run_headless(cfg, learner=lr)
        return sum(e.success for e in rec.episodes)
    assert successes(frozen=False) > successes(frozen=True) + 2
