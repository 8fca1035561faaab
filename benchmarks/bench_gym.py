"""Control periods per second of UHLMNav-v0 against the headless runner, side by side.

1. The same cells (world, seed, episodes, learner) run by the headless runner and through the
   Gymnasium loop (``control='hybrid'``, the learner adapter): the two produce the same
   episodes, so the ratio of their times is the environment's overhead (target <= 15%). Both
   run in this one process, so they are timed in CPU seconds of the process
   (``time.process_time``), which time slices lost to the other users of the machine do not
   inflate.
2. One environment, a SyncVectorEnv of 4 and an AsyncVectorEnv of 4 (and of 2) stepped with
   seeded random actions (``control='agent'``): the vector speed-up in wall time (it is about
   using several processes), with the load average beside it (the machine is shared).

Each figure is the best of ``--repeats`` runs, interleaved.

    .venv/bin/python benchmarks/bench_gym.py [--world one_obstacle] [--episodes 10] [--repeats 5]
"""
import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

from uhlm_ros.experiments.headless import run_headless, RunConfig
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
from uhlm_ros.gym.adapter import build_learner, run_learner


def headless_cell(world, learner, episodes, seed):
    t0 = time.process_time()
    rec, _ = run_headless(RunConfig(world=world, episodes=episodes, seed=seed, learner=learner))
    return sum(e.steps for e in rec.episodes), time.process_time() - t0


def gym_cell(world, learner, episodes, seed):
    t0 = time.process_time()
    env = gym.make('UHLMNav-v0', world=world, control='hybrid')
    rows, _ = run_learner(env, build_learner(learner, seed=seed), episodes, seed=seed)
    return sum(r['steps'] for r in rows), time.process_time() - t0


def vector_run(world, n_envs, kind, steps, seed):
    """Control periods per second of ``steps`` vector steps of random actions."""
    def make():
        return gym.make('UHLMNav-v0', world=world)
    if kind == 'single':
        env = make()
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        periods = 0
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, info = env.step(int(rng.integers(4)))
            periods += info['periods']
            if terminated or truncated:
                env.reset()
        elapsed = time.perf_counter() - t0
        env.close()
        return periods, elapsed
    cls = gym.vector.SyncVectorEnv if kind == 'sync' else gym.vector.AsyncVectorEnv
    vec = cls([make] * n_envs)
    try:
        vec.reset(seed=[seed + i for i in range(n_envs)])
        rng = np.random.default_rng(seed)
        periods = 0
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, _, _, info = vec.step(rng.integers(4, size=n_envs))
            periods += int(np.sum(info['periods']))
        elapsed = time.perf_counter() - t0
    finally:
        vec.close()
    return periods, elapsed


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--episodes', type=int, default=10)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--repeats', type=int, default=5)
    p.add_argument('--vector-steps', type=int, default=1500,
                   help='steps of each vector (each steps 4 environments)')
    args = p.parse_args()
    print('UHLMNav-v0 against the headless runner: %s, %d episodes, seed %d, best of %d'
          % (args.world, args.episodes, args.seed, args.repeats))
    print('  %-34s %8s %9s %10s' % ('', 'periods', 'CPU s', 'periods/s'))
    for learner in ('rules', 'mlp_art_rl'):
        results = {}
        ratios = []
        for _ in range(args.repeats):        # interleaved pairs, so load changes hit both
            pair = {}
            for name, fn in (('headless', headless_cell), ('gym', gym_cell)):
                n, s = pair[name] = fn(args.world, learner, args.episodes, args.seed)
                if name not in results or s < results[name][1]:
                    results[name] = (n, s)
            ratios.append(pair['gym'][1] / pair['headless'][1])
        (hn, hs), (gn, gs) = results['headless'], results['gym']
        assert hn == gn, 'the two runs differ: %d vs %d periods' % (hn, gn)
        print('  %-34s %8d %9.3f %10.0f' % ('headless runner, ' + learner, hn, hs, hn / hs))
        print('  %-34s %8d %9.3f %10.0f' % ('gym + adapter (hybrid), ' + learner, gn, gs,
                                            gn / gs))
        print('  %-34s best %+.1f%%, median of the pairs %+.1f%% (target <= +15%%)'
              % ('overhead of the gym loop', 100.0 * (gs / hs - 1.0),
                 100.0 * (statistics.median(ratios) - 1.0)))
    load0 = os.getloadavg()
    steps = args.vector_steps
    rates = {}
    for _ in range(args.repeats):     # interleaved, so a change of load hits every figure
        for label, kind, n_envs, n_steps in (('single', 'single', 1, 4 * steps),
                                             ('sync', 'sync', 4, steps),
                                             ('async', 'async', 4, steps),
                                             ('async2', 'async', 2, 2 * steps)):
            n, s = vector_run(args.world, n_envs, kind, n_steps, args.seed)
            rates[label] = max(rates.get(label, 0.0), n / s)
    load1 = os.getloadavg()
    print('random actions (control=agent), %d periods per figure, best of %d'
          % (4 * steps, args.repeats))
    print('  %-34s %10.0f periods/s' % ('one environment', rates['single']))
    for kind, label in (('sync', 'SyncVectorEnv of 4'), ('async', 'AsyncVectorEnv of 4'),
                        ('async2', 'AsyncVectorEnv of 2 (one per core)')):
        print('  %-34s %10.0f periods/s  x%.2f'
              % (label, rates[kind], rates[kind] / rates['single']))
    print('  cores %d, load average (1 min) %.2f before, %.2f after'
          % (os.cpu_count(), load0[0], load1[0]))


if __name__ == '__main__':
    main()
