"""Relearning when the world changes: the map rule base with no map memory, with the memory
that never forgets (``map.memory_forget: 0``) and with the forgetting memory (the default,
``map.memory_forget: 3``), paired over shared seeds, headless.

    .venv/bin/python benchmarks/bench_relearning.py [--seeds 10] [--episodes 20]
                                                    [--static u_trap,cluttered,double_u,maze]
                                                    [--workers 2]

1. ``doorway``: the short way is a door closed in episodes 0-4 and open from episode 5. Mean
   steps per episode over the seeds for each variant, and each variant's steps in episodes 5-9
   against its own mean over episodes 10-19 (the open-door steps). Target: the forgetting memory
   is within 10 % of its open-door steps by episode 7.
2. The static held-out worlds (nothing changes, nothing was tuned on them): each seed's mean
   steps over the learning episodes, the paired difference forgetting - none and forgetting -
   never (mean [95 % t interval] in % of the other's mean, Wilcoxon p). Target: the forgetting
   memory never does worse than no memory by more than 5 %.

Not a timed figure: steps are sim steps, deterministic for a seed (the same on any machine).
"""
import argparse
from concurrent.futures import ProcessPoolExecutor
import os

import numpy as np

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.experiments.registry import CONDITIONS, HELD_OUT_WORLDS
from uhlm_ros.experiments.stats import paired_comparison

VARIANTS = {'none': {'map.memory': False},
            'never': {'map.memory': True, 'map.memory_forget': 0},
            'forget': {'map.memory': True}}


def steps_of(job):
    """Steps of every episode of one run: (world, variant, seed, episodes)."""
    world, variant, seed, episodes = job
    cond = CONDITIONS['rules_map']
    controller = dict(cond.controller(), **VARIANTS[variant])
    rec, _ = run_headless(RunConfig(world=world, episodes=episodes, seed=seed,
                                    learner=cond.learner, controller=controller,
                                    critic=dict(cond.critic)))
    return [e.steps for e in rec.episodes]


def run_all(worlds, seeds, episodes, workers):
    jobs = [(w, v, s, episodes) for w in worlds for v in VARIANTS for s in range(seeds)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(steps_of, jobs))
    out = {}
    for (w, v, s, _), steps in zip(jobs, results):
        out.setdefault(w, {}).setdefault(v, {})[s] = steps
    return out


def doorway_report(runs, episodes):
    print('doorway (door closed in episodes 0-4, open from 5): mean steps per episode over '
          '%d seeds' % len(runs['none']))
    print('  %-7s %s' % ('episode', ' '.join('%5d' % e for e in range(episodes))))
    for v in VARIANTS:
        mean = np.mean([runs[v][s] for s in sorted(runs[v])], axis=0)
        print('  %-7s %s' % (v, ' '.join('%5.0f' % m for m in mean)))
    if episodes < 12:
        return
    for v in VARIANTS:
        mean = np.mean([runs[v][s] for s in sorted(runs[v])], axis=0)
        settled = float(np.mean(mean[10:]))
        within = [e for e in range(5, episodes) if mean[e] <= 1.1 * settled]
        print('  %-7s open-door steps (episodes 10-%d) %.1f; first episode from 5 within 10 %%: '
              '%s' % (v, episodes - 1, settled, within[0] if within else 'none'))


def static_report(runs, worlds):
    print('static held-out worlds: per-seed mean steps, paired (mean [95 % t interval] in % of '
          'the second, Wilcoxon p)')
    print('  %-10s %8s %8s %8s   %-34s %-34s'
          % ('world', 'none', 'never', 'forget', 'forget - none', 'forget - never'))
    for w in worlds:
        means = {v: {s: float(np.mean(x)) for s, x in runs[w][v].items()} for v in VARIANTS}
        cells = []
        for other in ('none', 'never'):
            c = paired_comparison(means['forget'], means[other])
            base = float(np.mean(list(means[other].values())))
            cells.append('%+.1f %% [%+.1f, %+.1f], p %.3g' % (
                100 * c['mean'] / base, 100 * c['low'] / base, 100 * c['high'] / base,
                c['wilcoxon_p']))
        name = os.path.splitext(os.path.basename(w))[0]
        print('  %-10s %8.1f %8.1f %8.1f   %-34s %-34s' % (
            name, *(np.mean(list(means[v].values())) for v in VARIANTS), *cells))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=10)
    ap.add_argument('--episodes', type=int, default=20)
    ap.add_argument('--static', default=','.join(HELD_OUT_WORLDS),
                    help='static worlds for the paired check ("" to skip)')
    ap.add_argument('--doorway', default='doorway',
                    help='the world whose door opens at episode 5 ("" to skip)')
    ap.add_argument('--workers', type=int, default=2)
    args = ap.parse_args(argv)
    static = [w for w in args.static.split(',') if w]
    doorway = [args.doorway] if args.doorway else []
    runs = run_all(doorway + static, args.seeds, args.episodes, args.workers)
    if doorway:
        doorway_report(runs[args.doorway], args.episodes)
    if static:
        static_report(runs, static)


if __name__ == '__main__':
    main()
