"""Moving obstacles: success and collisions per metre of the kept rule bases and learners on
``traffic`` and on the held-out ``test/worlds/traffic_held_out.yaml`` (nobody tunes on it),
headless, seeds 0-9 x 20 episodes.

    .venv/bin/python benchmarks/bench_moving.py [--seeds 10] [--episodes 20] [--workers 2]

Each row: success rate with its Wilson 95 % interval, mean steps of the successes, collisions
(steps with a contact) per metre driven, all episodes of all seeds pooled. Not a timed figure.
"""
import argparse
from concurrent.futures import ProcessPoolExecutor
import os

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.experiments.stats import wilson_ci

HERE = os.path.dirname(os.path.abspath(__file__))
WORLDS = ('traffic', os.path.join(HERE, '..', 'test', 'worlds', 'traffic_held_out.yaml'))
# (row, learner, controller overrides): the rule bases alone and the default learner
ROWS = (
    ('map + memory (default)', 'rules', {'rules': 'map'}),
    ('map alone', 'rules', {'rules': 'map', 'map.memory': False}),
    ('boundary', 'rules', {'rules': 'boundary'}),
    ('bug2', 'rules', {'rules': 'bug2'}),
    ('rnn_rl on map (make run)', 'rnn_rl', {}),
)


def cell(job):
    world, row, seed, episodes = job
    _, learner, controller = ROWS[row]
    rec, _ = run_headless(RunConfig(world=world, episodes=episodes, seed=seed, learner=learner,
                                    controller=dict(controller)))
    return [(e.success, e.steps, e.collisions, e.path_length) for e in rec.episodes]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seeds', type=int, default=10)
    ap.add_argument('--episodes', type=int, default=20)
    ap.add_argument('--workers', type=int, default=2)
    args = ap.parse_args(argv)
    jobs = [(w, r, s, args.episodes) for w in WORLDS for r in range(len(ROWS))
            for s in range(args.seeds)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(cell, jobs))
    pooled = {}
    for (w, r, _, _), eps in zip(jobs, results):
        pooled.setdefault((w, r), []).extend(eps)
    for w in WORLDS:
        name = os.path.splitext(os.path.basename(w))[0]
        print('%s: %d seeds x %d episodes' % (name, args.seeds, args.episodes))
        print('  %-26s %-22s %10s %14s' % ('', 'success [95 %]', 'steps', 'collisions/m'))
        for r, (label, _, _) in enumerate(ROWS):
            eps = pooled[(w, r)]
            wins = [e for e in eps if e[0]]
            _, lo, hi = wilson_ci(len(wins), len(eps))
            steps = sum(e[1] for e in wins) / len(wins) if wins else float('nan')
            metres = sum(e[3] for e in eps)
            print('  %-26s %.2f [%.2f, %.2f]     %10.1f %14.3f' % (
                label, len(wins) / len(eps), lo, hi, steps,
                sum(e[2] for e in eps) / metres if metres else float('nan')))


if __name__ == '__main__':
    main()
