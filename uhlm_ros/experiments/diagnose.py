"""Why the literal MLP-ART-RL does not learn: ``python -m uhlm_ros.experiments.diagnose``.

Replays a learner on the tuning worlds (seeds 0..4, 20 episodes each) and prints

* how many model-zone steps take the run's single most common action (a constant action means
  the MLP's argmax never depends on the input and learning never changed it);
* for every judged step trained on a recognised cluster: the award stored with the cluster
  (which chooses EBP or EBPP in the paper's procedure) against the award of the step itself;
* the model-zone actions by action (a learner that farms an award shows it here: with the
  default critic, ``uhlm`` turns BACK in place facing a visible target, +1 per step).

``--learner`` takes any registered learner, ``--visibility`` the critic's visibility rule.

``--freeze-modes CONDITION`` asks instead what a condition's success from new starts is made of:
after ``--budget`` steps of learning (tuning seeds 100-102) it runs 20 episodes from new starts
in four modes: frozen and greedy (the sweep's frozen phase), frozen but exploring, learning but
greedy, learning and exploring (the sweep's unfrozen phase), and how the failures move: their
outcomes, how many stay confined on the spot in their second half, and how often a turn undoes
the one before (:func:`motion`).
"""
import argparse
import collections
import sys

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.experiments.registry import AWARDS
from uhlm_ros.experiments.tune import tuning_worlds

TRAINED = ('recognized', 'r-prev-created', 'r-no-award', 'r-cap')


def diagnose(learner='mlp_art_rl', seeds=range(5), episodes=20, worlds=None, critic=None,
             actions=None):
    """(modal steps, model-zone steps, Counter of (stored award, current award)); with a
    Counter ``actions`` the model-zone actions are counted into it."""
    pairs = collections.Counter()
    modal = total = 0
    for w in worlds or tuning_worlds():
        for s in seeds:
            rec, _ = run_headless(RunConfig(world=w, episodes=episodes, seed=s,
                                            learner=learner, critic=dict(critic or {})))
            acts = collections.Counter(r['action'] for r in rec.steps.values()
                                       if r['mode'] == 'model')
            if actions is not None:
                actions.update(acts)
            modal += acts.most_common(1)[0][1] if acts else 0
            total += sum(acts.values())
            for r in rec.steps.values():
                if r['branch'] in TRAINED and r['award'] in (-1, 1):
                    pairs[(r['cluster_award'], r['award'])] += 1
    return modal, total, pairs


FREEZE_MODES = ('frozen, greedy', 'frozen, exploring', 'learning, greedy',
                'learning, exploring')


def freeze_mode_records(condition, world='one_obstacle', seed=100, budget=20000, episodes=20,
                        eval_world=None):
    """{mode: RunRecorder of ``episodes`` episodes from new starts} of ``condition`` (a
    registered name or a :class:`~uhlm_ros.experiments.registry.Condition`) after ``budget``
    steps of learning in ``world`` (see the module docstring), the episodes in ``eval_world``
    (None: ``world``; another world: what a learner in charge does where it never learned);
    each mode starts from a copy of the same learned state."""
    import copy
    from uhlm_ros.experiments.cells import REPEAT_SEED_OFFSET
    from uhlm_ros.experiments.registry import CONDITIONS
    from uhlm_ros.learners.wrappers import FrozenLearner
    cond = CONDITIONS[condition] if isinstance(condition, str) else condition

    def config(n, s, where):
        return RunConfig(world=where, episodes=n, seed=s, learner=cond.learner,
                         controller=cond.controller(), critic=dict(cond.critic))
    _, learned = run_headless(config(budget, seed, world), max_steps=budget)
    out = {}
    for mode in FREEZE_MODES:
        learner = copy.deepcopy(learned)
        learner.explore = mode.endswith('exploring') and learner.explore
        acting = FrozenLearner(learner) if mode.startswith('frozen') else learner
        out[mode], _ = run_headless(config(episodes, seed + REPEAT_SEED_OFFSET,
                                           eval_world or world), learner=acting)
    return out


def goals(recs):
    """{mode: goals} of :func:`freeze_mode_records`' runs."""
    return {mode: sum(e.outcome == 'goal' for e in rec.episodes) for mode, rec in recs.items()}


def freeze_modes(condition, world='one_obstacle', seed=100, budget=20000, episodes=20,
                 eval_world=None):
    """{mode: goals in ``episodes`` episodes from new starts} (:func:`freeze_mode_records`)."""
    return goals(freeze_mode_records(condition, world, seed, budget, episodes, eval_world))


# A failed episode is *confined* when the positions of its second half lie within this
# distance (m) of their centroid: the robot circles or dithers on the spot instead of searching.
CONFINED_RADIUS = 1.0
_OPPOSITE = {1: 2, 2: 1}        # LEFT and RIGHT (navigation.actions)


def motion(rec):
    """One dict per finished episode of a run: ``outcome``; ``radius``, the largest distance
    of the positions of the episode's second half from their centroid (m); ``reversals``, the
    fraction of consecutive model-chosen turns that undo the one before (LEFT after RIGHT or
    RIGHT after LEFT); ``contacts``, the episode's steps with a contact (the sim's
    ``collisions``: a move stopped at an obstacle); ``punished``, the fraction of the second
    half's judged steps awarded below 0; ``steps``."""
    import math
    out = []
    for e in rec.episodes:
        rows = rec.episode_rows(e.episode)
        half = [(r['x'], r['y']) for r in rows[len(rows) // 2:]
                if r['x'] != '' and math.isfinite(r['x']) and math.isfinite(r['y'])]
        if half:
            cx = sum(x for x, _ in half) / len(half)
            cy = sum(y for _, y in half) / len(half)
            radius = max(math.hypot(x - cx, y - cy) for x, y in half)
        else:
            radius = math.nan
        turns = [r['action'] for r in rows if r['action'] in _OPPOSITE]
        pairs = list(zip(turns, turns[1:]))
        undo = sum(1 for a, b in pairs if _OPPOSITE[a] == b)
        awards = [r['award'] for r in rows[len(rows) // 2:] if r['award'] != '']
        out.append(dict(outcome=e.outcome, radius=radius, steps=e.steps,
                        reversals=undo / len(pairs) if pairs else 0.0,
                        contacts=e.collisions,
                        punished=sum(1 for a in awards if a < 0) / len(awards) if awards
                        else 0.0))
    return out


def motion_summary(episodes):
    """{goals, timeouts, collisions, confined, radius, contacts, punished, reversals} over
    :func:`motion`'s episodes: the counts of outcomes; ``confined``, how many failed episodes
    stayed within :data:`CONFINED_RADIUS` in their second half; ``radius`` and ``contacts``,
    the medians of that radius and of the contact steps over the failed episodes (NaN: none
    failed); ``punished``, the mean punished fraction of a failure's second half (NaN: none
    failed); ``reversals``, the mean reversal fraction over all episodes."""
    import statistics
    failed = [m for m in episodes if m['outcome'] != 'goal']
    radii = [m['radius'] for m in failed if m['radius'] == m['radius']]
    return dict(goals=sum(m['outcome'] == 'goal' for m in episodes),
                timeouts=sum(m['outcome'] == 'timeout' for m in episodes),
                collisions=sum(m['outcome'] == 'collision' for m in episodes),
                confined=sum(1 for r in radii if r < CONFINED_RADIUS),
                radius=statistics.median(radii) if radii else float('nan'),
                contacts=(statistics.median(m['contacts'] for m in failed) if failed
                          else float('nan')),
                punished=(sum(m['punished'] for m in failed) / len(failed) if failed
                          else float('nan')),
                reversals=(sum(m['reversals'] for m in episodes) / len(episodes)
                           if episodes else 0.0))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--learner', default='mlp_art_rl')
    p.add_argument('--visibility', default='tiebreak', choices=('tiebreak', 'or', 'off'))
    p.add_argument('--freeze-modes', metavar='CONDITION', default=None,
                   help='success from new starts frozen or learning, greedy or exploring')
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--eval-world', default=None,
                   help='--freeze-modes: the episodes from new starts in this world (default: '
                   '--world, where the condition learned)')
    p.add_argument('--budget', type=int, default=20000)
    p.add_argument('--award', choices=tuple(AWARDS), default='paper',
                   help='--freeze-modes: aligned adds the aligned award to the condition\'s '
                   'critic (registry.AWARDS); paper keeps the condition\'s own')
    args = p.parse_args(argv)
    if args.freeze_modes:
        total = dict.fromkeys(FREEZE_MODES, 0)
        moves = {m: [] for m in FREEZE_MODES}
        import dataclasses
        from uhlm_ros.experiments.registry import CONDITIONS
        cond = CONDITIONS[args.freeze_modes]       # AWARDS['paper'] adds nothing
        cond = dataclasses.replace(cond, critic=dict(cond.critic, **AWARDS[args.award]))
        award = 'its own award' if args.award == 'paper' else 'the %s award' % args.award
        where = ('%s, learned on %s' % (args.eval_world, args.world) if args.eval_world
                 else args.world)
        for seed in (100, 101, 102):
            recs = freeze_mode_records(cond, args.world, seed, args.budget,
                                       eval_world=args.eval_world)
            modes = goals(recs)
            print('%s (%s) on %s, seed %d, after %d steps: %s' % (
                args.freeze_modes, award, where, seed, args.budget,
                ', '.join('%s %d/20' % kv for kv in modes.items())), flush=True)
            total = {k: total[k] + modes[k] for k in FREEZE_MODES}
            for m, rec in recs.items():
                moves[m] += motion(rec)
        print('all three seeds: %s' % ', '.join('%s %d/60' % kv for kv in total.items()))
        print('| mode | goals | failed and confined (second half within %.1f m) | median '
              'radius of a failure (m) | median contact steps of a failure | punished steps '
              'in a failure\'s second half | turn reversals |' % CONFINED_RADIUS)
        print('|---|---|---|---|---|---|---|')
        for m in FREEZE_MODES:
            s = motion_summary(moves[m])
            n = len(moves[m])
            print('| %s | %d/%d | %d/%d | %.2f | %.0f | %.2f | %.2f |' % (
                m, s['goals'], n, s['confined'], n - s['goals'], s['radius'], s['contacts'],
                s['punished'], s['reversals']))
        return 0
    actions = collections.Counter()
    modal, total, pairs = diagnose(args.learner, critic={'visibility': args.visibility},
                                   actions=actions)
    print('%s on %s, seeds 0-4 x 20 episodes, visibility %s'
          % (args.learner, ', '.join(tuning_worlds()), args.visibility))
    print("model-zone steps taking the run's most common action: %d / %d" % (modal, total))
    names = ('KEEP', 'LEFT', 'RIGHT', 'BACK')
    counts = ['%s %d' % (names[a], n) for a, n in sorted(actions.items()) if a >= 0]
    print('model-zone actions: ' + ', '.join(counts))
    for (stored, current), n in sorted(pairs.items(), reverse=True):
        print('trained steps with stored award %+d, current award %+d: %d  (%s)'
              % (stored, current, n, 'EBP' if stored > 0 else 'EBPP'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
