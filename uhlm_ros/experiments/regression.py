"""Episode digests of a fixed set of cells: does a change leave behaviour exactly as it was?

A *cell* is one short run (a world, a learner, a seed, parameter overrides): a few learning
episodes, then (``frozen``) episodes from new start positions with the learned state frozen.
Its *digest* is one SHA-1 per episode over every step's mode, action, award, cluster count and
pose (rounded to 1e-6 m / rad), plus the outcome: a changed step anywhere changes it.

The cells cover every rule base, every kept learner, the map memory, the paper-literal model,
a Gymnasium episode and (with ``--graph``) a run of the whole ROS 2 graph.

    python -m uhlm_ros.experiments.regression record [--file F] [--graph]
    python -m uhlm_ros.experiments.regression compare [--file F] [--graph] [--cells a,b]

``compare`` prints one line per changed episode, naming its cell, and exits 1 when any changed.
Digests depend on floating-point rounding, which differs between CPUs (BLAS kernels): compare
on the machine that recorded them. ``make test`` checks outcomes with tolerances instead.
"""
import argparse
from dataclasses import dataclass, field
import hashlib
import json
import os
import subprocess
import sys
import tempfile

DEFAULT_FILE = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), 'test', 'regression', 'digests.json')
REPEAT_SEED_OFFSET = 10000
PLACE = dict(decisions='hit', rule_prior=0.3, try_alternatives=1, value_init='first',
             gamma=0.999, replay=False, exploration=0.0, iterations=5, returns='episode',
             trial_when='bad', bad_value=0.0, credit_margin=40.0, goal_weight=3.0,
             situation='place', vigilance=0.15, baseline='other_side', memory_choice=True,
             trials_per_episode=0)
MAZE_CRITIC = {'visibility': 'off', 'step_cost': 1.0, 'goal_award': 240.0}
MEMORY = {'map.memory': True}
NO_MEMORY = {'map.memory': False}


@dataclass(frozen=True)
class Cell:
    """One regression run (ROS parameter names, as a condition of the sweep)."""

    name: str
    world: str
    learner: str
    seed: int = 0
    controller: dict = field(default_factory=dict)
    critic: dict = field(default_factory=dict)
    episodes: int = 3
    frozen: int = 1
    kind: str = 'headless'         # headless, gym or graph


def _cells():
    maze = MAZE_CRITIC
    simple, boundary, mapped = {'rules': 'simple'}, {'rules': 'boundary'}, {'rules': 'map'}
    bare = dict(mapped, **NO_MEMORY)     # the map without its (default) memory
    return (
        # the paper-literal model and its comparisons (simple rules)
        Cell('paper_mlp_art_rl_1', 'one_obstacle', 'mlp_art_rl', 0, dict(simple, iterations=1)),
        Cell('paper_mlp_art_rl_5', 'multi_obstacle', 'mlp_art_rl', 1,
             dict(simple, iterations=5)),
        Cell('paper_mlp_1', 'one_obstacle', 'mlp', 2, dict(simple, iterations=1)),
        Cell('paper_mlp_50', 'multi_obstacle', 'mlp', 0, dict(simple, iterations=50)),
        Cell('paper_mlp_rl', 'one_obstacle', 'mlp_rl', 1, dict(simple, iterations=1)),
        Cell('paper_rules', 'u_trap', 'rules', 0, dict(simple)),
        Cell('paper_random', 'cluttered', 'random', 3, dict(simple)),
        Cell('paper_qlearning', 'one_obstacle', 'qlearning', 0, dict(simple, semi_mdp=False)),
        # rule bases and Bug2
        Cell('rules_boundary_u_trap', 'u_trap', 'rules', 1, dict(boundary)),
        Cell('rules_boundary_maze', 'maze', 'rules', 0, dict(boundary)),
        Cell('rules_map_maze', 'maze', 'rules', 0, dict(bare)),
        Cell('rules_map_double_u', 'double_u', 'rules', 2, dict(bare)),
        Cell('rules_map_corridor', 'corridor', 'rules', 1, dict(bare)),
        Cell('bug2_u_trap', 'u_trap', 'rules', 0, {'rules': 'bug2'}),
        Cell('bug2_cluttered', 'cluttered', 'rules', 1, {'rules': 'bug2'}),
        # the learners on the current rule base, the anchors, the map memory
        Cell('uhlm_memory_maze', 'maze', 'uhlm', 0, dict(PLACE, **MEMORY, **mapped),
             maze),
        Cell('uhlm_memory_u_trap', 'u_trap', 'uhlm', 1, dict(PLACE, **MEMORY, **mapped),
             maze),
        Cell('uhlm_map_maze', 'maze', 'uhlm', 0, dict(PLACE, **bare), maze),
        Cell('uhlm_place_boundary', 'double_u', 'uhlm', 3, dict(PLACE, **boundary), maze),
        Cell('uhlm_default', 'one_obstacle', 'uhlm', 0, dict(mapped)),
        Cell('uhlm_default_boundary', 'multi_obstacle', 'uhlm', 1, dict(boundary)),
        Cell('rnn_rl_default', 'one_obstacle', 'rnn_rl', 0, {}),
        Cell('rnn_rl_boundary', 'cluttered', 'rnn_rl', 2, dict(boundary)),
        Cell('rnn_rl_memory', 'maze', 'rnn_rl', 1, dict(mapped, **MEMORY), maze),
        Cell('qlearning_map', 'maze', 'qlearning', 0, dict(bare), maze),
        Cell('td_falcon_map', 'maze', 'td_falcon', 0,
             dict(bare, reward_scale=240.0, discount=0.99), maze),
        Cell('td_falcon_boundary', 'u_trap', 'td_falcon', 1, dict(boundary)),
        Cell('random_map', 'double_u', 'random', 0, dict(bare)),
        # the Gymnasium environment: the hybrid with a learner, and the agent in charge
        Cell('gym_hybrid_qlearning', 'one_obstacle', 'qlearning', 0, dict(mapped), episodes=2,
             frozen=0, kind='gym'),
        Cell('gym_agent_random', 'one_obstacle', 'random', 1, {}, episodes=2, frozen=0,
             kind='gym'),
        # the whole graph (lockstep), the default learner on the default world
        Cell('graph_default', 'one_obstacle', 'rnn_rl', 0, {}, episodes=2, frozen=0,
             kind='graph'),
    )


CELLS = _cells()


def _r(value):
    try:
        return '%.6f' % float(value)
    except (TypeError, ValueError):
        return str(value)


def digest_rows(rows, outcome):
    """SHA-1 of one episode: each step's mode, action, award, clusters and pose, the outcome."""
    h = hashlib.sha1(str(outcome).encode())
    for r in rows:
        h.update(('|%s,%s,%s,%s,%s,%s,%s' % (
            r['mode'], r['action'], _r(r['award']) if r['award'] != '' else '',
            r['clusters'], _r(r['x']), _r(r['y']), _r(r['yaw']))).encode())
    return h.hexdigest()[:16]


def _recorder_digests(recorder):
    return [digest_rows(recorder.episode_rows(e.episode), e.outcome)
            for e in recorder.episodes]


def run_headless_cell(cell):
    """[(phase, digest)] of a headless cell: learning, then frozen from new starts."""
    from uhlm_ros.experiments.headless import run_headless, RunConfig
    run = RunConfig(world=cell.world, episodes=cell.episodes, seed=cell.seed,
                    learner=cell.learner, controller=dict(cell.controller),
                    critic=dict(cell.critic))
    rec, learner = run_headless(run)
    out = [('learn', d) for d in _recorder_digests(rec)]
    if cell.frozen:
        new = RunConfig(world=cell.world, episodes=cell.frozen,
                        seed=cell.seed + REPEAT_SEED_OFFSET, learner=cell.learner,
                        controller=dict(cell.controller), critic=dict(cell.critic))
        frozen, _ = run_headless(new, learner=learner, memory=rec.memory, freeze=True)
        out += [('frozen', d) for d in _recorder_digests(frozen)]
    return out


def run_gym_cell(cell):
    """Digests of a Gymnasium cell: ``gym_hybrid_*`` runs the learner through the adapter on
    control='hybrid'; ``gym_agent_*`` draws seeded random actions on control='agent'."""
    import gymnasium
    import numpy as np
    import uhlm_ros.gym  # noqa: F401  (registers UHLMNav-v0)
    from uhlm_ros.gym.adapter import build_learner, run_learner
    hybrid = 'hybrid' in cell.name
    opts = dict(world=cell.world, control='hybrid' if hybrid else 'agent', **cell.controller)
    env = gymnasium.make('UHLMNav-v0', **opts)
    out = []
    try:
        if hybrid:
            learner = build_learner(cell.learner, seed=cell.seed, **cell.controller)
            rows, _ = run_learner(env, learner, cell.episodes, seed=cell.seed)
            for row in rows:
                h = hashlib.sha1(json.dumps(
                    {k: _r(v) for k, v in sorted(row.items()) if k != 'wall_time'}).encode())
                out.append(('learn', h.hexdigest()[:16]))
            return out
        rng = np.random.default_rng(cell.seed)
        for e in range(cell.episodes):
            obs, info = env.reset(seed=cell.seed) if e == 0 else env.reset()
            h = hashlib.sha1()
            done = False
            while not done:
                obs, reward, term, trunc, info = env.step(int(rng.integers(4)))
                h.update((','.join(_r(v) for v in np.asarray(obs).ravel()) + _r(reward)).encode())
                done = term or trunc
            h.update(str(info.get('outcome')).encode())
            out.append(('learn', h.hexdigest()[:16]))
    finally:
        env.close()
    return out


def run_graph_cell(cell):
    """Digests of a uhlm-graph run (lockstep; the installed package's nodes)."""
    import csv
    exe = os.path.join(os.path.dirname(sys.executable), 'uhlm-graph')
    with tempfile.TemporaryDirectory() as tmp:
        out_dir = os.path.join(tmp, 'run')
        cmd = [exe, '--world', cell.world, '--episodes', str(cell.episodes), '--seed',
               str(cell.seed), '--learner', cell.learner, '--out', out_dir]
        for k, v in cell.controller.items():
            cmd += ['--set', 'controller_node.%s=%s' % (k, v)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=600)
        with open(os.path.join(out_dir, 'steps.csv')) as f:
            steps = list(csv.DictReader(f))
        with open(os.path.join(out_dir, 'episodes.csv')) as f:
            episodes = list(csv.DictReader(f))
    out = []
    for e in episodes:
        rows = [r for r in steps if r['episode'] == e['episode']]
        rows.sort(key=lambda r: float(r['time']))
        out.append(('learn', digest_rows(rows, e['outcome'])))
    return out


def run_cell(cell):
    return {'headless': run_headless_cell, 'gym': run_gym_cell,
            'graph': run_graph_cell}[cell.kind](cell)


def compute(cells):
    """{cell name: [[phase, digest], ...]} of ``cells``."""
    return {c.name: [list(p) for p in run_cell(c)] for c in cells}


def compare(stored, now):
    """Lines naming each changed episode with its cell (empty: nothing changed)."""
    lines = []
    for name in sorted(set(stored) | set(now)):
        if name not in now:
            continue               # not computed this time (--cells, no --graph)
        if name not in stored:
            lines.append('%s: not recorded' % name)
            continue
        old, new = stored[name], now[name]
        for i in range(max(len(old), len(new))):
            a = tuple(old[i]) if i < len(old) else None
            b = tuple(new[i]) if i < len(new) else None
            if a != b:
                phase = (b or a)[0]
                lines.append('%s: episode %d (%s) changed: %s -> %s'
                             % (name, i + 1, phase, a[1] if a else 'absent',
                                b[1] if b else 'absent'))
    return lines


def select(names=None, graph=False):
    cells = [c for c in CELLS if graph or c.kind != 'graph']
    if names:
        known = {c.name for c in CELLS}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ValueError('unknown cell(s) %s; known: %s'
                             % (', '.join(unknown), ', '.join(sorted(known))))
        cells = [c for c in CELLS if c.name in names]
    return cells


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m uhlm_ros.experiments.regression',
                                description=__doc__.split('\n')[0])
    p.add_argument('action', choices=('record', 'compare'))
    p.add_argument('--file', default=DEFAULT_FILE)
    p.add_argument('--graph', action='store_true', help='also run the graph cell')
    p.add_argument('--cells', default='', help='comma-separated cell names (default: all)')
    args = p.parse_args(argv)
    try:
        cells = select([c for c in args.cells.split(',') if c], args.graph)
    except ValueError as exc:
        print('regression: %s' % exc, file=sys.stderr)
        return 2
    now = compute(cells)
    if args.action == 'record':
        stored = {}
        if os.path.isfile(args.file):
            with open(args.file) as f:
                stored = json.load(f)['cells']
        stored.update(now)
        os.makedirs(os.path.dirname(args.file), exist_ok=True)
        with open(args.file, 'w') as f:
            json.dump({'cells': stored}, f, indent=1, sort_keys=True)
            f.write('\n')
        print('recorded %d cells, %d episodes in %s'
              % (len(now), sum(len(v) for v in now.values()), args.file))
        return 0
    with open(args.file) as f:
        stored = json.load(f)['cells']
    lines = compare(stored, now)
    for line in lines:
        print(line)
    print('%d cells, %d episodes compared: %d changed'
          % (len(now), sum(len(v) for v in now.values()), len(lines)))
    return 1 if lines else 0


if __name__ == '__main__':
    sys.exit(main())
