"""The same sweep cells on three engines, side by side: the local pool with 1 and 2 worker
processes and a Dask ``LocalCluster`` of 2 workers (``--scheduler local:2``).

    .venv/bin/python benchmarks/bench_sweep.py [--rounds 3]    # 40 cells, about 2 min a round
    .venv/bin/python benchmarks/bench_sweep.py --quick         # 16 cells, one round (make bench)

What is measured (docs/distributed.md says the same). An engine with W workers runs
N cells in a sweep of wall time T (the call of ``run_sweep``: pool or cluster start-up and
shut-down included). Each cell i runs from s_i to e_i (wall clock, taken on the worker around
``run_cell``); its compute time is c_i = e_i - s_i. The worker time W x T splits exactly into

    W x T = sum c_i + start-up + dispatch + tail + shut-down
    start-up   sum over workers of (first s_i on the worker - the call of run_sweep)
    dispatch   sum over workers of the gaps between one cell's end and the next one's start
               on that worker (result serialised and returned, next cell sent and unpacked)
    tail       sum over workers of (the sweep's last e_i - the worker's last e_i): idle while
               the last cells finish (a worker that got no cell counts here whole)
    shut-down  W x (return of run_sweep - the sweep's last e_i)

- overhead per cell = (W x T - sum c_i) / N: worker time not spent computing a cell;
- steady overhead per cell = (dispatch + tail) / N: the same without start-up and shut-down,
  which are paid once per sweep (printed in seconds: start-up / W is the wait of one worker);
- dispatch per cell = dispatch / (N - W): the cost of handing out one more cell;
- compute per cell = sum c_i / N on each engine: a cell computed on an engine whose
  background threads steal CPU takes longer, which the overhead above does not see, so it is
  printed too, and so is the whole cost per cell W x T / N;
- engine CPU per cell = (CPU time of this process and all its children, sampled every 0.5 s
  with psutil, - the cells' own thread CPU) / N: the engine's own work (start-up imports,
  scheduling, transfer, monitors), the figure least sensitive to other processes' load.

Targets: the speed-up of ``local:2`` over ``--workers 1`` >= 1.7 on 2 cores; the
Dask overhead per cell within 10 % of the local pool's. ``summary.csv`` (wall-time rows aside:
a wall time is not reproducible) and every cell record (wall times and the timing of this
benchmark aside) must be identical on all engines. The load average is printed with the
figures: on a shared machine, a high one makes them unfair.
"""
import argparse
import collections
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from uhlm_ros.experiments.cells import cell_path, run_cell, SweepConfig
from uhlm_ros.experiments.report import write_report
from uhlm_ros.experiments.sweep import run_sweep

ENGINES = (('local pool, --workers 1', 1, None), ('local pool, --workers 2', 2, None),
           ('Dask, --scheduler local:2', 2, 'local:2'))
# --dask-defaults: local:2 with Dask's own worker settings (distributed.QUIET_WORKERS off), as
# in the first measurements, to show what the quiet settings change.
DEFAULTS = ('Dask local:2, Dask defaults', 2, 'local:2')
TIMING = '_bench_timing'          # the key timed_cell adds to a record (stripped for checks)


def timed_cell(config, condition, world, seed):
    """``run_cell`` with the worker's pid, wall-clock start and end and thread CPU time."""
    start, cpu = time.time(), time.thread_time()
    record = run_cell(config, condition, world, seed)
    record[TIMING] = [os.getpid(), start, time.time(), time.thread_time() - cpu]
    return record


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in ('wall_time', TIMING)}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def timeline(spans, workers, t_call, t_return):
    """Split ``workers x (t_return - t_call)`` of worker time (see the module docstring).

    ``spans``: (worker id, start, end) per cell. Returns a dict of seconds: compute,
    startup, dispatch, tail, shutdown (summing to workers x wall) and wall.
    """
    by = collections.defaultdict(list)
    for worker, start, end in spans:
        by[worker].append((start, end))
    last = max(end for _, _, end in spans)
    parts = dict(compute=sum(end - start for _, start, end in spans), startup=0.0,
                 dispatch=0.0, tail=0.0, shutdown=workers * (t_return - last),
                 wall=t_return - t_call)
    for cells in by.values():
        cells.sort()
        parts['startup'] += cells[0][0] - t_call
        parts['dispatch'] += sum(b[0] - a[1] for a, b in zip(cells, cells[1:]))
        parts['tail'] += last - cells[-1][1]
    # A worker that got no cell (fewer workers seen than started) idles the whole sweep.
    parts['tail'] += max(0, workers - len(by)) * (last - t_call)
    return parts


class TreeCPU(threading.Thread):
    """CPU time (user + system) of this process and its children, sampled every 0.5 s."""

    def __init__(self):
        super().__init__(daemon=True)
        import psutil
        self.psutil, self.me, self.seen = psutil, psutil.Process(), {}
        self.done = threading.Event()
        self.base = self._cpu(self.me)

    @staticmethod
    def _cpu(proc):
        t = proc.cpu_times()
        return t.user + t.system

    def _sample(self):
        for proc in [self.me] + self.me.children(recursive=True):
            try:
                self.seen[proc.pid] = self._cpu(proc)
            except self.psutil.Error:       # gone since children() listed it
                pass

    def run(self):
        while not self.done.wait(0.5):
            self._sample()

    def stop(self):
        self.done.set()
        self.join()
        self._sample()
        return sum(self.seen.values()) - self.base


def _tree_cpu():
    try:
        return TreeCPU()
    except ImportError:                     # psutil comes with the [dask] extra
        return None


def _ratio(a, b):
    return a / b if b > 0 else float('inf')


def _load():
    return '%.2f %.2f %.2f' % os.getloadavg()


def run_engine(config, out, workers, scheduler, dask_defaults=False):
    """One sweep on one engine; its figures (see the module docstring) as a dict."""
    if dask_defaults:
        from uhlm_ros.experiments import distributed
        saved = dict(distributed.LOCAL_CONFIG)
        distributed.LOCAL_CONFIG.clear()
        distributed.LOCAL_CONFIG.update(distributed.LOCAL_RULES)
        try:
            return run_engine(config, out, workers, scheduler)
        finally:
            distributed.LOCAL_CONFIG.clear()
            distributed.LOCAL_CONFIG.update(saved)
    cells = config.cells()
    cpu = _tree_cpu()
    if cpu is not None:
        cpu.start()
    t0 = time.time()
    records, computed = run_sweep(config, out, workers=workers, progress=False,
                                  scheduler=scheduler, cell_fn=timed_cell)
    t1 = time.time()
    tree = cpu.stop() if cpu is not None else float('nan')
    assert computed == len(cells)
    parts = timeline([r[TIMING][:3] for r in records], workers, t0, t1)
    n = len(cells)
    own_cpu = sum(r[TIMING][3] for r in records)
    return dict(parts, workers=workers, cells=n,
                overhead=(workers * parts['wall'] - parts['compute']) / n,
                steady=(parts['dispatch'] + parts['tail']) / n,
                per_dispatch=parts['dispatch'] / max(1, n - workers),
                per_cell=parts['compute'] / n, cost=workers * parts['wall'] / n,
                engine_cpu=(tree - own_cpu) / n, busy=sum(r['wall_time'] for r in records))


def _summary_without_wall_time(out):
    with open(os.path.join(out, 'summary.csv')) as f:
        return [line for line in f if ',wall_time,' not in line]


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--conditions', default='mlp_art_rl_1,qlearning_simple')
    p.add_argument('--worlds', default='one_obstacle,multi_obstacle')
    p.add_argument('--seeds', type=int, default=None, help='default 10 (quick: 4)')
    p.add_argument('--episodes', type=int, default=20)
    p.add_argument('--repeat', type=int, default=5)
    p.add_argument('--rounds', type=int, default=1,
                   help='run every engine this many times, in alternating order')
    p.add_argument('--quick', action='store_true', help='4 seeds (16 cells), as make bench')
    p.add_argument('--dask-defaults', action='store_true',
                   help="also run local:2 with Dask's default worker settings")
    p.add_argument('--child', type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument('--child-out', default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    seeds = args.seeds or (4 if args.quick else 10)
    config = SweepConfig(conditions=tuple(args.conditions.split(',')),
                         worlds=tuple(args.worlds.split(',')), seeds=seeds,
                         episodes=args.episodes, repeat=args.repeat)
    engines = ENGINES + (DEFAULTS,)
    if args.child is not None:       # one sweep in this fresh process; its figures as JSON
        name, workers, scheduler = engines[args.child]
        row = run_engine(config, args.child_out, workers, scheduler, name == DEFAULTS[0])
        print('BENCH_ROW ' + json.dumps(row))
        return
    cells = config.cells()
    idle_load = os.getloadavg()[0]
    print('%d cells (%s x %s x %d seeds, %d + 2 x %d episodes), code %s, %d CPUs'
          % (len(cells), args.conditions, args.worlds, seeds, args.episodes, args.repeat,
             config.code, os.cpu_count()))
    runs = []
    engines = engines if args.dask_defaults else ENGINES
    child = [sys.executable, os.path.abspath(__file__), '--conditions', args.conditions,
             '--worlds', args.worlds, '--seeds', str(seeds), '--episodes', str(args.episodes),
             '--repeat', str(args.repeat)]
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.rounds):
            # Alternate the order per round, so a burst of other load hits no engine always.
            order = engines if rnd % 2 == 0 else engines[::-1]
            for index, (name, workers, scheduler) in enumerate(order):
                out = os.path.join(tmp, '%d_%d' % (rnd, index))
                load_before = _load()
                # Each sweep in a fresh process, as the CLI runs it: no engine inherits another's
                # imports or warm caches (local:N workers fork from the submitting process, so
                # they would start with whatever an earlier sweep had imported).
                row = _run_child(child + ['--child', str((ENGINES + (DEFAULTS,)).index(
                    (name, workers, scheduler))), '--child-out', out])
                records = [json.load(open(cell_path(out, *c))) for c in cells]
                write_report(out, config, records)
                row.update(name=name, round=rnd, load='%s -> %s' % (load_before, _load()),
                           summary=_summary_without_wall_time(out),
                           records=[_strip(r) for r in records])
                runs.append(row)
                print('  round %d, %s: %.1f s (start-up %.2f s, load %s)'
                      % (rnd + 1, name, row['wall'], row['startup'] / workers, row['load']),
                      flush=True)
    report(runs, args.rounds, idle_load, engines)


def _run_child(command):
    proc = subprocess.run(command, capture_output=True, text=True)
    lines = [line for line in proc.stdout.splitlines() if line.startswith('BENCH_ROW ')]
    if proc.returncode or not lines:
        raise SystemExit('bench_sweep: a sweep failed (%s):\n%s' % (' '.join(command),
                                                                    proc.stderr[-3000:]))
    return json.loads(lines[-1][len('BENCH_ROW '):])


def _median_row(rows):
    keys = [k for k, v in rows[0].items() if isinstance(v, float)]
    return dict(rows[0], **{k: statistics.median(r[k] for r in rows) for k in keys})


def report(runs, rounds, idle_load, engines=ENGINES):
    by_name = collections.defaultdict(list)
    for r in runs:
        by_name[r['name']].append(r)
    rows = [_median_row(by_name[name]) for name, _, _ in engines]
    if rounds > 1:
        print('median of %d rounds per engine (and per figure)' % rounds)
    print('%-26s %6s %8s %8s %8s %8s %8s %8s %8s %8s %8s' % (
        'engine', 'wall', 'speed-up', 'compute', 'overhead', 'steady', 'dispatch', 'start-up',
        'tail', 'shut-dn', 'eng. CPU'))
    print('%-26s %6s %8s %8s %8s %8s %8s %8s %8s %8s %8s' % (
        '', 's', '', 's/cell', 's/cell', 's/cell', 'ms/cell', 's/worker', 'worker-s', 's',
        's/cell'))
    base = rows[0]['wall']
    for r in rows:
        print('%-26s %6.1f %7.2fx %8.3f %8.4f %8.4f %8.1f %8.2f %8.2f %8.3f %8.3f' % (
            r['name'], r['wall'], base / r['wall'], r['per_cell'], r['overhead'], r['steady'],
            1000 * r['per_dispatch'], r['startup'] / r['workers'], r['tail'],
            r['shutdown'] / r['workers'], r['engine_cpu']))
    for r in rows:
        print('  load average (1, 5, 15 min) %s: %s' % (r['name'], ', '.join(
            x['load'] for x in by_name[r['name']])))
    one, pool, dask = rows[:3]
    print('speed-up local:2 over --workers 1: %.2fx (target >= 1.7)'
          % (one['wall'] / dask['wall']))
    print('overhead per cell, Dask / local pool (2 workers each): %.4f / %.4f s = %.2f '
          '(target <= 1.10)' % (dask['overhead'], pool['overhead'],
                                _ratio(dask['overhead'], pool['overhead'])))
    print('  steady (start-up and shut-down apart): %.4f / %.4f s = %.2f; start-up %.2f / '
          '%.2f s per worker; dispatch %.1f / %.1f ms per cell' % (
              dask['steady'], pool['steady'], _ratio(dask['steady'], pool['steady']),
              dask['startup'] / 2, pool['startup'] / 2, 1000 * dask['per_dispatch'],
              1000 * pool['per_dispatch']))
    print('  compute per cell %.3f / %.3f s = %.3f; whole cost per cell (wall x workers / '
          'cells) %.3f / %.3f s = %.3f; engine CPU per cell %.3f / %.3f s' % (
              dask['per_cell'], pool['per_cell'], _ratio(dask['per_cell'], pool['per_cell']),
              dask['cost'], pool['cost'], _ratio(dask['cost'], pool['cost']),
              dask['engine_cpu'], pool['engine_cpu']))
    if len(rows) > 3:
        loud = rows[3]
        print('  Dask with its default worker settings: overhead %.4f s/cell (%.2f of the '
              'pool\'s), compute %.3f s/cell (%.3f of the pool\'s), whole cost %.3f of the '
              'pool\'s, engine CPU %.3f s/cell' % (
                  loud['overhead'], _ratio(loud['overhead'], pool['overhead']),
                  loud['per_cell'], _ratio(loud['per_cell'], pool['per_cell']),
                  _ratio(loud['cost'], pool['cost']), loud['engine_cpu']))
    first = runs[0]
    same_summary = all(r['summary'] == first['summary'] for r in runs)
    same_cells = all(r['records'] == first['records'] for r in runs)
    print('summary.csv identical on all engines (wall-time rows aside): %s; cell records '
          'identical (wall times aside): %s' % ('yes' if same_summary else 'NO',
                                                'yes' if same_cells else 'NO'))
    if rounds > 1:
        # Per round (the engines ran back to back, in alternating order): less sensitive to
        # a burst of other load than figures from different moments.
        speed, over, steady, cost = [], [], [], []
        for rnd in range(rounds):
            by = {r['name']: r for r in runs if r['round'] == rnd}
            one, pool, dask = (by[name] for name, _, _ in ENGINES)
            speed.append(one['wall'] / dask['wall'])
            over.append(_ratio(dask['overhead'], pool['overhead']))
            steady.append(_ratio(dask['steady'], pool['steady']))
            cost.append(_ratio(dask['cost'], pool['cost']))
        for label, values in (('speed-up local:2 / --workers 1', speed),
                              ('overhead Dask / pool', over), ('steady overhead', steady),
                              ('whole cost per cell', cost)):
            print('per round: %s %s (median %.2f)' % (
                label, ' '.join('%.2f' % v for v in values), statistics.median(values)))
    # The sweeps themselves add up to `workers` to the load; the one before them is others'.
    print('load average before the first sweep: %.2f on %d CPUs%s' % (
        idle_load, os.cpu_count(), ': HIGH, other processes share the cores, so the '
        'speed-ups are understated' if idle_load > 0.5 * (os.cpu_count() or 1) else ''))


if __name__ == '__main__':
    main()
