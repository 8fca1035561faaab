"""What run.mcap costs: the same uhlm-graph run with and without the bag (``--no-bag``), back to
back in pairs (the order alternates from pair to pair), on the same world, seed and domain.

Per run: lockstep steps/s (steps.csv rows over the episodes' wall time, start-up excluded, as
bench_graph.py counts them), the uhlm-graph process's own CPU ms per step (its children's CPU,
less the nodes' cpu_seconds from summary.json: the monitor, which writes the bag) and the bag's
size and message count. Prints each run and the ratio of the mean rates.

    .venv/bin/python benchmarks/bench_bag.py [--world one_obstacle] [--episodes 10] [--pairs 1]
"""
import argparse
import csv
import json
import os
import resource
import subprocess
import sys
import tempfile


def comparison_parser(description, repeats):
    """The command line of a back-to-back comparison of uhlm-graph runs: world, episodes, seed,
    domain and ``repeats``, the flag of how many times the comparison runs (e.g. --pairs)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--episodes', type=int, default=10)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument(repeats, type=int, default=1)
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 117)))
    return p


def graph_command(args, out):
    """The uhlm-graph command of one run of ``args`` (world, episodes, seed, domain) into
    ``out``."""
    return [os.path.join(sys.prefix, 'bin', 'uhlm-graph'), '--world', args.world,
            '--episodes', str(args.episodes), '--seed', str(args.seed), '--out', out,
            '--domain-id', str(args.domain_id)]


def lockstep_steps(out):
    """(steps, wall s) of the run in ``out``: steps.csv's rows over the episodes' wall time
    (start-up excluded)."""
    with open(os.path.join(out, 'steps.csv')) as f:
        steps = sum(1 for _ in csv.DictReader(f))
    with open(os.path.join(out, 'episodes.csv')) as f:
        wall = sum(float(e['wall_time']) for e in csv.DictReader(f))
    return steps, wall


def one_run(args, bag):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run')
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(graph_command(args, out) + ([] if bag else ['--no-bag']),
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        steps, wall = lockstep_steps(out)
        with open(os.path.join(out, 'summary.json')) as f:
            summary = json.load(f)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    own = cpu - sum(summary['cpu_seconds'].values())
    return {'bag': bag, 'steps': steps, 'wall': wall, 'rate': steps / wall,
            'monitor_ms_per_step': 1e3 * own / steps, 'summary_bag': summary['bag']}


def main(argv=None):
    args = comparison_parser(__doc__.split('\n\n')[0], '--pairs').parse_args(argv)
    runs = []
    for i in range(args.pairs):
        for bag in ((True, False) if i % 2 == 0 else (False, True)):
            r = one_run(args, bag)
            runs.append(r)
            b = r['summary_bag']
            print('%-9s %5d steps in %6.2f s  %6.1f steps/s  monitor %5.2f ms/step  %s' % (
                'bag' if bag else '--no-bag', r['steps'], r['wall'], r['rate'],
                r['monitor_ms_per_step'],
                '%d bytes, %d messages' % (b['bytes'], b['messages']) if b else 'no bag'),
                flush=True)
    mean = {flag: sum(r['rate'] for r in runs if r['bag'] == flag) / args.pairs
            for flag in (True, False)}
    print('steps/s with the bag / without: %.3f (%.1f / %.1f, %d pair(s))'
          % (mean[True] / mean[False], mean[True], mean[False], args.pairs))


if __name__ == '__main__':
    main()
