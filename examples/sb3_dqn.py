"""A deep-RL baseline on UHLMNav-v0: Stable-Baselines3's DQN, when it is installed.

Trains DQN (``MlpPolicy``) on one world with one seed, then runs greedy evaluation episodes on
the seed the experiments use for their frozen phase, and writes ``episodes.csv`` with the
columns of the experiments' report (``uhlm_ros.experiments.aggregate.EPISODE_COLUMNS``):
phase ``learn`` for the training episodes, ``frozen`` for the greedy ones (the learned policy,
no more learning, on new start poses: the sweep's "frozen" phase). Stable-Baselines3 and torch
are not dependencies of uhlm_ros: without them the script prints one line and exits 0.

    .venv/bin/python examples/sb3_dqn.py [--world one_obstacle] [--seed 0] [--timesteps 20000]
        [--episodes 20] [--control hybrid|agent] [--set NAME=VALUE ...] [--out runs/sb3_dqn]
"""
import argparse
import csv
import math
import os
import sys
import time

import gymnasium as gym
import yaml

from uhlm_ros.experiments.aggregate import EPISODE_COLUMNS
from uhlm_ros.experiments.cells import REPEAT_SEED_OFFSET
import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)


class EpisodeLog(gym.Wrapper):
    """Keeps the ``episode_row`` of every episode that ends, tagged with the current phase."""

    def __init__(self, env, phase='learn'):
        super().__init__(env)
        self.phase = phase
        self.rows = []
        self._wall0 = time.perf_counter()

    def reset(self, **kwargs):
        self._wall0 = time.perf_counter()
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            row = dict(info['episode_row'], phase=self.phase, clusters_created=0,
                       clusters_total=0, wall_time=time.perf_counter() - self._wall0)
            self.rows.append(row)
        return obs, reward, terminated, truncated, info


def write_episodes(path, rows, condition, world, seed):
    """``episodes.csv`` of the experiments' report; episodes numbered per phase from 0."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    counters = {}
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=EPISODE_COLUMNS, extrasaction='ignore')
        writer.writeheader()
        for row in rows:
            n = counters.get(row['phase'], 0)
            counters[row['phase']] = n + 1
            out = dict(row, condition=condition, world=world, seed=seed, episode=n)
            writer.writerow({k: ('' if isinstance(v, float) and math.isnan(v) else v)
                             for k, v in out.items()})
    return path


def build_parser():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--world', default='one_obstacle', help='shipped world name or path')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--timesteps', type=int, default=20000, help='DQN training steps')
    p.add_argument('--episodes', type=int, default=20, help='greedy evaluation episodes')
    p.add_argument('--control', choices=('hybrid', 'agent'), default='hybrid',
                   help='hybrid: DQN acts in the model zone, like MLP-ART-RL; agent: '
                        'everywhere')
    p.add_argument('--set', dest='options', action='append', default=[], metavar='NAME=VALUE',
                   help='an option of UHLMNav-v0 (docs/gym.md), e.g. visibility=off; repeatable')
    p.add_argument('--condition', default=None,
                   help='condition name in episodes.csv (default sb3_dqn, or sb3_dqn_agent with '
                        '--control agent)')
    p.add_argument('--out', default=os.path.join('runs', 'sb3_dqn'))
    return p


def env_options(pairs):
    """{name: value} from NAME=VALUE strings (values read as YAML: 1.5, true, off ...)."""
    options = {}
    for pair in pairs:
        name, sep, raw = pair.partition('=')
        if not sep or not name:
            raise SystemExit('sb3_dqn: --set needs NAME=VALUE, got %r' % pair)
        options[name.strip()] = yaml.safe_load(raw) if raw.strip() not in ('off', 'on') \
            else raw.strip()
    return options


def main(argv=None):
    args = build_parser().parse_args(argv)
    options = env_options(args.options)
    try:
        from stable_baselines3 import DQN
    except ImportError:
        print('sb3_dqn: stable_baselines3 is not installed (pip install stable-baselines3); '
              'nothing to do')
        return 0
    condition = args.condition or ('sb3_dqn' if args.control == 'hybrid' else 'sb3_dqn_agent')
    try:
        env = EpisodeLog(gym.make('UHLMNav-v0', world=args.world, control=args.control,
                                  **options))
    except ValueError as exc:        # uhlm_ros.gym.OptionError: one line naming the option
        print('sb3_dqn: %s' % exc, file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    model = DQN('MlpPolicy', env, seed=args.seed, verbose=0, learning_starts=1000,
                exploration_fraction=0.3, target_update_interval=1000)
    model.learn(total_timesteps=args.timesteps)
    learned = len(env.rows)
    env.phase = 'frozen'
    obs, _ = env.reset(seed=args.seed + REPEAT_SEED_OFFSET)
    while len(env.rows) < learned + args.episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            obs, _ = env.reset()
    path = write_episodes(os.path.join(args.out, 'episodes.csv'), env.rows, condition,
                          args.world, args.seed)
    frozen = env.rows[learned:]
    print('%s on %s, seed %d: %d training episodes in %.0f s; greedy: %d/%d reached the goal; '
          'wrote %s' % (condition, args.world, args.seed, learned, time.perf_counter() - t0,
                        sum(r['success'] for r in frozen), len(frozen), path))
    return 0


if __name__ == '__main__':
    sys.exit(main())
