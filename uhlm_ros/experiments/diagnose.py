"""Why the literal MLP-ART-RL does not learn: ``python -m uhlm_ros.experiments.diagnose``.

Replays a learner on the tuning worlds (seeds 0..4, 20 episodes each) and prints

* how many model-zone steps take the run's single most common action (a constant action means
  the MLP's argmax never depends on the input and learning never changed it);
* for every judged step trained on a recognised cluster: the award stored with the cluster
  (which chooses EBP or EBPP in the paper's procedure) against the award of the step itself;
* the model-zone actions by action (a learner that farms an award shows it here: with the
  default critic, ``uhlm`` turns BACK in place facing a visible target, +1 per step).

``--learner`` takes any registered learner, ``--visibility`` the critic's visibility rule.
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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--learner', default='mlp_art_rl')
    p.add_argument('--visibility', default='tiebreak', choices=('tiebreak', 'or', 'off'))
    args = p.parse_args(argv)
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
