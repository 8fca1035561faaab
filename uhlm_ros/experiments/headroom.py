"""Headroom of the model zone: how much could any learner gain over the rule base's own choices?

``python -m uhlm_ros.experiments.headroom --worlds u_trap,cluttered --seeds 10 --episodes 20``
runs fixed, non-learning policies for the two decisions the boundary rule base leaves to the
learner (:mod:`uhlm_ros.navigation.agent`), through the headless runner
(:func:`~uhlm_ros.experiments.headless.run_headless`), on the same worlds and seeds as the sweep:

* the side at a hit point (``hit``): ``rule`` (the rule base's own side), ``left`` (always turn
  left, obstacle on the right), ``right``, ``goal`` (turn toward the goal's bearing), ``away``
  (turn away from it);
* early steering in the band (``band``): ``rule`` (the rule's goal seeking, no early steering),
  ``keep`` (straight on whenever allowed), ``free`` (steer toward the freer front diagonal,
  i.e. round the obstacle ahead early), ``left``, ``right``;
* leaving the boundary early (``leave``, issue 9c, through the follower's opt-in
  ``leave_hook``): asked at a follow step where the goal direction is free but the leave rule
  waits: ``rule`` (never early: the rule base), ``greedy`` (leave at once), ``not_farther``
  (leave when not farther from the goal than at the hit point, the margin dropped),
  ``departed`` (leave once farther than ``loop_departure`` from the hit point), ``loose``
  (greedy, with the free test at ``LOOSE_CLEAR`` = 1.0 m instead of ``leave_clear``: more
  places to leave from). An early leave that leads back disables early leaves for the episode
  (:mod:`uhlm_ros.navigation.boundary`).

Every pair (hit, band), or triple (hit, band, leave), is a fixed policy. Per world and seed
the tool prints the mean steps per episode and mean path/straight (successes) of ``rule/rule``
(or ``rule/rule/rule``: the ``rules`` condition exactly),
of the best single fixed policy over the whole world (one choice for every seed: what a learner
that finds the world's best fixed choice could reach), and of the per-seed best (an oracle
that knows each seed's best fixed policy in advance). The gains are upper bounds for a learner
restricted to such choices after exploration is over; a learner whose choice depends on the
situation could in principle do better than any fixed policy, which this tool does not
bound (see docs/results.md).
"""
import argparse
import itertools
import json
import math
import multiprocessing
import sys

import numpy as np

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.learners.base import Learner, N_OUTPUTS
from uhlm_ros.navigation.actions import Action

HIT_CHOICES = ('rule', 'left', 'right', 'goal', 'away')
BAND_CHOICES = ('rule', 'keep', 'free', 'left', 'right')
LEAVE_CHOICES = ('rule', 'greedy', 'not_farther', 'departed', 'loose')
# 'loose': greedy with a looser free test (the goal's sector reads this far, not leave_clear)
LOOSE_CLEAR = 1.0
# feature indices: sector 7 is +30 degrees (left diagonal), 5 is -30 degrees; 13 the bearing
_LEFT_DIAG, _RIGHT_DIAG, _BEARING = 7, 5, 13


class FixedChoice(Learner):
    """A non-learning model-zone policy: a fixed rule per decision (module docstring)."""

    learns = False

    def __init__(self, hit='rule', band='rule', leave='rule'):
        if hit not in HIT_CHOICES or band not in BAND_CHOICES or leave not in LEAVE_CHOICES:
            raise ValueError('hit must be one of %s, band one of %s and leave one of %s'
                             % (HIT_CHOICES, BAND_CHOICES, LEAVE_CHOICES))
        self.hit = hit
        self.band = band
        self.leave = leave
        self._decision = None
        if leave == 'rule':
            self.leave_early = None     # no hook at all: the follower is the rule base exactly
        self.early_clear = LOOSE_CLEAR if leave == 'loose' else None

    def leave_early(self, d, pose, goal, follower):
        """The fixed leave choice at a step where the goal direction is free (module doc)."""
        if self.leave in ('greedy', 'loose'):
            return True
        if self.leave == 'not_farther':
            return math.hypot(goal[0] - pose[0], goal[1] - pose[1]) <= follower.d_hit
        hit = follower.hit_point
        return hit is not None and math.hypot(pose[0] - hit[0], pose[1] - hit[1]) > \
            follower.config.loop_departure

    def note_decision(self, kind, default):
        self._decision = (kind, Action(default))

    def predict(self, x):
        kind, default = self._decision or ('band', Action.KEEP)
        self._decision = None
        choice = self.hit if kind == 'hit' else self.band
        bearing_left = x[_BEARING] > 0.5        # feature 13: bearing mapped to [0, 1)
        if choice == 'rule':
            action = default
        elif choice in ('left', 'right'):
            action = Action.LEFT if choice == 'left' else Action.RIGHT
        elif choice == 'goal':
            action = Action.LEFT if bearing_left else Action.RIGHT
        elif choice == 'away':
            action = Action.RIGHT if bearing_left else Action.LEFT
        elif choice == 'keep':
            action = Action.KEEP
        else:                                   # 'free': toward the freer front diagonal
            action = Action.LEFT if x[_LEFT_DIAG] >= x[_RIGHT_DIAG] else Action.RIGHT
        out = np.zeros(N_OUTPUTS)
        out[int(action)] = 1.0
        return out


# The study is of the decisions the boundary rule base leaves to a learner (issue 9b/9c), so it
# names that base: the controller's default became rules: map in issue 8e.
BOUNDARY_BASE = {'rules': 'boundary'}


def policies(hits=HIT_CHOICES, bands=BAND_CHOICES, leaves=None):
    """Every fixed policy: (hit, band) pairs, or (hit, band, leave) triples with ``leaves``."""
    if leaves is None:
        return list(itertools.product(hits, bands))
    return list(itertools.product(hits, bands, leaves))


def _is_rule(p):
    return all(c == 'rule' for c in p)


def run_policy(world, seed, episodes, hit, band, leave='rule'):
    """Per-episode (success, steps, path_ratio) of one fixed policy on one world and seed."""
    cfg = RunConfig(world=world, episodes=episodes, seed=seed, learner='rules',
                    controller=dict(BOUNDARY_BASE))
    rec, _ = run_headless(cfg, learner=FixedChoice(hit, band, leave))
    return [(bool(e.success), int(e.steps), float(e.path_ratio)) for e in rec.episodes]


class _CountLeaveChances(FixedChoice):
    """The rule base exactly (its hook never leaves), counting where an early leave could be."""

    def __init__(self):
        super().__init__(leave='greedy')
        self.asked = 0

    def leave_early(self, d, pose, goal, follower):
        self.asked += 1
        return False


def leave_chances(world, seed, episodes):
    """Mean follow steps per episode at which the goal direction is free but the leave rule
    waits: the decision points of an early leave."""
    counter = _CountLeaveChances()
    cfg = RunConfig(world=world, episodes=episodes, seed=seed, learner='rules',
                    controller=dict(BOUNDARY_BASE))
    rec, _ = run_headless(cfg, learner=counter)
    return counter.asked / max(1, len(rec.episodes))


def _job(args):
    world, seed, episodes = args[:3]
    return args, run_policy(world, seed, episodes, *args[3:])


def summarise(rows):
    """(success rate, mean steps, mean path ratio over successes) of episode rows."""
    ok = [r for r in rows if r[0]]
    return (len(ok) / len(rows), float(np.mean([r[1] for r in rows])),
            float(np.mean([r[2] for r in ok])) if ok else math.nan)


def headroom(results, worlds, seeds, pols):
    """Per world: the rule, the world's best fixed policy and the per-seed oracle (dicts)."""
    out = {}
    for w in worlds:
        per = {p: [summarise(results[(w, s) + p]) for s in range(seeds)] for p in pols}
        mean_steps = {p: np.mean([v[1] for v in per[p]]) for p in pols}
        base = next(p for p in pols if _is_rule(p))
        best = min(pols, key=lambda p: (mean_steps[p], p != base))
        rule = per[base]
        oracle = []
        for s in range(seeds):
            p = min(pols, key=lambda q: (per[q][s][1], q != base))
            oracle.append((p, per[p][s]))
        out[w] = dict(
            rule=dict(success=np.mean([v[0] for v in rule]), steps=mean_steps[base],
                      path=np.nanmean([v[2] for v in rule])),
            best=dict(policy='/'.join(best), success=np.mean([v[0] for v in per[best]]),
                      steps=mean_steps[best], path=np.nanmean([v[2] for v in per[best]])),
            oracle=dict(success=np.mean([o[1][0] for o in oracle]),
                        steps=np.mean([o[1][1] for o in oracle]),
                        path=np.nanmean([o[1][2] for o in oracle]),
                        rule_is_best=sum(o[0] == base for o in oracle),
                        policies=sorted({'/'.join(o[0]) for o in oracle})),
            table={'/'.join(p): dict(steps=mean_steps[p],
                                     success=np.mean([v[0] for v in per[p]]),
                                     path=np.nanmean([v[2] for v in per[p]])) for p in pols})
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--worlds', default='one_obstacle,multi_obstacle,corridor,u_trap,cluttered,'
                   'double_u,maze')
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--episodes', type=int, default=20)
    p.add_argument('--hits', default=','.join(HIT_CHOICES))
    p.add_argument('--bands', default=','.join(BAND_CHOICES))
    p.add_argument('--leaves', default='',
                   help='leave choices (e.g. %s); empty: no leave decision (9b policies)'
                   % ','.join(LEAVE_CHOICES))
    p.add_argument('--chances', action='store_true',
                   help='also print the early-leave decision points per episode of the rules')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--out', default='', help='JSON file for the per-world figures')
    args = p.parse_args(argv)
    worlds = [w for w in args.worlds.split(',') if w]
    leaves = tuple(args.leaves.split(',')) if args.leaves else None
    for name, given, allowed in (('hits', args.hits, HIT_CHOICES),
                                 ('bands', args.bands, BAND_CHOICES),
                                 ('leaves', args.leaves, LEAVE_CHOICES)):
        bad = [c for c in given.split(',') if c and c not in allowed]
        if bad:
            p.error('--%s: unknown choice(s) %s (one of %s)' % (name, bad, ','.join(allowed)))
    pols = policies(tuple(args.hits.split(',')), tuple(args.bands.split(',')), leaves)
    base = ('rule',) * (2 if leaves is None else 3)
    if base not in pols:
        pols.insert(0, base)
    jobs = [(w, s, args.episodes) + pol for w in worlds for s in range(args.seeds)
            for pol in pols]
    results = {}
    if args.workers <= 1:
        for j in jobs:
            results[(j[0], j[1]) + j[3:]] = _job(j)[1]
    else:
        with multiprocessing.get_context('spawn').Pool(args.workers) as pool:
            for j, rows in pool.imap_unordered(_job, jobs, chunksize=4):
                results[(j[0], j[1]) + j[3:]] = rows
    out = headroom(results, worlds, args.seeds, pols)
    print('%d seeds x %d episodes, %d fixed policies (hit/band%s)'
          % (args.seeds, args.episodes, len(pols), '' if leaves is None else '/leave'))
    print('| world | rules steps | best fixed (policy) steps | per-seed oracle steps | '
          'oracle gain steps | rules path | best fixed path | oracle path | seeds where '
          'rules is best |')
    print('|---|---|---|---|---|---|---|---|---|')
    for w in worlds:
        r, b, o = out[w]['rule'], out[w]['best'], out[w]['oracle']
        print('| %s | %.1f (succ %.2f) | %.1f (%s, succ %.2f) | %.1f (succ %.2f) | %.1f | %.2f '
              '| %.2f | %.2f | %d/%d |'
              % (w, r['steps'], r['success'], b['steps'], b['policy'], b['success'],
                 o['steps'], o['success'], r['steps'] - o['steps'], r['path'], b['path'],
                 o['path'], o['rule_is_best'], args.seeds))
    if len(pols) <= 12:
        names = ['/'.join(q) for q in pols]
        print('\nEvery policy: mean steps (success) path/straight')
        print('| world | ' + ' | '.join(names) + ' |')
        print('|---|' + '---|' * len(names))
        for w in worlds:
            t = out[w]['table']
            print('| %s | ' % w + ' | '.join('%.1f (%.2f) %.2f' % (
                t[n]['steps'], t[n]['success'], t[n]['path']) for n in names) + ' |')
    if args.chances:
        print('\nEarly-leave decision points per episode (goal direction free, the rule '
              'waits), rules condition:')
        for w in worlds:
            c = [leave_chances(w, s, args.episodes) for s in range(args.seeds)]
            out[w]['leave_chances'] = float(np.mean(c))
            print('| %s | %.2f (seeds %.2f-%.2f) |' % (w, np.mean(c), min(c), max(c)))
    if args.out:
        with open(args.out, 'w') as f:
            json.dump(out, f, indent=1, default=float)
    return 0


if __name__ == '__main__':
    sys.exit(main())
