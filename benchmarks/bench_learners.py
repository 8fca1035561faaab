"""Median time of one learner step (predict + learn) of `uhlm` beside `mlp_art_rl` and the other
registered learners, at 10 .. 1,000 clusters, printed side by side as ratios.

Run: .venv/bin/python benchmarks/bench_learners.py   (target: a uhlm step <= 50 us at 100
clusters). A step is what the agent does at one model step: ``predict(x)`` (which completes the
previous transition: TD error, value update, one EBP or EBPP iteration of the actor) and
``learn(x, award, y)`` (ART-2 situation search and update, award memory, opening the next
transition). Clusters are pre-populated; for `uhlm`/`rnn_rl` the vigilance is large enough
that no timed step creates one. `mlp_art_rl` is timed as in bench_mlp_art_rl.py.
"""
import os
import sys

from bench_mlp_art_rl import median_step_us  # the sibling script (its folder is on the path)
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from uhlm_ros import learners  # noqa: E402

SIZES = (10, 100, 1000)
TARGET_US = 50.0


def _populate(learner, n, rng):
    name = learner.name
    if name in ('uhlm', 'rnn_rl'):
        width = learner.art_.n_features
        for _ in range(n):
            learner.art_.add_cluster(rng.uniform(-1.0, 1.0, width))
        learner.values_[:n] = rng.normal(0.0, 1.0, n)
        learner.r_ = 100.0
    elif name in ('mlp_art_rl',):
        model = learner.model_
        for i in range(n):
            model.art_.add_cluster(rng.uniform(0.0, 1.0, 4))
            model._awards.append(1 if i % 2 else -1)
        model._r = 10.0
    elif name == 'td_falcon':
        for i in range(n):
            x = rng.uniform(0.0, 1.0, 15)
            learner._learn_code(learner._code(x), i % 4, float(rng.uniform()))


def make(name, n):
    params = {}
    if name in ('uhlm', 'rnn_rl'):
        params = dict(max_clusters=max(n, 1), exploration=0.0)
    elif name == 'td_falcon':
        params = dict(rho_state=0.0, max_codes=max(n, 1), exploration=0.0)
    learner = learners.make(name, seed=0, **params)
    _populate(learner, n, np.random.default_rng(1))
    return learner


def bench(name, n_clusters, steps=2000, repeats=3, seed=0):
    """Median microseconds of predict + learn over ``steps`` steps, best of ``repeats``."""
    rng = np.random.default_rng(seed)
    learner = make(name, n_clusters)
    xs = rng.uniform(0.0, 1.0, (steps, 15))
    awards = rng.choice([-1.0, 0.0, 1.0], steps)
    return median_step_us(learner, xs, awards, repeats)


def main(names=('uhlm', 'mlp_art_rl', 'rnn_rl', 'td_falcon', 'qlearning')):
    """Print the table: microseconds per step and the ratio to mlp_art_rl."""
    results = {(nm, n): bench(nm, n) for nm in names for n in SIZES}
    print('learner step (predict + learn), median of 2000 steps, best of 3 runs, in us; '
          'ratio = learner / mlp_art_rl at the same size')
    print('%-12s' % 'learner' + ''.join('%12s %7s' % ('%d cl. us' % n, 'ratio') for n in SIZES))
    for nm in names:
        cells = ''.join('%12.1f %7.2f' % (results[(nm, n)],
                                          results[(nm, n)] / results[('mlp_art_rl', n)])
                        for n in SIZES)
        print('%-12s' % nm + cells)
    u = results[('uhlm', 100)]
    print('uhlm at 100 clusters: %.1f us (target <= %.0f us: %s)'
          % (u, TARGET_US, 'met' if u <= TARGET_US else 'NOT met'))


if __name__ == '__main__':
    main()
