"""Median time of one MLP-ART-RL step (predict + learn) at 10 .. 10,000 clusters.

Run: .venv/bin/python benchmarks/bench_mlp_art_rl.py   (15 inputs, 10 hidden, 4 outputs)
Clusters are pre-populated directly in ART-2 (half awarded, half punished); the vigilance is then
set large enough that every timed step recognises a cluster (no creation), so each step runs the
full path: forward, distances to all centres, ART-2 update, one EBP or EBPP iteration.
"""
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from uhlm_ros.models.mlp_art_rl import MLPARTRL  # noqa: E402

SIZES = (10, 100, 1000, 10000)


def bench(n_clusters, steps=3000, repeats=5, seed=0):
    """Median microseconds of predict + learn over `steps` steps, best of `repeats` runs."""
    rng = np.random.default_rng(seed)
    model = MLPARTRL(n_inputs=15, n_outputs=4, hidden=(10,), vigilance=0.01, rate=0.1,
                     iterations=1, seed=seed)
    for i in range(n_clusters):
        model.art_.add_cluster(rng.uniform(0.0, 1.0, 4))
        model._awards.append(1 if i % 2 else -1)
    model._r = 10.0                          # every step is captured: no new cluster
    xs = rng.uniform(0.0, 1.0, (steps, 15))
    awards = rng.choice([-1, 0, 1], steps)
    best = median_step_us(model, xs, awards, repeats)
    assert model.n_clusters_ == n_clusters
    return best


def median_step_us(model, xs, awards, repeats):
    """Median microseconds of one ``predict(x)`` + ``learn(x, award, y)`` over the pairs of
    ``xs`` and ``awards``, the best of ``repeats`` passes."""
    medians = []
    for _ in range(repeats):
        times = []
        for x, award in zip(xs, awards):
            t0 = time.perf_counter()
            y = model.predict(x)
            model.learn(x, award, y)
            times.append(time.perf_counter() - t0)
        medians.append(statistics.median(times) * 1e6)
    return min(medians)


def main():
    """Print the table."""
    results = {n: bench(n) for n in SIZES}
    print('MLP-ART-RL step (predict + learn), 15-10-4 network, median of 3000 steps, '
          'best of 5 runs')
    print('%10s %12s %14s' % ('clusters', 'median us', 'ratio to 100'))
    for n in SIZES:
        print('%10d %12.1f %14.2f' % (n, results[n], results[n] / results[100]))


if __name__ == '__main__':
    main()
