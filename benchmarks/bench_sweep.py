"""The same 40 sweep cells on three engines, side by side: the local pool with 1 and 2 worker
processes and a Dask ``LocalCluster`` of 2 workers (``--scheduler local:2``).

    .venv/bin/python benchmarks/bench_sweep.py [--seeds 10] [--episodes 20] [--rounds 1]

Prints per engine the wall time of ``run_sweep`` (pool or cluster start-up and shut-down
included), the speed-up over 1 worker, and the overhead per cell: worker time not spent in a
cell, ``(wall x workers - sum of the cells' own wall times) / cells``, with and without the
engine's start-up (the wall time of a sweep of one near-empty cell per worker, measured just
before). Targets (issue 11): the
speed-up of ``local:2`` over ``--workers 1`` >= 1.7 on 2 cores; the Dask overhead per cell
within 10 % of the local pool's. ``summary.csv`` (wall-time rows aside: a wall time is not
reproducible) and every cell record (wall times aside) must be identical on all engines. The
load average is printed with the figures: on a shared machine, a high one makes them unfair.
"""
import argparse
import json
import os
import statistics
import tempfile
import time

from uhlm_ros.experiments.report import write_report
from uhlm_ros.experiments.sweep import cell_path, run_sweep, SweepConfig

ENGINES = (('local pool, --workers 1', 1, None), ('local pool, --workers 2', 2, None),
           ('Dask, --scheduler local:2', 2, 'local:2'))


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k != 'wall_time'}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _summary_without_wall_time(out):
    with open(os.path.join(out, 'summary.csv')) as f:
        return [line for line in f if ',wall_time,' not in line]


def _startup(tmp, workers, scheduler):
    """Wall time of a sweep of one near-empty cell per worker: start-up and shut-down."""
    tiny = SweepConfig(conditions=('rules',), worlds=('one_obstacle',), seeds=max(2, workers),
                       episodes=1, repeat=0)
    out = tempfile.mkdtemp(dir=tmp)
    t0 = time.perf_counter()
    records, _ = run_sweep(tiny, out, workers=workers, progress=False, scheduler=scheduler)
    return time.perf_counter() - t0 - sum(r['wall_time'] for r in records) / workers


def _ratio(a, b):
    return a / b if b > 0 else float('inf')


def _load():
    return '%.2f %.2f %.2f' % os.getloadavg()


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--conditions', default='mlp_art_rl_1,qlearning')
    p.add_argument('--worlds', default='one_obstacle,multi_obstacle')
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--episodes', type=int, default=20)
    p.add_argument('--repeat', type=int, default=5)
    p.add_argument('--rounds', type=int, default=1,
                   help='run every engine this many times, report the fastest of each')
    args = p.parse_args()
    config = SweepConfig(conditions=tuple(args.conditions.split(',')),
                         worlds=tuple(args.worlds.split(',')), seeds=args.seeds,
                         episodes=args.episodes, repeat=args.repeat)
    cells = config.cells()
    idle_load = os.getloadavg()[0]
    print('%d cells (%s x %s x %d seeds, %d + 2 x %d episodes), code %s, %d CPUs'
          % (len(cells), args.conditions, args.worlds, args.seeds, args.episodes, args.repeat,
             config.code, os.cpu_count()))
    best = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.rounds):
            # Alternate the order per round, so a burst of other load hits no engine always.
            order = ENGINES if rnd % 2 == 0 else ENGINES[::-1]
            for name, workers, scheduler in order:
                out = os.path.join(tmp, '%d_%d_%s' % (rnd, workers, scheduler or 'pool'))
                startup = _startup(tmp, workers, scheduler)
                load_before = _load()
                t0 = time.perf_counter()
                records, computed = run_sweep(config, out, workers=workers, progress=False,
                                              scheduler=scheduler)
                wall = time.perf_counter() - t0
                assert computed == len(cells)
                busy = sum(r['wall_time'] for r in records)
                write_report(out, config, records)
                row = dict(name=name, workers=workers, wall=wall, busy=busy, startup=startup,
                           overhead=(wall * workers - busy) / len(cells),
                           steady=((wall - startup) * workers - busy) / len(cells),
                           load='%s -> %s' % (load_before, _load()),
                           summary=_summary_without_wall_time(out),
                           cells=[_strip(json.load(open(cell_path(out, *c)))) for c in cells])
                print('  round %d, %s: %.1f s (start-up %.2f s, load %s)'
                      % (rnd + 1, name, wall, startup, row['load']), flush=True)
                if name not in best or wall < best[name]['wall']:
                    best[name] = row
                best.setdefault('all', []).append(row)
                row['round'] = rnd
        rows = [best[name] for name, _, _ in ENGINES]
        if args.rounds > 1:
            print('best of %d rounds per engine' % args.rounds)
        base = rows[0]['wall']
        print('%-26s %6s %8s %9s %9s %9s %10s  %s' % (
            'engine', 'wall s', 'speed-up', 's/cell/w', 'overhead', 'start-up', 'overhead',
            'load average (1, 5, 15 min)'))
        print('%-26s %6s %8s %9s %9s %9s %10s' % ('', '', '', '', 's/cell', 's', 'after s-u'))
        for r in rows:
            print('%-26s %6.1f %7.2fx %9.3f %9.3f %9.2f %10.3f  %s' % (
                r['name'], r['wall'], base / r['wall'], r['wall'] * r['workers'] / len(cells),
                r['overhead'], r['startup'], r['steady'], r['load']))
        local2, dask2 = rows[1], rows[2]
        print('speed-up local:2 over --workers 1: %.2fx (target >= 1.7)'
              % (base / dask2['wall']))
        print('overhead per cell, Dask / local pool (2 workers each): %.3f / %.3f s = %.2f '
              '(target <= 1.10)' % (dask2['overhead'], local2['overhead'],
                                    _ratio(dask2['overhead'], local2['overhead'])))
        print('  after start-up (less a tiny sweep wall time): %.3f / %.3f s = %.2f; '
              'start-up %.2f / %.2f s; whole cost per cell (wall x workers / cells): %.2f'
              % (dask2['steady'], local2['steady'], _ratio(dask2['steady'], local2['steady']),
                 dask2['startup'], local2['startup'], dask2['wall'] / local2['wall']))
        same_summary = all(r['summary'] == rows[0]['summary'] for r in best['all'])
        same_cells = all(r['cells'] == rows[0]['cells'] for r in best['all'])
        print('summary.csv identical on all engines (wall-time rows aside): %s; cell records '
              'identical (wall times aside): %s' % ('yes' if same_summary else 'NO',
                                                    'yes' if same_cells else 'NO'))
        if args.rounds > 1:
            # Per round (the engines ran back to back, in alternating order): less sensitive to
            # a burst of other load than the best of each engine, which may come from
            # different moments.
            speed, over = [], []
            for rnd in range(args.rounds):
                by = {r['name']: r for r in best['all'] if r['round'] == rnd}
                one, pool, dask = (by[name] for name, _, _ in ENGINES)
                speed.append(one['wall'] / dask['wall'])
                over.append(_ratio(dask['overhead'], pool['overhead']))
            print('per round: speed-up local:2 / --workers 1 %s (median %.2f); overhead Dask / '
                  'pool %s (median %.2f)' % (
                      ' '.join('%.2f' % v for v in speed), statistics.median(speed),
                      ' '.join('%.2f' % v for v in over), statistics.median(over)))
        # The sweeps themselves add up to `workers` to the load; the one before them is others'.
        print('load average before the first sweep: %.2f on %d CPUs%s' % (
            idle_load, os.cpu_count(), ': HIGH, other processes share the cores, so the '
            'speed-ups are understated' if idle_load > 0.5 * (os.cpu_count() or 1) else ''))


if __name__ == '__main__':
    main()
