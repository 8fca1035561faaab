"""Bounded arithmetic: no NaN or inf from overflow in the critic, the features and the
wire helpers, and no 'nan'/'inf' strings in records. Each test names the input that broke."""
import csv
import math
import warnings

import numpy as np
import pytest

from uhlm_ros.navigation.award import Critic, target_visible
from uhlm_ros.navigation.features import (make_features, MAX_COORDINATE, N_SECTORS, reduce_scan,
                                          target_geometry)
from uhlm_ros.navigation.wire import (max_step_gap, parse_record_float, quaternion_to_yaw,
                                      record_float, yaw_to_quaternion)
from uhlm_ros.runlog import RunRecorder

HUGE = 1.7e308
A12 = dict(angle_min=-math.pi, angle_increment=math.pi / 6, range_min=0.05, range_max=6.0)


def test_huge_goal_gives_a_finite_award():
    """The issue's case: goal (1.7e308, 1.7e308) made inf - inf = NaN in the progress."""
    critic = Critic()
    goal = (HUGE, HUGE)
    assert critic.observe(0, (1.0, 1.0, 0.0), goal, False) is None
    award = critic.observe(1, (1.3, 1.4, 0.0), goal, False)
    assert award is not None and math.isfinite(award.progress)
    assert award.value == 1                  # moved north-east: closer to a north-east goal
    award = critic.observe(2, (-HUGE, -HUGE, 0.0), goal, False)
    assert award is None                     # a jump no command can make: not judged


def test_critic_skips_non_finite_pose_or_goal_and_the_next_step():
    critic = Critic()
    critic.observe(0, (1.0, 1.0, 0.0), (5.0, 5.0), False)
    assert critic.observe(1, (math.nan, 1.0, 0.0), (5.0, 5.0), False) is None
    assert critic.observe(2, (1.2, 1.0, 0.0), (5.0, 5.0), False) is None   # no previous
    assert critic.observe(3, (1.4, 1.0, 0.0), (math.inf, 5.0), False) is None
    assert critic.observe(4, (1.6, 1.0, 0.0), (5.0, 5.0), False) is None
    award = critic.observe(5, (1.8, 1.0, 0.0), (5.0, 5.0), False)
    assert award is not None and award.value == 1 and award.key == 4


@pytest.mark.parametrize('pose,goal', [((0.0, 0.0, 0.0), (HUGE, HUGE)),
                                       ((-HUGE, -HUGE, HUGE), (HUGE, HUGE)),
                                       ((HUGE, 0.0, -HUGE), (-HUGE, 0.0)),
                                       ((5e-324, -5e-324, 1e-300), (0.0, 0.0))])
def test_target_geometry_finite_for_any_finite_input(pose, goal):
    distance, bearing = target_geometry(pose, goal)
    assert math.isfinite(distance) and 0.0 <= distance <= 2.0 * math.sqrt(2) * MAX_COORDINATE
    assert -math.pi <= bearing <= math.pi


def test_target_geometry_unchanged_inside_the_bound():
    distance, bearing = target_geometry((1.0, 2.0, 0.3), (18.0, -7.5))
    assert distance == math.hypot(17.0, -9.5)
    assert bearing == pytest.approx(math.atan2(-9.5, 17.0) - 0.3)


def test_features_of_a_huge_goal_are_in_the_unit_box():
    x = make_features(np.full(N_SECTORS, 3.0), 6.0, (-HUGE, HUGE, HUGE), (HUGE, -HUGE))
    assert np.all(np.isfinite(x)) and np.all((x >= 0.0) & (x <= 1.0))
    assert x[12] == 1.0


def test_make_features_refuses_what_would_make_nan():
    with pytest.raises(ValueError, match='range_max'):
        make_features(np.full(N_SECTORS, 3.0), 0.0, (0.0, 0.0, 0.0), (1.0, 1.0))
    with pytest.raises(ValueError, match='range_max'):
        make_features(np.full(N_SECTORS, 3.0), math.inf, (0.0, 0.0, 0.0), (1.0, 1.0))
    with pytest.raises(ValueError, match='NaN'):
        make_features(np.full(N_SECTORS, math.nan), 6.0, (0.0, 0.0, 0.0), (1.0, 1.0))
    x = make_features(np.array([math.inf, -math.inf] * 6), 6.0, (0.0, 0.0, 0.0), (1.0, 1.0))
    assert list(x[:2]) == [1.0, 0.0]                      # infinities clip like REP 117


@pytest.mark.parametrize('angle_min,angle_increment', [(HUGE, HUGE), (-HUGE, HUGE),
                                                       (0.0, HUGE), (0.0, 1e300)])
def test_reduce_scan_with_overflowing_angles(angle_min, angle_increment):
    with warnings.catch_warnings():
        warnings.simplefilter('error')       # no overflow or invalid-cast warning either
        s = reduce_scan(np.full(1000, 2.0), angle_min, angle_increment, 0.05, 6.0)
    assert np.all(np.isfinite(s.distances))
    assert 1 <= s.n_valid <= N_SECTORS       # the beams with a finite angle still count


def test_reduce_scan_unchanged_for_a_normal_scan():
    ranges = np.linspace(0.5, 5.5, 12)
    ranges[3] = math.nan
    s = reduce_scan(ranges, **A12)
    assert s.n_valid == 11 and s.distances[3] == 6.0
    np.testing.assert_array_equal(np.delete(s.distances, 3), np.delete(ranges, 3))


def test_target_visible_with_hostile_values():
    for pose, goal in [((0.0, 0.0, 0.0), (HUGE, HUGE)), ((math.nan, 0.0, 0.0), (1.0, 1.0))]:
        assert target_visible(np.full(12, np.inf), -math.pi, math.pi / 6, pose, goal) in (
            True, False)
    assert not target_visible(np.full(12, 1.0), HUGE, HUGE, (0.0, 0.0, 0.0), (5.0, 0.0))


def test_quaternion_to_yaw_bounded():
    for yaw in np.linspace(-math.pi, math.pi, 101):   # unit quaternions: the formula, bit for bit
        x, y, z, w = yaw_to_quaternion(yaw)
        assert quaternion_to_yaw(x, y, z, w) == math.atan2(2.0 * (w * z + x * y),
                                                           1.0 - 2.0 * (y * y + z * z))
    assert quaternion_to_yaw(0.0, 0.0, 2.0, 2.0) == pytest.approx(math.pi / 2)  # normalised
    assert quaternion_to_yaw(0.0, 0.0, HUGE, HUGE) == pytest.approx(math.pi / 2)
    assert math.isfinite(quaternion_to_yaw(HUGE, HUGE, HUGE, HUGE))
    assert math.isfinite(quaternion_to_yaw(1e-320, 0.0, 0.0, 1e-320))
    assert math.isnan(quaternion_to_yaw(0.0, 0.0, 0.0, 0.0))
    assert math.isnan(quaternion_to_yaw(0.0, 0.0, math.inf, 1.0))
    assert math.isnan(quaternion_to_yaw(math.nan, 0.0, 0.0, 1.0))
    assert all(math.isnan(v) for v in yaw_to_quaternion(math.inf)[2:])   # was a ValueError


def test_max_step_gap_of_absurd_scan_times():
    assert max_step_gap(0.5) == 750_000_000
    for bad in (HUGE, math.inf, math.nan, 0.0, -0.5, 3600.5, 5e-324, 1e-7):
        assert max_step_gap(bad) is None    # HUGE: OverflowError in int(); 5e-324: a gap of 0


def test_record_floats_never_say_nan_or_inf():
    assert record_float(0.1) == '0.1' and record_float(np.float64(-2.5)) == '-2.5'
    assert [record_float(v) for v in (math.nan, math.inf, -math.inf, 'x', None)] == [''] * 5
    assert parse_record_float('0.1') == 0.1
    assert all(math.isnan(parse_record_float(t)) for t in ('', 'nan', 'inf', 'x', None))


def test_steps_csv_has_no_nan_strings(tmp_path):
    rec = RunRecorder()
    rec.decision(1, 0, 0, 0.5, (math.nan, math.inf, -math.inf), 'stop', -1, 0.0, 0.0, 0,
                 math.nan)
    rec.decision(2, 0, 1, 1.0, (1.0, 2.0, 0.25), 'model', 0, 0.5, 0.0, 1, 0.9)
    rec.episode_end(0, 'timeout', 2, 1.0, 0.0, 0, (5.0, 5.0))
    rec.write(str(tmp_path), plots=False)
    for name in ('steps.csv', 'episodes.csv'):
        with open(tmp_path / name) as f:
            text = f.read()
        assert 'nan' not in text.lower() and 'inf' not in text.lower(), text
    with open(tmp_path / 'steps.csv') as f:
        rows = list(csv.DictReader(f))
    assert [rows[0][k] for k in ('x', 'y', 'yaw', 'vigilance')] == [''] * 4
    assert [rows[1][k] for k in ('x', 'y', 'yaw', 'vigilance')] == ['1.0', '2.0', '0.25', '0.9']


def test_run_plots_survive_an_episode_without_step_records(tmp_path):
    """An episode end heard without its step records (a late monitor) has no trajectory: the
    plots skip it and say so, instead of failing the whole run folder."""
    from sim_node.world import load_world
    rec = RunRecorder()
    rec.decision(1, 0, 0, 0.5, (1.0, 1.0, 0.0), 'go', 0, 0.5, 0.0, 0, 0.9)
    rec.decision(2, 0, 1, 1.0, (1.5, 1.2, 0.0), 'go', 0, 0.5, 0.0, 0, 0.9)
    rec.episode_end(0, 'timeout', 2, 1.0, 0.5, 0, (5.0, 5.0))
    rec.episode_end(1, 'goal', 40, 20.0, 9.0, 0, (5.0, 5.0))     # no rows for episode 1
    rec.write(str(tmp_path), spec=load_world('one_obstacle'))
    assert (tmp_path / 'trajectories.png').stat().st_size > 0
    assert (tmp_path / 'learning_curve.png').stat().st_size > 0
