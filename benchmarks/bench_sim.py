"""Throughput of the headless simulator core: World.step + World.scan per second.

    .venv/bin/python benchmarks/bench_sim.py [--world one_obstacle] [--steps 20000]

Drives the robot with a seeded mix of the paper's actions (straight, +-30 degree turns, 180
degree turn, each with forward speed) plus random arcs, resetting at episode ends, and prints
steps/s for each command mix and for scan alone.
"""
import argparse
import math
import time

import numpy as np

from sim_node.world import load_world, World


def run(world, commands):
    world.reset()
    t0 = time.perf_counter()
    for v, w in commands:
        res = world.step(v, w)
        world.scan()
        if res.done:
            world.reset()
    return len(commands) / (time.perf_counter() - t0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--world', default='one_obstacle')
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--substeps', type=int, default=10)
    parser.add_argument('--beams', type=int, default=12)
    args = parser.parse_args(argv)
    spec = load_world(args.world)
    rng = np.random.default_rng(0)
    n = args.steps
    turn = math.radians(30) / 0.5
    actions = np.array([(0.5, 0.0), (0.5, turn), (0.5, -turn), (0.0, 2 * math.pi)])
    mixes = {
        'paper actions': actions[rng.integers(0, 4, n)],
        'random arcs': np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-6.3, 6.3, n)]),
        'straight, max speed': np.tile([1.0, 0.0], (n, 1)),
    }
    print('world %s, %d beams, substeps %d, %d steps per mix (step + scan):'
          % (spec.name, args.beams, args.substeps, n))
    for label, commands in mixes.items():
        world = World(spec, seed=0, n_beams=args.beams, substeps=args.substeps)
        rate = run(world, [(float(v), float(w)) for v, w in commands])
        print('  %-20s %9.0f steps/s' % (label, rate))
    world = World(spec, seed=0, n_beams=args.beams)
    world.reset()
    t0 = time.perf_counter()
    for _ in range(n):
        world.scan()
    print('  %-20s %9.0f scans/s' % ('scan only', n / (time.perf_counter() - t0)))


if __name__ == '__main__':
    main()
