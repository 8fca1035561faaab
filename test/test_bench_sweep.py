"""benchmarks/bench_sweep.py: the split of worker time it prints adds up."""
import pytest
from test_bench_sim import load_benchmark

from uhlm_ros.experiments.cells import SweepConfig


def _bench():
    return load_benchmark('bench_sweep')


def _total(parts):
    return sum(parts[k] for k in ('compute', 'startup', 'dispatch', 'tail', 'shutdown'))


def test_timeline_splits_worker_time_exactly():
    bench = _bench()
    # Worker a: cells 1-3 and 3.5-6; worker b: 2-5.5. Call at 0, last end 6, return at 6.5.
    spans = [('a', 1.0, 3.0), ('b', 2.0, 5.5), ('a', 3.5, 6.0)]
    parts = bench.timeline(spans, 2, 0.0, 6.5)
    assert parts['compute'] == pytest.approx(2.0 + 3.5 + 2.5)
    assert parts['startup'] == pytest.approx(1.0 + 2.0)
    assert parts['dispatch'] == pytest.approx(0.5)
    assert parts['tail'] == pytest.approx(0.5)            # b idles from 5.5 to 6
    assert parts['shutdown'] == pytest.approx(2 * 0.5)
    assert _total(parts) == pytest.approx(2 * parts['wall'])
    # A third worker that got no cell idles the whole sweep (counted in the tail).
    three = bench.timeline(spans, 3, 0.0, 6.5)
    assert three['tail'] == pytest.approx(0.5 + 6.0)
    assert _total(three) == pytest.approx(3 * three['wall'])


@pytest.mark.slow
@pytest.mark.parametrize('workers,scheduler', [(1, None), (1, 'local:1')])
def test_run_engine_figures_add_up(tmp_path, workers, scheduler):
    if scheduler:
        pytest.importorskip('distributed')
    bench = _bench()
    config = SweepConfig(conditions=('rules_simple',), worlds=('one_obstacle',), seeds=2,
                         episodes=1, repeat=0)
    row = bench.run_engine(config, str(tmp_path), workers, scheduler)
    assert row['cells'] == 2 and row['compute'] > 0 and row['startup'] >= 0
    assert _total(row) == pytest.approx(workers * row['wall'], abs=1e-6)
    assert row['overhead'] == pytest.approx((workers * row['wall'] - row['compute']) / 2)
    # the cells' own wall times are inside the worker's span of each cell
    assert row['busy'] <= row['compute'] + 1e-6
