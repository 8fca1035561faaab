"""Does the lockstep start-up lose a step? Two namespaced graphs of the same seed at once on one
domain, beside ``--busy`` busy loops, ``--runs`` times; each run's steps compared with the
headless runner's, row by row.

    .venv/bin/python benchmarks/bench_startup.py [--runs 20] [--busy 2] [--world one_obstacle]
                                                 [--episodes 2]

Prints, per run, each graph's step count, whether it kept step for step with the headless run
(the same stamps, modes, actions, awards), whether it started one period late (the sim held
still for lockstep_timeout: a first command lost) and the nodes' warnings; then the count of
runs whose two graphs both kept step for step. Not a timed figure: it counts events under load.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

from uhlm_ros.experiments.headless import run_headless, RunConfig

KEYS = ('episode', 'step', 'mode', 'action', 'award', 'clusters', 'created')


def busy_loops(n):
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def headless_rows(world, seed, episodes, out):
    rec, _ = run_headless(RunConfig(world=world, episodes=episodes, seed=seed))
    rec.write(out, plots=False)
    return list(csv.DictReader(open(os.path.join(out, 'steps.csv'))))


def verdict(rows, reference):
    """'same', 'late' (a whole number of periods ahead, otherwise the same) or 'differs'."""
    if len(rows) != len(reference) or not rows:
        return 'differs'
    if any(r[k] != h[k] for r, h in zip(rows, reference) for k in KEYS):
        return 'differs'
    offset = float(rows[0]['time']) - float(reference[0]['time'])
    return 'same' if abs(offset) < 1e-9 else 'late'


def one_run(tmp, world, seed, episodes, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    procs = {}
    for ns in ('/a', '/b'):
        out = os.path.join(tmp, ns.strip('/'))
        procs[ns] = (subprocess.Popen(
            [os.path.join(os.path.dirname(sys.executable), 'uhlm-graph'), '--world', world,
             '--episodes', str(episodes), '--seed', str(seed), '--out', out, '--namespace', ns],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            env=env), out)
    results = {}
    for ns, (proc, out) in procs.items():
        _, err = proc.communicate(timeout=300)
        if proc.returncode != 0:
            results[ns] = (None, 'exit %d: %s' % (proc.returncode, err.strip()[-200:]), {})
            continue
        rows = list(csv.DictReader(open(os.path.join(out, 'steps.csv'))))
        summary = json.load(open(os.path.join(out, 'summary.json')))
        results[ns] = (rows, None, summary.get('warnings', {}))
    return results


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=20)
    ap.add_argument('--busy', type=int, default=2, help='busy loops beside the graphs')
    ap.add_argument('--world', default='one_obstacle')
    ap.add_argument('--episodes', type=int, default=2)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0) or 90))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        reference = headless_rows(args.world, args.seed, args.episodes,
                                  os.path.join(tmp, 'headless'))
        print('%d runs of two graphs (seed %d, %s, %d episodes, %d steps headless) beside %d '
              'busy loops' % (args.runs, args.seed, args.world, args.episodes, len(reference),
                              args.busy))
        loops = busy_loops(args.busy)
        kept = 0
        try:
            for i in range(args.runs):
                res = one_run(os.path.join(tmp, 'run%d' % i), args.world, args.seed,
                              args.episodes, args.domain)
                cells = []
                both = True
                for ns, (rows, error, warnings) in sorted(res.items()):
                    if rows is None:
                        cells.append('%s: %s' % (ns, error))
                        both = False
                        continue
                    v = verdict(rows, reference)
                    both = both and v == 'same'
                    cells.append('%s: %d steps, %s%s' % (
                        ns, len(rows), v, ', warned: %s' % warnings if warnings else ''))
                kept += both
                print('  run %2d  %s' % (i + 1, ' | '.join(cells)))
        finally:
            for p in loops:
                p.kill()
                p.wait()
        print('both graphs step for step with the headless run: %d of %d runs' % (kept, args.runs))


if __name__ == '__main__':
    main()
