"""Tuning on the tuning worlds only, with seeds the sweep never uses.

``python -m uhlm_ros.experiments.tune [--out FILE]`` scores every candidate of ``GRID`` (a
learner with controller overrides) by its mean success over ``TUNING_SEEDS`` x episodes in the
tuning worlds. Held-out worlds (:data:`~.sweep.HELD_OUT_WORLDS`) are refused, so nothing tuned
here has seen them; the sweep evaluates on seeds 0..9, disjoint from the tuning seeds.
"""
import argparse
import itertools
import json
import multiprocessing
import os
import sys

from sim_node.world import list_worlds
from uhlm_ros.experiments.headless import build_learner, run_headless, RunConfig
from uhlm_ros.experiments.sweep import HELD_OUT_WORLDS

TUNING_SEEDS = tuple(range(100, 105))


def _held_out_file(world):
    """True for a world file that is a held-out world under another path or name."""
    if world in list_worlds():
        return False
    try:
        from sim_node.world import load_world
        return load_world(world).name in HELD_OUT_WORLDS
    except ValueError:
        return False


def tuning_worlds():
    return tuple(w for w in list_worlds() if w not in HELD_OUT_WORLDS)


def _grid():
    grid = [('mlp_art_rl', {}), ('rules', {}), ('random', {})]
    for eps, jitter, rate in itertools.product((0.05, 0.1, 0.2), (0.5, 3.0), (0.5, 2.0)):
        grid.append(('mlp_art_rl_current_award',
                     {'epsilon': eps, 'jitter': jitter, 'rate': rate}))
    for target_far, obstacle_far in itertools.product((1.0, 2.0, 3.0), (1.2, 1.8)):
        policy = {'target_far': target_far, 'obstacle_far': obstacle_far}
        grid.append(('rules', dict(policy)))
        grid.append(('mlp_art_rl', dict(policy)))
        grid.append(('mlp_art_rl_current_award', dict(policy, epsilon=0.1)))
    return grid


GRID = _grid()


def score(learner, controller, worlds, seeds=TUNING_SEEDS, episodes=20):
    """Mean success over worlds x seeds x episodes (learning carried within a seed)."""
    bad = [w for w in worlds if w in HELD_OUT_WORLDS or _held_out_file(w)]
    if bad:
        raise ValueError('refusing to tune on held-out world(s): %s' % ', '.join(bad))
    ok = n = 0
    for w in worlds:
        for s in seeds:
            cfg = RunConfig(world=w, episodes=episodes, seed=s, learner=learner,
                            controller=dict(controller))
            lr = build_learner(cfg)
            end = getattr(lr, 'end_episode', None)
            rec, _ = run_headless(cfg, learner=lr,
                                  progress=(lambda _e: end()) if end else None)
            ok += sum(e.success for e in rec.episodes)
            n += len(rec.episodes)
    return ok / n


def _job(args):
    learner, controller, worlds = args
    return dict(learner=learner, controller=controller,
                success=score(learner, controller, worlds))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--out', default='results/tuning.json')
    p.add_argument('--workers', type=int, default=2)
    args = p.parse_args(argv)
    if os.path.dirname(args.out):
        os.makedirs(os.path.dirname(args.out), exist_ok=True)
    worlds = tuning_worlds()
    with multiprocessing.get_context('spawn').Pool(args.workers) as pool:
        results = []
        for i, r in enumerate(pool.imap(_job, [(lr, c, worlds) for lr, c in GRID])):
            results.append(r)
            sys.stderr.write('\r%d/%d' % (i + 1, len(GRID)))
    sys.stderr.write('\n')
    with open(args.out, 'w') as f:
        json.dump(dict(worlds=worlds, seeds=TUNING_SEEDS, results=results), f, indent=1)
    for r in sorted(results, key=lambda r: -r['success']):
        print('%.3f  %-26s %s' % (r['success'], r['learner'], r['controller']))
    return 0


if __name__ == '__main__':
    sys.exit(main())
