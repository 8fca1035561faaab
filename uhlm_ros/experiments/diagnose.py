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
greedy, learning and exploring (the sweep's unfrozen phase).
"""
import argparse
import collections
import sys

from uhlm_ros.experiments.headless import run_headless, RunConfig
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


def freeze_modes(condition, world='one_obstacle', seed=100, budget=20000, episodes=20):
    """{mode: goals in ``episodes`` episodes from new starts} of ``condition`` after ``budget``
    steps of learning in ``world`` (see the module docstring); each mode starts from a copy of
    the same learned state."""
    import copy
    from uhlm_ros.experiments.cells import REPEAT_SEED_OFFSET
    from uhlm_ros.experiments.registry import CONDITIONS
    from uhlm_ros.learners.wrappers import FrozenLearner
    cond = CONDITIONS[condition]

    def config(n, s):
        return RunConfig(world=world, episodes=n, seed=s, learner=cond.learner,
                         controller=cond.controller(), critic=dict(cond.critic))
    _, learned = run_headless(config(budget, seed), max_steps=budget)
    out = {}
    for mode in FREEZE_MODES:
        learner = copy.deepcopy(learned)
        learner.explore = mode.endswith('exploring') and learner.explore
        acting = FrozenLearner(learner) if mode.startswith('frozen') else learner
        rec, _ = run_headless(config(episodes, seed + REPEAT_SEED_OFFSET), learner=acting)
        out[mode] = sum(e.outcome == 'goal' for e in rec.episodes)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--learner', default='mlp_art_rl')
    p.add_argument('--visibility', default='tiebreak', choices=('tiebreak', 'or', 'off'))
    p.add_argument('--freeze-modes', metavar='CONDITION', default=None,
                   help='success from new starts frozen or learning, greedy or exploring')
    p.add_argument('--world', default='one_obstacle')
    p.add_argument('--budget', type=int, default=20000)
    args = p.parse_args(argv)
    if args.freeze_modes:
        total = dict.fromkeys(FREEZE_MODES, 0)
        for seed in (100, 101, 102):
            modes = freeze_modes(args.freeze_modes, args.world, seed, args.budget)
            print('%s on %s, seed %d, after %d steps: %s' % (
                args.freeze_modes, args.world, seed, args.budget,
                ', '.join('%s %d/20' % kv for kv in modes.items())), flush=True)
            total = {k: total[k] + modes[k] for k in FREEZE_MODES}
        print('all three seeds: %s' % ', '.join('%s %d/60' % kv for kv in total.items()))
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
