"""Steps per second of the same run headless (in-process, no DDS) and through the ROS graph
(three node processes in lockstep), measured side by side; prints both and their ratio.

    .venv/bin/python benchmarks/bench_graph.py [--world one_obstacle] [--episodes 5]
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

from uhlm_ros.experiments.headless import run_headless, RunConfig


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--episodes', type=int, default=5)
    p.add_argument('--seed', type=int, default=0)
    args = p.parse_args()
    t0 = time.perf_counter()
    rec, _ = run_headless(RunConfig(world=args.world, episodes=args.episodes, seed=args.seed))
    headless_s = time.perf_counter() - t0
    headless_steps = len(rec.steps)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run')
        graph = os.path.join(sys.prefix, 'bin', 'uhlm-graph')
        t0 = time.perf_counter()
        subprocess.run([graph, '--world', args.world, '--episodes', str(args.episodes),
                        '--seed', str(args.seed), '--out', out], check=True,
                       stdout=subprocess.DEVNULL)
        graph_total_s = time.perf_counter() - t0
        with open(os.path.join(out, 'steps.csv')) as f:
            graph_steps = sum(1 for _ in csv.DictReader(f))
        with open(os.path.join(out, 'summary.json')) as f:
            episodes_wall = json.load(f)['wall_time']
    h_rate = headless_steps / headless_s
    g_rate = graph_steps / episodes_wall
    print('%s, %d episodes, seed %d' % (args.world, args.episodes, args.seed))
    print('  headless    %6d steps in %6.2f s  %8.0f steps/s'
          % (headless_steps, headless_s, h_rate))
    print('  ROS graph   %6d steps in %6.2f s  %8.0f steps/s  (start to stop %.1f s)'
          % (graph_steps, episodes_wall, g_rate, graph_total_s))
    print('  ratio headless / graph: %.1f' % (h_rate / g_rate))


if __name__ == '__main__':
    main()
