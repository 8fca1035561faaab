"""What the map memory costs: headless steps/s of ``uhlm_memory`` beside the same learner
without it (``uhlm_map``), printed side by side as ratios, and the per-episode hand-over
(``MapMemory.learn``) and map priming timed alone.

    .venv/bin/python benchmarks/bench_memory.py [--worlds test/worlds/rooms.yaml,maze]
                                                [--episodes 10] [--repeats 3]

Each row runs both conditions on the same world, seed and episodes, interleaved ``--repeats``
times (the best rate of each is kept, so a busy shared machine penalises both alike); steps/s
counts observations handled by the whole headless loop per second of this process's CPU time.
The memory shortens episodes (fewer steps to plan), so a ratio near 1 means its own cost is
small beside the map's planning per step. No target: the speed figure that matters is a uhlm
step (``benchmarks/bench_learners.py``), which the memory does not touch (it works between
episodes).
"""
import argparse
import os
import time

import numpy as np

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.experiments.registry import CONDITIONS
from uhlm_ros.navigation.episode_map import EpisodeMap, MapConfig
from uhlm_ros.navigation.map_memory import MapMemory

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_WORLDS = (os.path.join(HERE, '..', 'test', 'worlds', 'rooms.yaml'), 'maze')


def rate(world, condition, episodes, seed=0):
    cond = CONDITIONS[condition]
    cfg = RunConfig(world=world, episodes=episodes, seed=seed, learner=cond.learner,
                    controller=cond.controller(), critic=dict(cond.critic))
    t0 = time.process_time()
    rec, lr = run_headless(cfg)
    return sum(e.steps for e in rec.episodes) / (time.process_time() - t0), rec, lr


def handover(memory, episode_points, repeats):
    """Seconds per episode-end hand-over of ``episode_points`` to a copy of ``memory``, and per
    priming of a fresh map from the memory (set_prior + the first plan)."""
    best_note, best_prime = float('inf'), float('inf')
    for _ in range(repeats):
        copy = MapMemory(memory.radius, memory.max_points)
        copy.art_._set_state(memory.art_._get_state())
        t0 = time.process_time()
        copy.learn(episode_points)
        best_note = min(best_note, time.process_time() - t0)
        prior = memory.points()
        m = EpisodeMap(MapConfig())
        t0 = time.process_time()
        m.set_prior(prior)
        m.sense(np.full(12, 10.0), 10.0, tuple(prior.mean(axis=0)) + (0.0,),
                tuple(prior.max(axis=0)))
        best_prime = min(best_prime, time.process_time() - t0)
    return best_note, best_prime


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--worlds', default=','.join(DEFAULT_WORLDS))
    ap.add_argument('--episodes', type=int, default=10)
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args(argv)
    print('headless steps/s, best of %d, %d episodes per run' % (args.repeats, args.episodes))
    print('  %-12s %12s %12s %8s %10s %10s %10s %10s' % (
        'world', 'uhlm_map', 'uhlm_memory', 'ratio', 'steps w/o', 'steps with', 'memory pts',
        'ms/ep'))
    for world in args.worlds.split(','):
        best = {}
        for _ in range(args.repeats):
            for cond in ('uhlm_map', 'uhlm_memory'):
                r, rec, lr = rate(world, cond, args.episodes)
                if r > best.get(cond, (0.0,))[0]:
                    best[cond] = (r, rec, lr)
        (r0, rec0, _), (r1, rec1, _) = best['uhlm_map'], best['uhlm_memory']
        memory = rec1.memory
        pts = memory.points()
        # one episode's worth of marks: as many points as the memory holds, jittered by 1 cm
        sample = pts + np.random.default_rng(0).normal(0.0, 0.01, size=pts.shape)
        note, prime = handover(memory, sample, args.repeats)
        name = os.path.splitext(os.path.basename(world))[0]
        print('  %-12s %12.0f %12.0f %8.2f %10d %10d %10d %10.1f' % (
            name, r0, r1, r1 / r0, sum(e.steps for e in rec0.episodes),
            sum(e.steps for e in rec1.episodes), len(pts), 1e3 * (note + prime)))
        print('  %-12s learn of %d points: %.1f ms; set_prior + first plan: %.1f ms'
              % ('', len(sample), 1e3 * note, 1e3 * prime))


if __name__ == '__main__':
    main()
