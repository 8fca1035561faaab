"""Baselines behave as specified: Q-learning learns, rules never learns, random is a seeded
floor, the literal plain MLP learns nothing, the improved variants differ where documented."""
import numpy as np
import pytest
from test_learners_rl import _bandit, _x

from uhlm_ros.experiments.headless import run_headless, RunConfig
from uhlm_ros.learners import make as make_learner
from uhlm_ros.learners.qlearning import QLearner


def test_qlearning_beats_random_on_a_synthetic_task():
    q = _bandit(make_learner('qlearning', seed=1), 1500, seed=2, episode_steps=1500)
    r = _bandit(make_learner('random', seed=1), 1500, seed=2, learn=False)   # learns nothing
    assert r < 0.4
    assert q > 0.8
    assert q > r + 0.4


def test_qlearning_update_by_hand():
    q = QLearner(seed=0, alpha=0.5, gamma=0.9, exploration=0.0)
    x1, x2 = _x(0.75), _x(0.25)
    s1, s2 = q.state(x1), q.state(x2)
    assert s1 != s2
    y = q.predict(x1)
    a = int(np.argmax(y))
    q.learn(x1, 1, y)
    assert q.q_[s1][a] == 0.0                  # completed only when the next state arrives
    q.q_[s2][3] = 2.0
    q.predict(x2)
    # 0 + 0.5 * (1 + 0.9 * 2 - 0) = 1.4
    assert q.q_[s1][a] == pytest.approx(1.4)
    y2 = q.predict(x1)
    assert int(np.argmax(y2)) == a             # greedy now prefers the rewarded action
    q.learn(x1, -1, y2)
    q.end_episode()                            # terminal: 1.4 + 0.5 * (-1 - 1.4) = 0.2
    assert q.q_[s1][a] == pytest.approx(0.2)
    assert q.updates_ == 2


def test_qlearning_is_seeded():
    a = [int(np.argmax(make_learner('qlearning', seed=3, exploration=0.5).predict(_x())))
         for _ in range(1)]
    ys = []
    for _ in range(2):
        q = make_learner('qlearning', seed=3, exploration=0.5)
        ys.append([int(np.argmax(q.predict(_x(b)))) for b in np.linspace(0, 0.99, 30)])
    assert ys[0] == ys[1] and a
    with pytest.raises(ValueError):
        make_learner('qlearning', rate=0.5)


def test_rules_never_learns_and_random_is_seeded_floor():
    rules = make_learner('rules')
    assert not rules.learns and rules.predict(_x()) is None and rules.learn(_x(), 1) is None
    rec, _ = run_headless(RunConfig(world='one_obstacle', episodes=2, seed=0, learner='rules'))
    assert all(row['branch'] == '' for row in rec.steps.values())
    again, _ = run_headless(RunConfig(world='one_obstacle', episodes=2, seed=0,
                                      learner='rules'))
    assert rec.trajectories() == again.trajectories()
    a, b = make_learner('random', seed=5), make_learner('random', seed=5)
    acts = [int(np.argmax(a.predict(_x()))) for _ in range(400)]
    assert acts == [int(np.argmax(b.predict(_x()))) for _ in range(400)]
    counts = np.bincount(acts, minlength=4)
    assert counts.min() > 60                   # every action, roughly uniformly
    assert not a.learns


def test_literal_plain_mlp_learns_nothing():
    x = _x(0.3)
    plain = make_learner('mlp', seed=0, iterations=50)
    before = plain.predict(x).copy()
    plain.learn(x, 1, before)                  # EBP toward its own output: phi = 0
    assert np.allclose(plain.predict(x), before, atol=1e-12)
    plain.learn(x, -1, before)                 # no punishment in a plain MLP
    assert np.allclose(plain.predict(x), before, atol=1e-12)
