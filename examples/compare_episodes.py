"""Put a deep-RL baseline beside the conditions of an ``uhlm-experiments`` run: one table.

Reads ``episodes.csv`` files with the experiments' columns
(``uhlm_ros.experiments.aggregate.EPISODE_COLUMNS``): the one ``uhlm-experiments`` writes into
its output folder and the one ``examples/sb3_dqn.py`` writes, and prints per condition and
world the run means over seeds with their 95% intervals (the report's own aggregation:
``run_means`` per seed, then ``summarise`` across seeds) for one phase.

    .venv/bin/python examples/compare_episodes.py results/default/episodes.csv \\
        runs/sb3_dqn/episodes.csv [--phase learn|frozen] [--metrics success,steps,path_ratio]

A simplification: the report's claim checks and plots are not redone here; this prints the
summary table only.
"""
import argparse
import csv
import math
import sys

from uhlm_ros.experiments.aggregate import (EPISODE_COLUMNS, METRIC_LABELS, METRICS,
                                            run_means, summarise)
from uhlm_ros.experiments.stats import fmt_ci

TEXT = ('condition', 'world', 'phase', 'outcome')
DIGITS = {'success': 2, 'steps': 0, 'path_ratio': 2, 'collisions': 1, 'turns_per_m': 2,
          'clusters_created': 2, 'wall_time': 3}


def _value(name, raw):
    if name in TEXT:
        return raw
    if name == 'success':
        if raw not in ('True', 'False', '1', '0'):
            raise ValueError('success must be True or False, got %r' % (raw,))
        return raw in ('True', '1')
    if name in ('seed', 'episode'):
        return int(raw)
    return math.nan if raw == '' else float(raw)


def read_episodes(path):
    """The rows of one episodes.csv, typed; ValueError names the file and what is wrong."""
    with open(path, newline='') as f:
        reader = csv.DictReader(f)
        missing = [c for c in EPISODE_COLUMNS if c not in (reader.fieldnames or ())]
        if missing:
            raise ValueError('%s: not an episodes.csv of the experiments (missing %s)'
                             % (path, ', '.join(missing)))
        rows = []
        for n, raw in enumerate(reader, start=2):
            try:
                rows.append({k: _value(k, raw[k]) for k in EPISODE_COLUMNS})
            except ValueError as exc:
                raise ValueError('%s line %d: %s' % (path, n, exc)) from None
    return rows


def table(rows, phase='learn', metrics=('success', 'steps', 'path_ratio')):
    """Markdown lines: one row per condition, one column per (world, metric)."""
    conditions = list(dict.fromkeys(r['condition'] for r in rows if r['phase'] == phase))
    worlds = list(dict.fromkeys(r['world'] for r in rows if r['phase'] == phase))
    if not conditions:
        raise ValueError('no episode of phase %r' % phase)
    stats = summarise(run_means(rows, phase), conditions, {w: (w,) for w in worlds})
    head = ['%s: %s' % (w, METRIC_LABELS[m]) for w in worlds for m in metrics]
    lines = ['| condition | %s |' % ' | '.join(head),
             '|---|%s' % ('---|' * len(head))]
    for c in conditions:
        cells = []
        for w in worlds:
            for m in metrics:
                mean, low, high, n = stats[(c, w)][m]
                cells.append('%s (n=%d)' % (fmt_ci(mean, low, high, DIGITS[m]), n))
        lines.append('| %s | %s |' % (c, ' | '.join(cells)))
    return lines


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('csv', nargs='+', help='episodes.csv files with the experiments\' columns')
    p.add_argument('--phase', default='learn', help='learn, frozen, ... (default learn)')
    p.add_argument('--metrics', default='success,steps,path_ratio',
                   help='comma-separated, of: %s' % ', '.join(METRICS))
    args = p.parse_args(argv)
    metrics = tuple(m for m in args.metrics.split(',') if m)
    unknown = [m for m in metrics if m not in METRICS]
    if unknown or not metrics:
        print('compare_episodes: unknown metric(s) %s (of %s)'
              % (', '.join(unknown) or 'none given', ', '.join(METRICS)), file=sys.stderr)
        return 2
    try:
        rows = [r for path in args.csv for r in read_episodes(path)]
        lines = table(rows, args.phase, metrics)
    except (OSError, ValueError) as exc:
        print('compare_episodes: %s' % exc, file=sys.stderr)
        return 2
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    sys.exit(main())
