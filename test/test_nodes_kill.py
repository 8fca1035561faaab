"""SIGKILL at any moment loses at most the work since the last save and leaves
a loadable model file; leftovers of a save cut short are removed at the next start.

UHLM_KILL_TRIES (default 12; `make stress`: 48) sets the number of kills of the save loop; a few
more kills hit a real controller_node saving a 1,000-cluster model every 10 ms.
"""
import os
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import executable
from uhlm_ros.learners import load as load_learner
from uhlm_ros.models.state import temporary_pattern

pytestmark = [pytest.mark.multiprocess, pytest.mark.slow]
TRIES = int(os.environ.get('UHLM_KILL_TRIES', '12'))
WORKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'kill_worker.py')


def _work(path):
    return int(np.sum(load_learner(path, 'mlp_art_rl').model._get_state()['art.counts']))


def _temporaries(path):
    pattern = temporary_pattern(path)
    return [n for n in os.listdir(os.path.dirname(path)) if pattern.match(n)]


def _reader(proc, lines):
    for line in proc.stdout:
        lines.append(line.split())


@pytest.mark.repeats
def test_kills_of_the_save_loop_lose_at_most_the_work_since_the_last_save(tmp_path):
    path = str(tmp_path / 'model.npz')
    rnd = random.Random(12)
    during_save = left_over = 0
    lost = []
    for i in range(TRIES):
        if _temporaries(path):
            left_over += 1
        period = '0.0' if i % 2 else '0.02'     # odd tries save without pause: kills in saves
        proc = subprocess.Popen([sys.executable, WORKER, path, period], stdout=subprocess.PIPE,
                                text=True)
        lines = []
        reader = threading.Thread(target=_reader, args=(proc, lines), daemon=True)
        reader.start()
        deadline = time.monotonic() + 60
        while not any(ln[0] == 'saved' for ln in lines) and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(rnd.uniform(0.0, 0.3))
        proc.send_signal(signal.SIGKILL)         # (before any assertion: never left running)
        proc.wait(timeout=30)
        reader.join(timeout=10)
        assert lines and lines[0][0] == 'start', lines[:3]
        if i:                                    # the worker resumed from the file left
            assert int(lines[0][1]) == file_work  # noqa: F821 - set by the previous kill
        saves = [(kind, int(w)) for kind, w in lines if kind in ('saving', 'saved')]
        assert saves, 'killed before its first save'
        if saves[-1][0] == 'saving':
            during_save += 1
        file_work = _work(path)                  # loadable, or ModelFileError fails the test
        last_saved = max(w for kind, w in saves if kind == 'saved')
        in_progress = saves[-1][1] if saves[-1][0] == 'saving' else last_saved
        # The file holds the last completed save or the one the kill interrupted (after its
        # rename): never older, so at most the work since the last save is lost.
        assert file_work in (last_saved, in_progress), (file_work, saves[-3:])
        lost.append(saves[-1][1] - file_work)
    print('kills %d, during a save %d, temporaries left and removed at start %d, '
          'learning steps lost per kill beyond the last save: max %d'
          % (TRIES, during_save, left_over, max(lost)))
    assert during_save >= 1, 'no kill hit a save: the test did not test that'


def _big_model(path):
    from uhlm_ros.learners import make as make_learner
    from uhlm_ros.navigation.features import N_FEATURES
    learner = make_learner('mlp_art_rl', seed=0, ignore_unknown=True, vigilance=1e-6)
    rng = np.random.default_rng(0)
    for i in range(20000):
        if learner.n_clusters >= 1000:
            break
        x = rng.random(N_FEATURES)
        learner.predict(x)
        learner.learn(x, 1 if i % 2 else -1)
    assert learner.n_clusters == 1000
    learner.save(path)


def test_a_killed_controller_leaves_a_loadable_model_and_cleans_up_at_the_next_start(tmp_path):
    path = str(tmp_path / 'model.npz')
    _big_model(path)
    args = ['--ros-args', '-p', 'model_file:=%s' % path, '-p', 'save_period:=0.01']
    cut_short = 0
    for i in range(4):
        planted = tmp_path / ('.model.npz.kill%04d.tmp' % i)        # a leftover of a save
        planted.write_bytes(b'cut short')
        left = len(_temporaries(path))
        proc = subprocess.Popen([executable('controller_node')] + args, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        out = []
        try:
            deadline = time.monotonic() + 60
            for line in proc.stdout:
                out.append(line)
                if 'running (SIGINT' in line or time.monotonic() > deadline:
                    break
            time.sleep(0.2 + 0.1 * i)            # saving every 10 ms meanwhile
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
            proc.stdout.close()
        text = ''.join(out)
        assert 'resumed mlp_art_rl from %s (1000 clusters)' % path in text, text
        assert 'removed %d temporary file' % left in text, text
        assert not planted.exists()
        cut_short += left - 1                    # left by the kill before (during a save)
        assert load_learner(path).n_clusters == 1000
    print('controller kills 4, saves cut short by a kill %d' % cut_short)
