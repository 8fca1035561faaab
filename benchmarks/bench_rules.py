"""Headless steps/s with the boundary rule base (``rules:=boundary``) and the map rule base
(``rules:=map``) beside today's simple rules (``rules:=simple``), printed side by side as ratios.

    .venv/bin/python benchmarks/bench_rules.py [--worlds one_obstacle,u_trap] [--episodes 10]
                                                [--repeats 3]

Each row runs the same learner, world, seeds and episodes under both rule bases, interleaved
``--repeats`` times (the best rate of each is kept, so a busy shared machine penalises both
alike). Steps/s counts observations handled by the whole headless loop (sim step, scan, critic,
agent) per second of this process's CPU time (``time.process_time``: on a machine shared with
other jobs, wall time mostly measures the wait for a core). The second table times
``Agent.decide`` alone on the same 200 recorded observations, which isolates the rule base.
Targets: boundary within 10% of simple (ratio >= 0.90); the map rule base at 0.7 of the boundary
rules (map/bnd >= 0.70; its columns show what the episode map and its planner cost per step).
"""
import argparse
import math
import time

import numpy as np

from sim_node.world import World
from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.learners import make as make_learner
from uhlm_ros.navigation.agent import Agent, AgentConfig
from uhlm_ros.navigation.episode_map import EpisodeMap


def rate(world, learner, rules, episodes, seed=0, **controller):
    """Headless steps/s; ``rules`` 'map_whole' is the map rule base with every plan over the
    whole grid (EpisodeMap.bounded False: the same plans, the cost before the bound)."""
    EpisodeMap.bounded = rules != 'map_whole'
    cfg = RunConfig(world=world, episodes=episodes, seed=seed, learner=learner,
                    controller=dict(controller, rules='map' if rules == 'map_whole' else rules))
    try:
        t0 = time.process_time()
        rec, _ = run_headless(cfg)
        return sum(e.steps for e in rec.episodes) / (time.process_time() - t0)
    finally:
        EpisodeMap.bounded = True


def decide_rate(world, rules, n=3000, seed=0):
    """Agent.decide calls per second on the same recorded observations (random poses)."""
    w = World(world, seed=seed)
    w.reset()
    rng = np.random.default_rng(seed)
    size = w.spec.size
    obs = []
    while len(obs) < 200:
        x, y = rng.uniform(0.5, size[0] - 0.5), rng.uniform(0.5, size[1] - 0.5)
        if w.clearance((x, y)) > 0.3:
            w._set_pose(x, y, rng.uniform(-math.pi, math.pi))
            obs.append((w.scan(), w.pose))
    agent = Agent(make_learner('rules'), AgentConfig(rules=rules))
    meta = (w.angle_min, w.angle_increment, w.range_min, w.range_max)
    t0 = time.process_time()
    for i in range(n):
        scan, pose = obs[i % len(obs)]
        agent.decide(i, scan, *meta, pose, w.goal)
    return n / (time.process_time() - t0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--worlds', default='one_obstacle,u_trap,cluttered')
    p.add_argument('--learners', default='rules,random')
    p.add_argument('--episodes', type=int, default=10)
    p.add_argument('--repeats', type=int, default=3)
    args = p.parse_args(argv)
    print('headless steps/s, best of %d, %d episodes per run' % (args.repeats, args.episodes))
    print('(map whole: the map rule base with every plan over the whole grid, as before the '
          'bounded replan)')
    print('  %-14s %-8s %10s %10s %10s %10s %8s %8s %8s %10s' % (
        'world', 'learner', 'simple', 'boundary', 'map', 'map whole', 'bnd/smp', 'map/smp',
        'map/bnd', 'map/whole'))
    worst = None
    for world in args.worlds.split(','):
        for learner in args.learners.split(','):
            best = {'simple': 0.0, 'boundary': 0.0, 'map': 0.0, 'map_whole': 0.0}
            for _ in range(args.repeats):
                for rules in best:
                    best[rules] = max(best[rules], rate(world, learner, rules, args.episodes))
            ratio = best['boundary'] / best['simple']
            worst = ratio if worst is None else min(worst, ratio)
            print('  %-14s %-8s %10.0f %10.0f %10.0f %10.0f %8.2f %8.2f %8.2f %10.2f' % (
                world, learner, best['simple'], best['boundary'], best['map'],
                best['map_whole'], ratio, best['map'] / best['simple'],
                best['map'] / best['boundary'], best['map'] / best['map_whole']))
    print('worst ratio boundary/simple: %.2f (target >= 0.90); map/boundary: target >= 0.70'
          % worst)
    print('Agent.decide alone (same observations), best of %d:' % args.repeats)
    for world in args.worlds.split(','):
        best = {'simple': 0.0, 'boundary': 0.0, 'map': 0.0}
        for _ in range(args.repeats):
            for rules in best:
                best[rules] = max(best[rules], decide_rate(world, rules))
        print('  %-14s %-8s %10.0f %10.0f %10.0f %8.2f %8.2f %8.2f' % (
            world, 'rules', best['simple'], best['boundary'], best['map'],
            best['boundary'] / best['simple'], best['map'] / best['simple'],
            best['map'] / best['boundary']))


if __name__ == '__main__':
    main()
