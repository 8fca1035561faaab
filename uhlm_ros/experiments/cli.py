"""``uhlm-experiments``: run the sweep of issue 5 and write its report folder.

Examples::

    uhlm-experiments --quick --out /tmp/uhlm_quick      # CI-sized, about 1-2 minutes
    uhlm-experiments --out results/default              # default sweep, about 5-15 minutes
    uhlm-experiments --conditions mlp_art_rl_1,qlearning --worlds one_obstacle --seeds 3
    uhlm-experiments --scheduler local:2 --quick         # the same cells on a Dask LocalCluster
    uhlm-experiments --scheduler tcp://host:8786         # on a running Dask cluster

A rerun with the same ``--out`` reuses every finished cell (one JSON file per cell in
``OUT/cells``) and recomputes only missing ones; the report is rewritten each time. A cell that
fails twice is reported with its traceback (exit status 1, no report); the others are stored.
"""
import argparse
import os
import shlex
import sys
import time

from sim_node.world import list_worlds
from uhlm_ros.experiments.report import write_report
from uhlm_ros.experiments.sweep import (cell_name, CONDITIONS, DEFAULT_CONDITIONS,
                                        HELD_OUT_WORLDS, run_sweep, SweepConfig, SweepError,
                                        SweepFailed)

QUICK = dict(seeds=2, episodes=10, repeat=2)
DEFAULT = dict(seeds=10, episodes=20, repeat=5)


def _csv(value):
    return tuple(v.strip() for v in value.split(',') if v.strip())


def build_parser():
    p = argparse.ArgumentParser(
        prog='uhlm-experiments',
        description='Sweep conditions x worlds x seeds headless (no ROS), in parallel and '
                    'resumable, and write a report folder (report.md, CSV tables, PNG plots).',
        epilog='Conditions: %s. Worlds: %s (held out of tuning: %s).' % (
            ', '.join(CONDITIONS), ', '.join(list_worlds()), ', '.join(HELD_OUT_WORLDS)))
    p.add_argument('--quick', action='store_true',
                   help='CI-sized sweep: %(seeds)d seeds x %(episodes)d episodes, '
                        '%(repeat)d repeat episodes (about 1-2 minutes on 2 cores)' % QUICK)
    p.add_argument('--out', default=None,
                   help='results folder (default: results/quick or results/default)')
    p.add_argument('--workers', type=int, default=2,
                   help='parallel local processes (default 2; ignored with --scheduler)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='run the cells on Dask (needs the [dask] extra): local:N starts a '
                        'LocalCluster of N worker processes, tcp://host:8786 uses a running '
                        'scheduler (default: the local process pool)')
    p.add_argument('--conditions', type=_csv, default=DEFAULT_CONDITIONS,
                   help='comma-separated conditions (default: all)')
    p.add_argument('--worlds', type=_csv, default=(),
                   help='comma-separated worlds: shipped names or paths to world files '
                        '(default: all shipped)')
    p.add_argument('--seeds', type=int, default=None, help='seeds per condition and world '
                   '(default %d, quick %d)' % (DEFAULT['seeds'], QUICK['seeds']))
    p.add_argument('--episodes', type=int, default=None, help='learning episodes per seed '
                   '(default %d, quick %d)' % (DEFAULT['episodes'], QUICK['episodes']))
    p.add_argument('--repeat', type=int, default=None, help='episodes from new start '
                   'positions, frozen and then unfrozen (default %d, quick %d; 0: skip)'
                   % (DEFAULT['repeat'], QUICK['repeat']))
    p.add_argument('--rules', choices=('simple', 'boundary', 'map'), default='',
                   help='force this rule base on every condition (default: each condition\'s '
                        'own, i.e. map unless it names simple or boundary); --rules simple '
                        'reruns the study of the paper-literal model as it was before issue 8, '
                        '--rules boundary the figures of issue 8 up to its third round')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    base = QUICK if args.quick else DEFAULT
    if args.workers < 1:
        print('uhlm-experiments: --workers must be >= 1', file=sys.stderr)
        return 2
    if args.scheduler is not None:
        from uhlm_ros.experiments.distributed import parse_scheduler   # no Dask import
        try:
            parse_scheduler(args.scheduler)
        except ValueError as exc:
            print('uhlm-experiments: %s' % exc, file=sys.stderr)
            return 2
    try:
        config = SweepConfig(
            conditions=tuple(args.conditions), worlds=tuple(args.worlds),
            seeds=base['seeds'] if args.seeds is None else args.seeds,
            episodes=base['episodes'] if args.episodes is None else args.episodes,
            repeat=base['repeat'] if args.repeat is None else args.repeat,
            rules=args.rules)
    except ValueError as exc:
        print('uhlm-experiments: %s' % exc, file=sys.stderr)
        return 2
    out = args.out or os.path.join('results', 'quick' if args.quick else 'default')
    command = 'uhlm-experiments ' + ' '.join(shlex.quote(a) for a in (
        argv if argv is not None else sys.argv[1:]))
    t0 = time.time()
    try:
        records, computed = run_sweep(config, out, workers=args.workers,
                                      progress=not args.no_progress, scheduler=args.scheduler)
    except SweepError as exc:
        print('uhlm-experiments: %s' % exc, file=sys.stderr)
        return 2
    except SweepFailed as exc:
        for cell, text in exc.failures:
            print('cell %s failed twice:\n%s' % (cell_name(*cell), text.rstrip()),
                  file=sys.stderr)
        print('uhlm-experiments: %s; no report written' % exc, file=sys.stderr)
        return 1
    path = write_report(out, config, records, command=command.strip(),
                        elapsed=time.time() - t0, computed=computed)
    print('report: %s (%d cells, %d computed now, %.0f s)'
          % (path, len(records), computed, time.time() - t0))
    return 0


if __name__ == '__main__':
    sys.exit(main())
