"""Aggregation against hand-computed values: t and Wilson intervals, sample efficiency."""
import math

import pytest

from uhlm_ros.experiments.aggregate import learning_curves, run_means, summarise
from uhlm_ros.experiments.stats import (censored_median, episodes_to_criterion, fmt_ci,
                                        mean_ci, t_critical, wilson_ci)


def test_t_critical_table_and_expansion():
    assert t_critical(1) == pytest.approx(12.7062)
    assert t_critical(9) == pytest.approx(2.2622)
    assert t_critical(40) == pytest.approx(2.0211, abs=2e-4)
    assert t_critical(100) == pytest.approx(1.9840, abs=2e-4)
    with pytest.raises(ValueError):
        t_critical(0)


def test_mean_ci_by_hand():
    # mean 2.5, sd sqrt(5/3) = 1.29099, half = 3.1824 * 1.29099 / 2 = 2.05418
    m, lo, hi, n = mean_ci([1, 2, 3, 4])
    assert (m, n) == (2.5, 4)
    assert lo == pytest.approx(0.44582, abs=1e-4)
    assert hi == pytest.approx(4.55418, abs=1e-4)
    m, lo, hi, n = mean_ci([3.0, float('nan')])
    assert m == 3.0 and n == 1 and math.isnan(lo)
    assert math.isnan(mean_ci([])[0])
    assert mean_ci([2, 2, 2])[1:3] == (2.0, 2.0)


def test_wilson_by_hand():
    p, lo, hi = wilson_ci(5, 10)
    assert p == 0.5
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    p, lo, hi = wilson_ci(0, 10)
    assert (p, lo) == (0.0, 0.0) and hi == pytest.approx(0.2775, abs=1e-4)


def test_episodes_to_criterion():
    seq = [0, 0, 0] + [1] * 10
    # windows ending at 10, 11, 12 hold 7, 8, 9 successes: 90% first at episode 12
    assert episodes_to_criterion(seq) == 12
    assert episodes_to_criterion([1] * 10) == 10
    assert episodes_to_criterion([1] * 9) is None            # shorter than the window
    assert episodes_to_criterion([1, 0] * 10) is None        # never above 50%
    assert episodes_to_criterion([1, 1, 0, 1, 1], window=4, rate=0.75) == 4


def test_censored_median():
    assert censored_median([5, None, 7], 20) == (7, 2, 3)
    assert censored_median([None, None, 3], 20) == (None, 1, 3)
    assert censored_median([4, 6], 20) == (5, 2, 2)
    assert censored_median([4, None], 20) == (None, 1, 2)
    assert censored_median([], 20) == (None, 0, 0)


def test_fmt_ci():
    assert fmt_ci(0.5, 0.25, 0.75) == '0.50 [0.25, 0.75]'
    assert fmt_ci(float('nan'), 0, 1) == '-'
    assert fmt_ci(3.0, float('nan'), float('nan'), 0) == '3'


def _row(c, w, seed, ep, success, steps):
    return dict(condition=c, world=w, seed=seed, phase='learn', episode=ep, success=success,
                steps=steps, path_ratio=1.5 if success else 9.0, collisions=0,
                turns_per_m=1.0, clusters_created=0, wall_time=0.01)


def test_run_means_average_episodes_first_and_path_ratio_on_successes():
    rows = [_row('a', 'w', 0, 0, True, 100), _row('a', 'w', 0, 1, False, 240),
            _row('a', 'w', 1, 0, False, 240), _row('a', 'w', 1, 1, False, 240)]
    means = run_means(rows)
    assert means[('a', 'w', 0)]['success'] == 0.5
    assert means[('a', 'w', 0)]['steps'] == 170
    assert means[('a', 'w', 0)]['path_ratio'] == 1.5         # the failure's 9.0 is ignored
    assert math.isnan(means[('a', 'w', 1)]['path_ratio'])
    s = summarise(means, ['a'], {'g': ('w',)})[('a', 'g')]
    # runs 0.5 and 0.0: mean 0.25, sd 0.35355, half = 12.7062 * 0.35355 / sqrt 2 = 3.1766,
    # clipped to [0, 1]
    assert s['success'][0] == 0.25 and s['success'][1:] == (0.0, 1.0, 2)
    assert s['path_ratio'][3] == 1
    curve = learning_curves(rows, ['a'], ['w'])[('a', 'w')]
    assert [c[0] for c in curve] == [1, 2] and curve[0][1] == 0.5 and curve[1][1] == 0.0


def test_identical_episodes():
    from uhlm_ros.experiments.aggregate import identical_episodes
    a = [dict(_row('a', 'w', 0, e, e == 0, 100 + e), outcome='goal', path_length=1.0)
         for e in range(3)]
    b = [dict(r, condition='b') for r in a]
    b[2] = dict(b[2], steps=7)
    assert identical_episodes(a + b, 'b', 'a') == (2, 3)
    assert identical_episodes(a + b, 'b', 'nothing') == (0, 0)


def test_paired_t_interval_by_hand():
    from uhlm_ros.experiments.stats import paired_differences, paired_t
    a = {0: 2.0, 1: 4.0, 2: 6.0, 3: 8.0, 4: 10.0, 5: 99.0}
    b = {0: 1.0, 1: 2.0, 2: 3.0, 3: 4.0, 4: 5.0, 7: 0.0}
    d = paired_differences(a, b)
    assert d == [1.0, 2.0, 3.0, 4.0, 5.0]          # seeds 5 and 7 are not shared
    m, lo, hi, n = paired_t(d)
    # mean 3, sd sqrt(2.5), se sqrt(0.5), t_{0.975,4} = 2.7764: half width 1.96322
    assert (m, n) == (3.0, 5)
    assert lo == pytest.approx(3.0 - 2.7764 * math.sqrt(0.5), abs=1e-9)
    assert hi == pytest.approx(3.0 + 2.7764 * math.sqrt(0.5), abs=1e-9)


def test_wilcoxon_signed_rank_exact_by_hand():
    from uhlm_ros.experiments.stats import wilcoxon_signed_rank
    # all five positive: W+ = 15, P(W+ = 15) = 1/32, two-sided 2/32
    assert wilcoxon_signed_rank([1, 2, 3, 4, 5]) == (15.0, pytest.approx(0.0625), 5)
    # one negative of rank 2: W+ = 13; P(W- <= 2) = #{(), (1), (2)} / 32 = 3/32 -> p = 6/32
    w, p, n = wilcoxon_signed_rank([1, -2, 3, 4, 5])
    assert (w, n) == (13.0, 5) and p == pytest.approx(0.1875)
    # zeros are dropped; ties share their mean rank: |d| = 1, 1, 2 -> ranks 1.5, 1.5, 3
    w, p, n = wilcoxon_signed_rank([0.0, 1.0, -1.0, 2.0])
    assert (w, n) == (4.5, 3)
    # sign patterns of ranks (1.5, 1.5, 3): W+ in {0, 1.5, 1.5, 3, 3, 4.5, 4.5, 6};
    # P(W+ >= 4.5) = 3/8, P(W+ <= 4.5) = 7/8 -> p = 0.75
    assert p == pytest.approx(0.75)
    assert wilcoxon_signed_rank([0.0, 0.0]) == (0.0, 1.0, 0)


def test_wilcoxon_normal_approximation_is_close_to_exact_for_large_n():
    from uhlm_ros.experiments import stats
    rng = __import__('numpy').random.default_rng(0)
    d = list(rng.normal(0.3, 1.0, 61))
    w, p, n = stats.wilcoxon_signed_rank(d)
    exact = stats.wilcoxon_signed_rank(d[:60])[1]
    assert n == 61 and 0.0 < p < 1.0 and abs(p - exact) < 0.1


def test_paired_comparison_verdicts():
    from uhlm_ros.experiments.stats import paired_comparison
    a = {s: 10.0 + 0.1 * s for s in range(8)}
    b = {s: 12.0 + 0.1 * s + (0.05 if s % 2 else -0.05) for s in range(8)}
    r = paired_comparison(a, b)
    assert r['verdict'] == 'a<b' and r['high'] < 0 and r['wilcoxon_p'] < 0.01
    assert paired_comparison(b, a)['verdict'] == 'a>b'
    same = paired_comparison(a, {s: v + (0.1 if s % 2 else -0.1) for s, v in a.items()})
    assert same['verdict'] == 'no difference'
