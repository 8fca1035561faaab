"""ART-2 teacher: hand-computed updates, vigilance, cap, growth and vectorised speed."""
import math
import time

import numpy as np
import pytest

from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.teacher import Teacher


def test_update_by_hand_is_running_mean():
    art = ART2(2, vigilance=2.0)
    first = art.present([0.0, 0.0])
    assert first.created and first.target is None and math.isinf(first.distance)
    out = art.present([1.0, 0.0])
    # w += (y - w) / (1 + N), N = 1 (the creating pattern): (0,0) + (1,0)/2
    assert not out.created and out.cluster == 0 and out.distance == pytest.approx(1.0)
    np.testing.assert_allclose(out.target, [0.5, 0.0])
    out = art.present([0.5, 0.9])
    # N = 2: (0.5, 0) + ((0.5, 0.9) - (0.5, 0)) / 3 = (0.5, 0.3)
    np.testing.assert_allclose(out.target, [0.5, 0.3])
    np.testing.assert_array_equal(art.counts_, [3])
    np.testing.assert_allclose(art.cluster_centers_, [[0.5, 0.3]])


def test_new_cluster_beyond_radius_and_equality_captured():
    art = ART2(2, vigilance=0.5)
    art.present([0.0, 0.0])
    out = art.present([0.3, 0.4])                   # distance exactly 0.5: captured
    assert not out.created
    art2 = ART2(2, vigilance=0.5)
    art2.present([0.0, 0.0])
    out = art2.present([0.0, 0.6])
    assert out.created and out.cluster == 1 and art2.n_clusters_ == 2
    assert out.distance == pytest.approx(0.6)
    np.testing.assert_array_equal(art2.counts_, [1, 1])


def test_winner_is_nearest():
    art = ART2(2, vigilance=0.1)
    for c in ([0, 0], [1, 0], [0, 1], [1, 1]):
        art.add_cluster(c)
    i, d = art.nearest([0.9, 0.8])
    assert i == 3 and d == pytest.approx(math.hypot(0.1, 0.2))
    np.testing.assert_allclose(art.distances([0.9, 0.8]),
                               [math.hypot(0.9, 0.8), math.hypot(0.1, 0.8),
                                math.hypot(0.9, 0.2), math.hypot(0.1, 0.2)])


def test_cap_nearest_wins_anyway():
    art = ART2(1, vigilance=0.1, max_clusters=1)
    art.present([0.0])
    out = art.present([5.0])
    assert not out.created and art.n_clusters_ == 1 and out.target == pytest.approx([2.5])
    with pytest.raises(ValueError):
        art.add_cluster([1.0])


def test_growth_keeps_clusters_and_matches_brute_force():
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, (300, 3))
    art = ART2(3, vigilance=0.0, capacity=2)
    for p in pts:
        art.add_cluster(p)
    np.testing.assert_array_equal(art.cluster_centers_, pts)
    for q in rng.uniform(0, 1, (20, 3)):
        d = np.sqrt(((pts - q) ** 2).sum(axis=1))
        i, dist = art.nearest(q)
        assert i == int(np.argmin(d)) and dist == pytest.approx(d.min())


def test_step_at_10000_clusters_is_fast():
    rng = np.random.default_rng(1)
    art = ART2(4, vigilance=1.0)
    for p in rng.uniform(0, 1, (10000, 4)):
        art.add_cluster(p)
    y = rng.uniform(0, 1, 4)
    times = []
    for _ in range(30):
        t0 = time.perf_counter()
        art.present(y)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 5e-3                  # vectorised: ~0.1 ms; a Python loop: ~10 ms


def test_is_a_teacher_and_validates():
    assert isinstance(ART2(2), Teacher)
    for kwargs in ({'vigilance': -1}, {'n_features': 0}, {'max_clusters': 0},
                   {'vigilance': float('nan')}):
        args = {'n_features': 2}
        args.update(kwargs)
        with pytest.raises(ValueError):
            ART2(**args)
    art = ART2(2)
    for bad in ([0.1], [0.1, float('nan')], [0.1, float('inf')]):
        with pytest.raises(ValueError):
            art.present(bad)
    with pytest.raises(ValueError):
        art.update(0, [0.1, 0.2])
