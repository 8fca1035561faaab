"""Fuzz the pure entry points every learning node calls.

Each property: the call raises nothing but its documented refusal (ValueError where the
docstring says so, nothing at all where it says "never raises"), returns no non-finite number
where a node would publish it or feed it to the model, and a valid call afterwards still gives
the expected answer.
"""
import math

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from uhlm_ros.learners import make as make_learner
from uhlm_ros.navigation.agent import Agent, STOP
from uhlm_ros.navigation.award import AwardConfig, Critic, target_visible
from uhlm_ros.navigation.features import (FeatureConfig, make_features, N_FEATURES, N_SECTORS,
                                          reduce_scan, target_geometry)
from uhlm_ros.navigation.wire import (max_step_gap, quaternion_to_yaw, record_float,
                                      through_odometry)
from uhlm_ros.params import agent_config, controller_params, defaults, hyper_parameters
from .fuzz_common import (arrays, assert_finite, fuzz, goals, hostile_floats, keys,
                          mixed_floats, poses, sane_floats, scan_meta, scan_ranges)

VALID_SCAN = (np.linspace(0.5, 5.5, 12), -math.pi, math.pi / 6, 0.05, 6.0)
MODES = ('rule', 'goal_seek', 'model', 'maneuver', STOP)


def _valid_reduce():
    return reduce_scan(*VALID_SCAN)


@fuzz
@given(ranges=scan_ranges(), meta=scan_meta())
def test_reduce_scan(ranges, meta):
    angle_min, angle_increment, range_min, range_max = meta
    try:
        s = reduce_scan(ranges, angle_min, angle_increment, range_min, range_max)
    except ValueError:
        assert not (math.isfinite(range_max) and range_max > 0.0 and math.isfinite(range_min)
                    and 0.0 <= range_min < range_max and math.isfinite(angle_min)
                    and math.isfinite(angle_increment)), 'refused valid metadata'
    else:
        assert s.distances.shape == (N_SECTORS,)
        assert_finite(s.distances, 'distances')
        assert np.all(s.distances >= range_min) and np.all(s.distances <= range_max)
        assert 0 <= s.n_valid <= N_SECTORS
    np.testing.assert_array_equal(_valid_reduce().distances, VALID_SCAN[0])


@fuzz
@given(sectors=st.one_of(arrays(lengths=(12,)), arrays()), range_max=hostile_floats(),
       pose=poses(), goal=goals(), scale=st.sampled_from((1e-3, 10.0, 1e4)),
       direction=st.sampled_from(('relative', 'absolute')))
def test_make_features(sectors, range_max, pose, goal, scale, direction):
    config = FeatureConfig(scale, direction)
    try:
        x = make_features(sectors, range_max, pose, goal, config)
    except ValueError:
        pass
    else:
        assert x.shape == (N_FEATURES,)
        assert_finite(x, 'features')
        assert np.all((x >= 0.0) & (x <= 1.0)), x
    x = make_features(np.full(N_SECTORS, 3.0), 6.0, (1.0, 1.0, 0.0), (11.0, 1.0))
    assert x[12] == 1.0 and x[13] == 0.5 and x[14] == 0.5


@fuzz
@given(pose=poses(), goal=goals())
def test_target_geometry(pose, goal):
    distance, bearing = target_geometry(pose, goal)    # never raises
    if all(math.isfinite(v) for v in (*pose, *goal)):
        assert math.isfinite(distance) and distance >= 0.0
        assert -math.pi <= bearing <= math.pi
    assert target_geometry((0.0, 0.0, 0.0), (3.0, 4.0)) == (5.0, pytest.approx(0.927295218))


@fuzz
@given(ranges=scan_ranges(), meta=scan_meta(), pose=poses(), goal=goals(),
       margin=st.sampled_from((0.0, 0.5, 10.0)))
def test_target_visible(ranges, meta, pose, goal, margin):
    visible = target_visible(ranges, meta[0], meta[1], pose, goal, margin)
    assert visible is True or visible is False
    assert target_visible(np.full(12, np.inf), -math.pi, math.pi / 6, (0.0, 0.0, 0.0),
                          (5.0, 0.0))


observation = st.tuples(keys(), poses(), goals(), st.booleans(),
                        st.one_of(st.none(), st.integers(-10, 10 ** 10),
                                  hostile_floats().map(max_step_gap)))


@fuzz
@given(sequence=st.lists(observation, max_size=30),
       config=st.builds(AwardConfig, visibility=st.sampled_from(('tiebreak', 'or', 'off')),
                        progress_epsilon=st.sampled_from((0.0, 1e-3, 1.0)),
                        max_step_distance=st.sampled_from((0.0, 2.0, 100.0))))
def test_critic_observe(sequence, config):
    critic = Critic(config)
    for key, pose, goal, visible, max_gap in sequence:
        award = critic.observe(key, pose, goal, visible, max_gap)   # never raises
        if award is not None:
            assert award.value in (-1, 0, 1)
            assert_finite(award.progress, 'award.progress')     # /award vector.y
    critic.config = AwardConfig()
    critic.observe(10 ** 15, (1.0, 1.0, 0.0), (9.0, 1.0), False)
    award = critic.observe(10 ** 15 + 1, (1.5, 1.0, 0.0), (9.0, 1.0), False)
    assert award is not None and award.value == 1 and award.progress == pytest.approx(0.5)


@fuzz
@given(scan_time=hostile_floats(), quaternion=st.tuples(*[hostile_floats()] * 4),
       pose=poses())
def test_wire_helpers(scan_time, quaternion, pose):
    gap = max_step_gap(scan_time)
    assert gap is None or (isinstance(gap, int) and gap > 0)
    yaw = quaternion_to_yaw(*quaternion)
    assert math.isnan(yaw) or -math.pi <= yaw <= math.pi
    if all(math.isfinite(v) for v in quaternion) and any(quaternion):
        assert math.isfinite(yaw), quaternion
    odom = through_odometry(pose)
    assert all(math.isfinite(a) == math.isfinite(b) for a, b in zip(odom, pose))
    assert_finite(record_float(scan_time), 'record')
    assert max_step_gap(0.5) == 750_000_000


def _learner_and_agent(name):
    values = defaults(controller_params())
    learner = make_learner(name, seed=0, ignore_unknown=True, **hyper_parameters(values))
    return learner, Agent(learner, agent_config(values), seed=0)


sane_observation = st.tuples(
    st.integers(0, 10 ** 12), arrays(values=sane_floats(0.0, 8.0), lengths=(12, 360)),
    st.just(-math.pi), st.sampled_from((math.pi / 6, 2 * math.pi / 360)), st.just(0.05),
    st.just(6.0), st.tuples(sane_floats(0, 20), sane_floats(0, 20), sane_floats(-4, 4)),
    st.tuples(sane_floats(0, 20), sane_floats(0, 20)))
hostile_observation = st.tuples(keys(), scan_ranges(), *[hostile_floats()] * 2,
                                *[st.one_of(hostile_floats(), st.sampled_from((0.05, 6.0)))] * 2,
                                poses(), goals())
awards = st.one_of(st.sampled_from((-1, 0, 1)), st.sampled_from((2, -2, 0.5)), mixed_floats())
step = st.one_of(
    st.tuples(st.just('decide'), st.one_of(sane_observation, hostile_observation)),
    st.tuples(st.just('award'), st.tuples(st.one_of(keys(), st.none()), awards)),
    st.tuples(st.just('end'), st.none()))


@fuzz
@given(steps=st.lists(step, max_size=25), name=st.sampled_from(('mlp_art_rl', 'mlp_rl', 'mlp')))
def test_agent_decide_and_apply_award(steps, name):
    learner, agent = _learner_and_agent(name)
    decided = []
    for kind, args in steps:
        if kind == 'decide':
            d = agent.decide(*args)                     # never raises: stops on bad input
            assert d.mode in MODES and -1 <= d.action <= 3
            assert_finite((d.linear, d.angular), 'command')       # /cmd_vel
            assert_finite(d.outputs, 'outputs')                   # /uhlm/steps
            decided.append(args[0])
        elif kind == 'award':
            key, award = args
            if key is None:
                key = decided[-1] if decided else 0
            try:
                learned = agent.apply_award(key, award)
            except ValueError:          # the documented refusal: an award that is not finite
                assert not math.isfinite(award)
            else:
                assert math.isfinite(award)
                if learned is not None:
                    assert_finite(learned.pose, 'learned.pose')
                    # A learner without ART reports vigilance NaN ("none"): the node must
                    # format it with wire.record_float (''), never as 'nan'.
                    if name == 'mlp_art_rl':
                        assert_finite(learned.info.vigilance, 'vigilance')
                    assert_finite(record_float(getattr(learned.info, 'vigilance', 0.0)),
                                  'vigilance record')
        else:
            agent.end_episode()
    assert_finite(learner.model._get_state(), 'learned state')     # nothing learned is lost
    d = agent.decide(10 ** 13, np.full(12, 6.0), -math.pi, math.pi / 6, 0.05, 6.0,
                     (5.0, 5.0, 0.0), (6.0, 5.5))
    assert d.mode != STOP and math.isfinite(d.linear) and math.isfinite(d.angular)
