"""``uhlm-experiments``: run one study of the experiment registry and write its report folder.

Examples::

    uhlm-experiments --list                              # the studies and their conditions
    uhlm-experiments                                     # the headline study (learning)
    uhlm-experiments --quick                             # the same, CI-sized
    uhlm-experiments --study paper --out results/paper   # the paper's literal model
    uhlm-experiments --study learning --worlds maze --seeds 3
    uhlm-experiments --scheduler local:2 --quick         # the same cells on a Dask LocalCluster
    uhlm-experiments --study sample_efficiency --budget 20000   # learners on a step budget

Before it starts, the sweep times one episode of each condition in each world and prints how
long the cells still to compute will take. A rerun with the same ``--out`` reuses every
finished cell (one JSON file per cell in ``OUT/cells``) and recomputes only missing ones; the
report is rewritten each time. A cell that fails twice is reported with its traceback (exit
status 1, no report); the others are stored.
"""
import argparse
import os
import shlex
import sys
import time

from uhlm_ros.experiments.cells import cell_name, SweepConfig, SweepError, SweepFailed
from uhlm_ros.experiments.registry import (CONDITIONS, DEFAULT_STUDY, describe,
                                           GYM_LEARNERS, HELD_OUT_WORLDS, STUDIES)
from uhlm_ros.experiments.report import write_report
from uhlm_ros.experiments.sweep import estimate, run_sweep

QUICK = dict(seeds=2, episodes=5, repeat=2)
DEFAULT = dict(seeds=10, episodes=20, repeat=5)
# A study with a step budget (sample_efficiency): its budget, or this one with --quick.
QUICK_BUDGET = 1000


def _csv(value):
    return tuple(v.strip() for v in value.split(',') if v.strip())


def build_parser():
    p = argparse.ArgumentParser(
        prog='uhlm-experiments',
        description='Run one study of the experiment registry headless (no ROS): its '
                    'conditions x worlds x seeds, in parallel and resumable, and write a '
                    'report folder (report.md, CSV tables, PNG plots).',
        epilog='Studies: %s (default %s). Held out of all tuning: %s. --list prints every '
               'condition.' % (', '.join(STUDIES), DEFAULT_STUDY, ', '.join(HELD_OUT_WORLDS)))
    p.add_argument('--list', action='store_true', help='print the registry and exit')
    p.add_argument('--study', default=DEFAULT_STUDY, choices=tuple(STUDIES),
                   help='the study to run (default %(default)s)')
    p.add_argument('--quick', action='store_true',
                   help='CI-sized: %(seeds)d seeds x %(episodes)d episodes, %(repeat)d repeat '
                        'episodes' % QUICK)
    p.add_argument('--out', default=None,
                   help='results folder (default: results/STUDY or results/STUDY-quick)')
    p.add_argument('--workers', type=int, default=2,
                   help='parallel local processes (default 2; ignored with --scheduler)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='run the cells on Dask (needs the [dask] extra): local:N starts a '
                        'LocalCluster of N worker processes, tcp://host:8786 uses a running '
                        'scheduler (default: the local process pool)')
    p.add_argument('--conditions', type=_csv, default=None,
                   help='comma-separated conditions (default: the study\'s)')
    p.add_argument('--worlds', type=_csv, default=None,
                   help='comma-separated worlds: shipped names or paths to world files '
                        '(default: the study\'s)')
    p.add_argument('--seeds', type=int, default=None, help='seeds per condition and world '
                   '(default %d, quick %d)' % (DEFAULT['seeds'], QUICK['seeds']))
    p.add_argument('--episodes', type=int, default=None, help='learning episodes per seed '
                   '(default %d, quick %d)' % (DEFAULT['episodes'], QUICK['episodes']))
    p.add_argument('--repeat', type=int, default=None, help='episodes from new start '
                   'positions, frozen and then unfrozen (default %d, quick %d; 0: skip)'
                   % (DEFAULT['repeat'], QUICK['repeat']))
    p.add_argument('--budget', type=int, default=None, metavar='STEPS',
                   help='learn for this many environment steps per cell instead of a number '
                        'of episodes (default: the study\'s; sample_efficiency %d, quick %d)'
                        % (STUDIES['sample_efficiency'].budget, QUICK_BUDGET))
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--bag', metavar='CONDITION/WORLD/SEED',
                   help='instead of the study: run this one cell\'s learning phase (with the '
                        'study options above) and write it as OUT/bags/CELL.mcap, the run.mcap '
                        'of uhlm-graph, to replay in Foxglove or ros2 bag play')
    return p


def _fail(message):
    print('uhlm-experiments: %s' % message, file=sys.stderr)
    return 2


def main(argv=None):
    args = build_parser().parse_args(argv)
    if args.list:
        print(describe())
        return 0
    base = QUICK if args.quick else DEFAULT
    study = STUDIES[args.study]
    if args.workers < 1:
        return _fail('--workers must be >= 1')
    if args.scheduler is not None:
        from uhlm_ros.experiments.distributed import parse_scheduler   # no Dask import
        try:
            parse_scheduler(args.scheduler)
        except ValueError as exc:
            return _fail(exc)
    unknown = [c for c in args.conditions or () if c not in CONDITIONS]
    if unknown:
        return _fail('unknown condition(s) %s; --list shows the registry' % ', '.join(unknown))
    budget = args.budget
    if budget is None:
        budget = min(study.budget, QUICK_BUDGET) if args.quick else study.budget
    conditions, skipped = _runnable(tuple(args.conditions or study.conditions))
    for line in skipped:
        print('uhlm-experiments: %s' % line, flush=True)
    if not conditions:
        return _fail('no condition left to run')
    try:
        config = SweepConfig(
            conditions=conditions, worlds=tuple(args.worlds or study.worlds),
            seeds=base['seeds'] if args.seeds is None else args.seeds,
            episodes=base['episodes'] if args.episodes is None else args.episodes,
            repeat=base['repeat'] if args.repeat is None else args.repeat,
            budget=budget, held_out=study.held_out if budget else ())
    except ValueError as exc:
        return _fail(exc)
    out = args.out or os.path.join('results', study.name + ('-quick' if args.quick else ''))
    if args.bag is not None:
        return _bag_cell(args.bag, config, out)
    command = 'uhlm-experiments ' + ' '.join(shlex.quote(a) for a in (
        argv if argv is not None else sys.argv[1:]))
    t0 = time.time()
    workers = args.workers
    if args.scheduler:              # local:N: N workers; a running cluster: counted as one
        workers = int(args.scheduler.split(':', 1)[1]) if args.scheduler.startswith(
            'local:') else 1
    seconds, todo = estimate(config, out, workers=workers)
    print('%s: %d of %d cells to compute, about %s on %d worker%s (from one timed episode per '
          'condition and world)' % (study.name if args.conditions is None else 'sweep', todo,
                                    len(config.cells()), _duration(seconds), workers,
                                    '' if workers == 1 else 's'), flush=True)
    try:
        records, computed = run_sweep(config, out, workers=args.workers,
                                      progress=not args.no_progress, scheduler=args.scheduler)
    except SweepError as exc:
        return _fail(exc)
    except SweepFailed as exc:
        for cell, text in exc.failures:
            print('cell %s failed twice:\n%s' % (cell_name(*cell), text.rstrip()),
                  file=sys.stderr)
        print('uhlm-experiments: %s; no report written' % exc, file=sys.stderr)
        return 1
    if config.budget:
        from uhlm_ros.experiments.efficiency import write_report as write_efficiency
        path = write_efficiency(out, config, records, study, command=command.strip(),
                                elapsed=time.time() - t0, computed=computed, skipped=skipped)
    else:
        path = write_report(out, config, records, command=command.strip(),
                            elapsed=time.time() - t0, computed=computed)
    print('report: %s (%d cells, %d computed now, %.0f s)'
          % (path, len(records), computed, time.time() - t0))
    return 0


def _bag_cell(cell, config, out):
    """--bag CONDITION/WORLD/SEED: the cell's learning phase, headless, into an MCAP bag."""
    import dataclasses

    from uhlm_ros.experiments.cells import cell_path, learning_run
    from uhlm_ros.experiments.headless import run_headless
    parts = cell.split('/')
    condition, world, seed = parts[0], '/'.join(parts[1:-1]), parts[-1]
    if len(parts) < 3 or not world or not seed.isdigit():
        return _fail('--bag %s: not CONDITION/WORLD/SEED (e.g. uhlm_map/maze/0)' % cell)
    if condition not in CONDITIONS:
        return _fail('--bag %s: unknown condition %s; --list shows the registry'
                     % (cell, condition))
    if CONDITIONS[condition].learner in GYM_LEARNERS:
        return _fail('--bag %s: a deep-RL cell runs through Gymnasium, not the headless runner'
                     % cell)
    try:
        config = dataclasses.replace(config, conditions=(condition,), worlds=(world,),
                                     seeds=int(seed) + 1)
    except ValueError as exc:
        return _fail(exc)
    path = os.path.splitext(cell_path(out, condition, world, int(seed)))[0] + '.mcap'
    path = os.path.join(out, 'bags', os.path.basename(path))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    rec, _ = run_headless(learning_run(config, condition, world, int(seed)),
                          max_steps=config.budget or None, bag=path)
    print('%s: %d episodes (%s), %d steps\nbag: %s (%d bytes)' % (
        cell, len(rec.episodes), ', '.join(e.outcome for e in rec.episodes),
        sum(e.steps for e in rec.episodes), path, os.path.getsize(path)))
    return 0


def _runnable(conditions):
    """(the conditions that can run here, one line per kind skipped): the deep-RL baselines
    need the [sb3] extra."""
    from uhlm_ros.experiments import deep_rl
    gym = [c for c in conditions if CONDITIONS[c].learner in GYM_LEARNERS]
    if not gym or deep_rl.available():
        return conditions, []
    return (tuple(c for c in conditions if c not in gym),
            ['skipping %s: Stable-Baselines3 is not installed (%s)'
             % (', '.join(gym), deep_rl.INSTALL_HINT)])


def _duration(seconds):
    if seconds < 90:
        return '%.0f s' % seconds
    return '%.0f min' % (seconds / 60.0)


if __name__ == '__main__':
    sys.exit(main())
