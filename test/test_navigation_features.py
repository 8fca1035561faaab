"""The 15-vector: sector reduction, REP 117 handling, normalisation."""
import math

import numpy as np
import pytest

from uhlm_ros.navigation.features import (FeatureConfig, make_features, N_FEATURES, reduce_scan,
                                          target_geometry, wrap_angle)

A12 = dict(angle_min=-math.pi, angle_increment=math.pi / 6, range_min=0.05, range_max=6.0)


def test_twelve_beams_map_one_to_one():
    ranges = np.arange(1.0, 13.0) * 0.4
    s = reduce_scan(ranges, **A12)
    assert s.n_valid == 12
    np.testing.assert_allclose(s.distances, ranges)


def test_rep117_values():
    ranges = np.full(12, 3.0)
    ranges[0] = np.inf      # no return: free up to range_max
    ranges[1] = -np.inf     # too close to measure: range_min
    ranges[2] = np.nan      # error: discarded
    ranges[3] = 7.5         # beyond range_max: discarded
    ranges[4] = 0.01        # below range_min: discarded
    s = reduce_scan(ranges, **A12)
    assert s.distances[0] == 6.0
    assert s.distances[1] == 0.05
    assert s.distances[2] == 6.0 and s.distances[3] == 6.0 and s.distances[4] == 6.0
    assert s.n_valid == 9
    assert np.all(np.isfinite(s.distances))


def test_many_beams_nearest_per_sector():
    n = 360
    ranges = np.full(n, 5.0)
    inc = 2 * math.pi / n
    # beam at +3 degrees (sector 6, straight ahead) reads 1.0; at +16 degrees -> sector 7
    ranges[180 + 3] = 1.0
    ranges[180 + 16] = 2.0
    s = reduce_scan(ranges, angle_min=-math.pi, angle_increment=inc, range_min=0.0,
                    range_max=6.0)
    assert s.distances[6] == 1.0
    assert s.distances[7] == 2.0
    assert s.distances[5] == 5.0


def test_scan_starting_at_zero_angle_is_rotated_into_sectors():
    # angle_min = 0 (beam 0 straight ahead): beam 0 belongs to sector 6
    ranges = np.full(12, 4.0)
    ranges[0] = 1.5
    s = reduce_scan(ranges, angle_min=0.0, angle_increment=math.pi / 6, range_min=0.0,
                    range_max=6.0)
    assert s.distances[6] == 1.5


def test_empty_and_all_nan_scans_have_no_valid_sector():
    assert reduce_scan([], **A12).n_valid == 0
    assert reduce_scan([math.nan] * 12, **A12).n_valid == 0


@pytest.mark.parametrize('bad', [dict(range_max=0.0), dict(range_max=math.inf),
                                 dict(range_min=-1.0), dict(range_min=7.0),
                                 dict(angle_increment=math.nan)])
def test_bad_metadata_raises(bad):
    meta = dict(A12, **bad)
    with pytest.raises(ValueError):
        reduce_scan(np.ones(12), **meta)


def test_features_normalised_by_hand():
    sectors = np.full(12, 3.0)
    pose = (1.0, 1.0, math.pi / 2)      # facing +y
    goal = (6.0, 1.0)                   # 5 m to the +x side: bearing -90 degrees
    x = make_features(sectors, 6.0, pose, goal, FeatureConfig(target_distance_scale=10.0))
    assert x.shape == (N_FEATURES,)
    np.testing.assert_allclose(x[:12], 0.5)
    assert x[12] == pytest.approx(0.5)
    assert x[13] == pytest.approx(0.25)        # (-pi/2 + pi) / 2pi
    assert x[14] == pytest.approx(0.75)        # (pi/2 + pi) / 2pi
    xa = make_features(sectors, 6.0, pose, goal, FeatureConfig(target_direction='absolute'))
    assert xa[13] == pytest.approx(0.5)        # bearing 0 in the odom frame
    assert np.all((x >= 0) & (x <= 1))


def test_features_reject_non_finite_pose():
    with pytest.raises(ValueError):
        make_features(np.ones(12), 6.0, (math.nan, 0.0, 0.0), (1.0, 1.0))


def test_target_geometry():
    d, b = target_geometry((0.0, 0.0, math.pi), (-2.0, 0.0))
    assert d == pytest.approx(2.0)
    assert b == pytest.approx(0.0, abs=1e-12)


def _reference_reduce(r, angle_min, angle_increment, range_min, range_max, n_sectors=12):
    """Beam by beam: the nearest valid reading per sector, the sector of the nearest centre."""
    out = [float(range_max)] * n_sectors
    seen = set()
    for k, v in enumerate(r):
        a = angle_min + angle_increment * k
        v = range_max if v == math.inf else (range_min if v == -math.inf else v)
        if not (math.isfinite(a) and math.isfinite(v) and range_min <= v <= range_max):
            continue
        j = int(np.rint((wrap_angle(a) + math.pi) / (2.0 * math.pi / n_sectors))) % n_sectors
        out[j] = min(out[j], v)
        seen.add(j)
    return out, len(seen)


def test_reduce_scan_is_the_beam_by_beam_reduction_on_random_scans():
    """Random scans of any beam count and geometry (sparse ones leave sectors without a beam;
    wrapped ones start anywhere), with NaN, infinities and readings outside the range: the
    cached sector layout gives the beam-by-beam minima exactly, and the count of sectors with a
    valid reading; the same geometry again (its layout from the cache) as well."""
    rng = np.random.default_rng(3)
    for trial in range(200):
        n = int(rng.integers(1, 400))
        angle_min = float(rng.uniform(-10.0, 10.0))
        angle_increment = float(rng.choice([-1.0, 1.0]) * rng.uniform(1e-3, 1.5))
        range_min, range_max = float(rng.uniform(0.0, 0.2)), float(rng.uniform(1.0, 8.0))
        for _ in range(2):
            r = rng.uniform(-1.0, 10.0, n)
            r[rng.random(n) < 0.1] = math.nan
            r[rng.random(n) < 0.1] = math.inf
            r[rng.random(n) < 0.05] = -math.inf
            s = reduce_scan(r, angle_min, angle_increment, range_min, range_max)
            ref, n_valid = _reference_reduce(r, angle_min, angle_increment, range_min,
                                             range_max)
            assert s.distances.tolist() == ref, trial
            assert s.n_valid == n_valid, trial
