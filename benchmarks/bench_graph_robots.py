"""Lockstep robot-steps per second of uhlm-graph with one robot and with several robots in one
sim (a critic and a controller per robot), on the same multi-robot world, in one run.

    .venv/bin/python benchmarks/bench_graph_robots.py [--world crossing] [--robots 1,4]
        [--episodes 3] [--repeats 2]

A robot-step is one robot's control step; a run's rate is its robot-steps over the wall time of
its episodes (each shared episode from its first robot's start event to its last robot's end,
start-up excluded). The runs alternate (1, 4, 1, 4, ...) so a load that changes affects both
alike; the table gives each count's median and its ratio to one robot. On a 2-core machine N
robots mean 2N + 1 node processes on 2 cores, so the ratio measures the machine as much as the
graph.
"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile


def graph_run(world, robots, episodes, seed, domain_id):
    """(robot-steps, wall s of the episodes, successes, robot-episodes) of one uhlm-graph run."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run')
        exe = os.path.join(sys.prefix, 'bin', 'uhlm-graph')
        subprocess.run([exe, '--world', world, '--robots', str(robots), '--episodes',
                        str(episodes), '--seed', str(seed), '--out', out, '--domain-id',
                        str(domain_id), '--no-bag'], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        with open(os.path.join(out, 'summary.json')) as f:
            names = sorted(json.load(f).get('robots', {'': None}))
        steps, walls = 0, {}
        for name in names:
            with open(os.path.join(out, name, 'steps.csv')) as f:
                steps += sum(1 for _ in csv.DictReader(f))
            with open(os.path.join(out, name, 'episodes.csv')) as f:
                for e in csv.DictReader(f):
                    # a shared episode lasts until its last robot ends it
                    walls[e['episode']] = max(walls.get(e['episode'], 0.0),
                                              float(e['wall_time']))
        with open(os.path.join(out, 'summary.json')) as f:
            summary = json.load(f)
    return steps, sum(walls.values()), summary['successes'], summary['episodes']


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--world', default='crossing')
    p.add_argument('--robots', default='1,4', help='comma-separated robot counts')
    p.add_argument('--episodes', type=int, default=3)
    p.add_argument('--repeats', type=int, default=2)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 150)))
    args = p.parse_args(argv)
    counts = [int(n) for n in args.robots.split(',')]
    rates = {n: [] for n in counts}
    done = {n: [0, 0] for n in counts}
    for _ in range(args.repeats):
        for n in counts:
            steps, wall, ok, eps = graph_run(args.world, n, args.episodes, args.seed,
                                             args.domain_id)
            rates[n].append(steps / wall)
            done[n][0] += ok
            done[n][1] += eps
    base = statistics.median(rates[counts[0]])
    print('world %s, %d episodes x %d runs per count, lockstep, one sim (cpu count %d)'
          % (args.world, args.episodes, args.repeats, os.cpu_count()))
    print('%7s %16s %10s %16s' % ('robots', 'robot-steps/s', 'ratio', 'goal / episodes'))
    for n in counts:
        rate = statistics.median(rates[n])
        print('%7d %16.1f %10.2f %16s' % (n, rate, rate / base, '%d/%d' % tuple(done[n])))


if __name__ == '__main__':
    main()
