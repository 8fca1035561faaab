"""Child process of test_nodes_kill: learns without pause and saves through the controller's
save path (learner.save: models.state.atomic_write), printing 'saving W' before and 'saved W'
after each save, W = learning steps in the state being written (the sum of the ART counts).

    python kill_worker.py MODEL_FILE SAVE_PERIOD
"""
import sys
import time

import numpy as np

from uhlm_ros.learners import load as load_learner, make as make_learner
from uhlm_ros.models.state import clean_temporaries
from uhlm_ros.navigation.features import N_FEATURES


def main():
    path, period = sys.argv[1], float(sys.argv[2])
    clean_temporaries(path)                      # what the controller does at start
    try:
        learner = load_learner(path, 'mlp_art_rl')
    except ValueError:
        learner = make_learner('mlp_art_rl', seed=0)
    rng = np.random.default_rng()
    work = int(np.sum(learner.model._get_state()['art.counts']))
    print('start %d' % work, flush=True)
    last = time.monotonic()
    while True:
        x = rng.random(N_FEATURES)
        learner.predict(x)
        learner.learn(x, 1 if rng.random() < 0.5 else -1)
        work += 1
        if time.monotonic() - last >= period:
            print('saving %d' % work, flush=True)
            learner.save(path)
            print('saved %d' % work, flush=True)
            last = time.monotonic()


if __name__ == '__main__':
    main()
