"""Tuning on tuning material only, with seeds the sweeps never use, at an equal budget.

``python -m uhlm_ros.experiments.tune --grid learners|place [--out FILE]`` scores every
candidate of a grid (a learner with controller and critic overrides) by its mean success, then
its steps per episode, over tuning seeds x episodes on tuning worlds. Every learner of a grid
gets the same number of candidates (``BUDGET``): its base plus one-parameter changes.

* ``learners``: ``uhlm``, ``rnn_rl`` and the anchors ``td_falcon`` and ``qlearning`` on the
  tuning shipped worlds, the critic without the visibility tie-break. It chose ``rnn_rl``'s
  default ``gamma`` 0.7 (docs/tuning_learners.json).
* ``place``: ``uhlm`` (the side at a hit point, place situations), ``qlearning`` and
  ``td_falcon`` on the maze critic with the boundary rule base, on the shipped tuning worlds,
  the mazes of ``test/worlds`` and generated tuning mazes (``--maze-dir``). It chose the
  parameters of the learning study (:data:`~.registry.UHLM_PLACE`,
  :data:`~.registry.TD_FALCON_PLACE`; qlearning its defaults; docs/tuning_place.json).

* ``in_charge``: the sample-efficiency study's setting (a), the learner in charge of every
  step (``rules: none``): ``uhlm`` with the goal-seeking prior and Stable-Baselines3 DQN and
  PPO, the same number of candidates each, scored by the success of their last 20 learning episodes
  after an equal budget of environment steps (``IN_CHARGE_BUDGET``) on ``one_obstacle``'s
  tuning seeds 100-101. It chose :data:`~.registry.UHLM_PRIOR` and
  :data:`~.registry.DQN_TUNED` and :data:`~.registry.PPO_TUNED` (docs/tuning_in_charge.json).
  DQN and PPO need the ``[sb3]`` extra.

Held-out worlds (:data:`~.registry.HELD_OUT_WORLDS`, and the held-out files of test/worlds,
:data:`~.registry.HELD_OUT_FILES`) are refused, so nothing tuned here has seen them; the
sweeps evaluate on seeds 0..9, disjoint from the tuning seeds.
"""
import argparse
import json
import multiprocessing
import os
import sys

from sim_node.world import list_worlds
from uhlm_ros.experiments.headless import build_learner, run_headless, RunConfig
from uhlm_ros.experiments.registry import (ALL_SHIPPED, AWARDS, Condition, DQN_REPLAY,
                                           DQN_TUNED, GYM_LEARNERS, HELD_OUT_FILES,
                                           HELD_OUT_WORLDS, MAZE_CRITIC, TD_FALCON_PLACE,
                                           UHLM_PLACE, UHLM_PRIOR)
from uhlm_ros.progress import progress

TUNING_SEEDS = tuple(range(100, 105))


def _held_out_file(world):
    """True for a world file that is a held-out world under another path or name, or a held-out
    file of test/worlds (HELD_OUT_FILES)."""
    if world in list_worlds():
        return False
    try:
        from sim_node.world import load_world
        return load_world(world).name in HELD_OUT_WORLDS + HELD_OUT_FILES
    except ValueError:
        return False


def tuning_worlds():
    # The studies' worlds, not every shipped one: a world shipped for another purpose (doorway,
    # whose door opens at episode 5; traffic, whose obstacles move) joins the tuning only by
    # being added to ALL_SHIPPED.
    return tuple(w for w in ALL_SHIPPED if w not in HELD_OUT_WORLDS)


BUDGET = 8
_CANDIDATES = {
    'uhlm': ({}, {'iterations': 5}, {'vigilance': 0.6}, {'adaptive_vigilance': True},
             {'situation': 'hidden'}, {'gamma': 0.7}, {'exploration': 0.1},
             {'train_hidden': False}),
    'rnn_rl': ({}, {'iterations': 5}, {'bptt': 1}, {'bptt': 5}, {'vigilance': 0.6},
               {'gamma': 0.7}, {'rate': 2.0, 'k': 0.2, 'jitter': 2.0}, {'exploration': 0.1}),
    'td_falcon': ({}, {'rho_state': 0.95}, {'rho_state': 0.97}, {'rho_state': 0.99},
                  {'rho_state': 0.97, 'discount': 0.5}, {'rho_state': 0.97, 'exploration': 0.2},
                  {'rho_state': 0.97, 'td_rate': 0.8},
                  {'rho_state': 0.97, 'exploration_decay': 0.95}),
    'qlearning': ({}, {'alpha': 0.5}, {'gamma': 0.7}, {'gamma': 0.97}, {'exploration': 0.05},
                  {'exploration': 0.2}, {'bearing_bins': 12}, {'semi_mdp': False}),
}
assert all(len(c) == BUDGET for c in _CANDIDATES.values())
LEARNER_GRID = [(name, dict(c), {'visibility': 'off'}) for name, cands in _CANDIDATES.items()
                for c in cands]

# The place grid. uhlm starts from its place settings without the memory choice and with one
# trial per episode; td_falcon from its published parameters with the maze reward scale;
# qlearning from its defaults. The tuning material: the shipped tuning worlds, the mazes of
# test/worlds and generated tuning mazes seeds 0-19 (``--maze-dir``: the folder ``python -m
# uhlm_ros.experiments.mazes --seeds 0-19 --out DIR`` wrote; the subset below).
PLACE_MODEL = dict(UHLM_PLACE, memory_choice=False, trials_per_episode=1)
FALCON_MAZE = {'reward_scale': TD_FALCON_PLACE['reward_scale']}
_MAZE_NAMES = ('narrows', 'spiral', 'rooms', 'zigzag', 'serpentine')
_MEM = {'memory_choice': True}
_PLACE_CANDIDATES = {
    'uhlm': ({}, dict(_MEM), {'vigilance': 0.1}, {'vigilance': 0.25}, {'baseline': 'value'},
             dict(_MEM, vigilance=0.25), dict(_MEM, trials_per_episode=0),
             dict(_MEM, direction_weight=0.25)),
    'qlearning': ({}, {'exploration': 0.0}, {'gamma': 0.999},
                  {'exploration': 0.0, 'gamma': 0.999},
                  {'exploration': 0.0, 'gamma': 0.999, 'alpha': 0.5},
                  {'exploration': 0.02, 'gamma': 0.99}, {'gamma': 0.999, 'bearing_bins': 12},
                  {'gamma': 0.99}),
    'td_falcon': ({}, {'discount': 0.9}, {'discount': 0.99}, {'discount': 0.99, 'rho_state': 0.97},
                  {'discount': 0.99, 'exploration': 0.05}, {'discount': 0.99, 'exploration': 0.0},
                  {'discount': 0.99, 'rho_state': 0.97, 'exploration_decay': 0.95},
                  {'discount': 0.99, 'reward_scale': 480.0}),
}
assert all(len(c) == BUDGET for c in _PLACE_CANDIDATES.values())
_PLACE_BASE = {'uhlm': PLACE_MODEL, 'qlearning': {}, 'td_falcon': FALCON_MAZE}
PLACE_GRID = [(name, dict(_PLACE_BASE[name], rules='boundary', **c), dict(MAZE_CRITIC))
              for name, cands in _PLACE_CANDIDATES.items() for c in cands]


# Machine time (a shared machine at load 7-13): of that material, the worlds where the rule
# base misses the goal (the generated tuning mazes where `rules` with the boundary base scored
# below 1.00 in 10 episodes of seed 100, and the test/worlds mazes), where a side is worth
# learning, plus the shipped tuning worlds, where a learner can only lose; 2 seeds.
PLACE_GEN_SEEDS = (1, 2, 5, 6, 7, 9, 10, 11, 12, 14, 15, 19)
PLACE_TEST_WORLDS = _MAZE_NAMES
PLACE_SEEDS = TUNING_SEEDS[:2]


# The in-charge grid: every candidate learns for IN_CHARGE_BUDGET environment steps with no
# rule base. uhlm's candidates are the probes its prior was chosen from (the goal-seeking rule
# as a prior of the actor, the exploration schedule; the last one, the learning study's credit
# machinery); DQN's vary Stable-Baselines3's defaults one axis or two at a time, the replay
# ratio (gradient steps per environment step) first, as Kielak (2020) does for a sample-
# efficient DQN; PPO's vary the rollout length first (more, shorter rollouts are more updates
# per step), then the entropy bonus, the step size, the discount and the width.
IN_CHARGE_BUDGET = 20000
IN_CHARGE_WORLDS = ('one_obstacle',)
IN_CHARGE_SEEDS = TUNING_SEEDS[:2]
_RP = {'rule_prior': 0.3}
_TF1 = {'train_freq': 1}
_IN_CHARGE_CANDIDATES = {
    'uhlm': ({'rule_prior': 0.1}, dict(_RP), {'rule_prior': 1.0}, dict(_RP, max_clusters=400),
             dict(_RP, vigilance=0.6), dict(_RP, exploration_decay=0.97),
             dict(_RP, exploration_decay=0.99),
             dict(_RP, exploration_decay=0.97, exploration_min=0.05), dict(UHLM_PRIOR),
             dict(UHLM_PRIOR, returns='episode', trial_when='bad', credit_margin=40.0)),
    'sb3_dqn': ({}, dict(DQN_REPLAY), dict(_TF1, gradient_steps=2), {'learning_rate': 3e-4},
                dict(_TF1, learning_rate=3e-4), dict(DQN_TUNED),
                {'exploration_fraction': 0.1, 'exploration_final_eps': 0.1},
                dict(_TF1, target_update_interval=100), dict(_TF1, gamma=0.95),
                dict(_TF1, hidden=128)),
    'sb3_ppo': ({}, {'n_steps': 128}, {'n_steps': 256}, {'n_steps': 2048}, {'ent_coef': 0.0},
                {'ent_coef': 0.05}, {'learning_rate': 1e-3}, {'gamma': 0.95},
                {'n_steps': 256, 'n_epochs': 4}, {'hidden': 128}),
}
IN_CHARGE_GRID = [(name, dict(c), {}) for name, cands in _IN_CHARGE_CANDIDATES.items()
                  for c in cands]


def in_charge_detail(learner, params, worlds=IN_CHARGE_WORLDS, seeds=IN_CHARGE_SEEDS,
                     budget=IN_CHARGE_BUDGET, critic=None):
    """{success, steps, per_world}: the mean success of the last 20 learning episodes after
    ``budget`` environment steps in charge (``rules: none``), and the mean steps to a 20-episode
    window at 90 % (the budget for a run that never got there), over worlds x seeds; ``critic``:
    the critic's overrides (None: the paper's award)."""
    from uhlm_ros.experiments.efficiency import run_metrics
    bad = [w for w in worlds if w in HELD_OUT_WORLDS or _held_out_file(w)]
    if bad:
        raise ValueError('refusing to tune on held-out world(s): %s' % ', '.join(bad))
    cond = Condition('candidate', 'sample_efficiency', learner, 'none', 'a tuning candidate',
                     dict(params), dict(critic or {}))
    finals, reach, per_world = [], [], {}
    for w in worlds:
        here = []
        for s in seeds:
            if learner in GYM_LEARNERS:
                from uhlm_ros.experiments import deep_rl
                phases = deep_rl.run_phases(cond, w, s, budget, 0, (), 0)
            else:
                cfg = RunConfig(world=w, episodes=budget, seed=s, learner=learner,
                                controller=cond.controller(), critic=dict(cond.critic))
                rec, _ = run_headless(cfg, max_steps=budget)
                phases = {'learn': {'episodes': [dict(success=e.success, steps=e.steps)
                                                 for e in rec.episodes]}}
            m = run_metrics(dict(phases=phases), budget)
            here.append(m['success_final'])
            reach.append(budget if m['steps_to_90'] is None else m['steps_to_90'])
        finals += here
        per_world[os.path.splitext(os.path.basename(w))[0]] = sum(here) / len(here)
    return dict(success=sum(finals) / len(finals), steps=sum(reach) / len(reach),
                per_world=per_world)


def place_worlds(maze_dir, gen_seeds=PLACE_GEN_SEEDS, test_worlds=PLACE_TEST_WORLDS):
    """The place grid's tuning worlds: shipped tuning worlds, test/worlds mazes, generated
    tuning mazes (seeds 0-19 are the tuning set; ``gen_seeds`` of them)."""
    from uhlm_ros.experiments.mazes import TUNING_SEEDS as GEN_SEEDS
    assert set(gen_seeds) <= set(GEN_SEEDS)
    gen = tuple(os.path.join(maze_dir, 'maze_gen_%d.yaml' % k) for k in gen_seeds)
    missing = [g for g in gen if not os.path.isfile(g)]
    if missing:
        raise SystemExit('missing generated tuning mazes (run python -m '
                         'uhlm_ros.experiments.mazes --seeds 0-19 --out %s): %s'
                         % (maze_dir, ', '.join(missing[:3])))
    return tuning_worlds() + tuple('test/worlds/%s.yaml' % n for n in test_worlds) + gen


def score(learner, controller, worlds, seeds=TUNING_SEEDS, episodes=20, critic=None):
    """Mean success over worlds x seeds x episodes (learning carried within a seed)."""
    return score_detail(learner, controller, worlds, seeds, episodes, critic)['success']


def score_detail(learner, controller, worlds, seeds=TUNING_SEEDS, episodes=20, critic=None):
    """{success, steps, path_ratio}: mean success and steps per episode over worlds x seeds x
    episodes and the mean path/straight of the successes (learning carried within a seed)."""
    bad = [w for w in worlds if w in HELD_OUT_WORLDS or _held_out_file(w)]
    if bad:
        raise ValueError('refusing to tune on held-out world(s): %s' % ', '.join(bad))
    ok = n = steps = 0
    paths = []
    per_world = {}
    for w in worlds:
        w_ok = w_n = 0
        for s in seeds:
            cfg = RunConfig(world=w, episodes=episodes, seed=s, learner=learner,
                            controller=dict(controller), critic=dict(critic or {}))
            lr = build_learner(cfg)
            rec, _ = run_headless(cfg, learner=lr)    # it ends each episode for the learner
            ok += sum(e.success for e in rec.episodes)
            steps += sum(e.steps for e in rec.episodes)
            paths += [e.path_ratio for e in rec.episodes if e.success]
            n += len(rec.episodes)
            w_ok += sum(e.success for e in rec.episodes)
            w_n += len(rec.episodes)
        per_world[os.path.splitext(os.path.basename(w))[0]] = w_ok / w_n
    return dict(success=ok / n, steps=steps / n,
                path_ratio=sum(paths) / len(paths) if paths else float('nan'),
                per_world=per_world)


def _job(args):
    learner, controller, critic, worlds = args[:4]
    seeds = args[4] if len(args) > 4 else TUNING_SEEDS
    if len(args) > 5 and args[5]:           # in charge, on a budget of environment steps
        detail = in_charge_detail(learner, controller, worlds, seeds, args[5], critic)
    else:
        detail = score_detail(learner, controller, worlds, seeds, critic=critic)
    return dict(learner=learner, controller=controller, critic=critic, **detail)


def rank_key(result):
    """Candidates rank by success, then by fewer steps per episode (on the tuning worlds every
    candidate may succeed)."""
    return (-result['success'], result.get('steps', 0.0))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--out', default='results/tuning.json')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--grid', choices=('learners', 'place', 'in_charge'), default='learners')
    p.add_argument('--maze-dir', default='results/tuning-mazes',
                   help='--grid place: the folder of the generated tuning mazes seeds 0-19')
    p.add_argument('--award', choices=tuple(AWARDS), default='paper',
                   help='--grid in_charge: the award every candidate learns from (the '
                   'paper\'s, or aligned: the paper\'s with -1 for a contact or no move and '
                   '+10 at the goal; registry.AWARDS)')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = p.parse_args(argv)
    grid = {'learners': LEARNER_GRID, 'place': PLACE_GRID, 'in_charge': IN_CHARGE_GRID}[args.grid]
    if os.path.dirname(args.out):
        os.makedirs(os.path.dirname(args.out), exist_ok=True)
    budget = 0
    if args.grid == 'place':
        worlds, seeds = place_worlds(args.maze_dir), PLACE_SEEDS
    elif args.grid == 'in_charge':
        worlds, seeds, budget = IN_CHARGE_WORLDS, IN_CHARGE_SEEDS, IN_CHARGE_BUDGET
        from uhlm_ros.experiments import deep_rl
        if not deep_rl.available():
            grid = [g for g in grid if g[0] not in GYM_LEARNERS]
            print('DQN and PPO candidates skipped: %s' % deep_rl.INSTALL_HINT, file=sys.stderr)
        grid = [(lr, c, dict(cr, **AWARDS[args.award])) for lr, c, cr in grid]
    else:
        worlds, seeds = tuning_worlds(), TUNING_SEEDS
    results = []
    with multiprocessing.get_context('spawn').Pool(args.workers) as pool, \
            progress(len(grid), desc='candidates', unit='cand',
                     disable=args.no_progress) as bar:
        for r in pool.imap(_job, [(lr, c, cr, worlds, seeds, budget) for lr, c, cr in grid]):
            results.append(r)
            bar.set_postfix_str('%s %.3f' % (r['learner'], r['success']), refresh=False)
            bar.update(1)
            # every result is kept as it comes (an interrupted run keeps what it computed)
            with open(args.out, 'w') as f:
                json.dump(dict(worlds=worlds, seeds=seeds, budget=budget, results=results), f,
                          indent=1)
    for r in sorted(results, key=rank_key):
        print('%.3f  %6.1f steps  %-12s %s %s' % (r['success'], r['steps'], r['learner'],
                                                  r['controller'], r['critic']))
    return 0


if __name__ == '__main__':
    sys.exit(main())
