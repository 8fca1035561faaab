"""Learner save/load keeps the learner (variants and Q-learning too); episode ends reach it."""
import numpy as np
import pytest

from uhlm_ros.learners import load as load_learner, make as make_learner
from uhlm_ros.learners.qlearning import QLearner
from uhlm_ros.navigation.agent import Agent


@pytest.mark.parametrize('name', ['mlp_art_rl', 'mlp_rl', 'mlp'])
def test_model_learners_round_trip_as_themselves(tmp_path, name):
    rng = np.random.default_rng(0)
    learner = make_learner(name, seed=1)
    for _ in range(20):
        x = rng.random(15)
        learner.learn(x, int(rng.choice([-1, 1])), learner.predict(x))
    path = str(tmp_path / 'm.npz')
    learner.save(path)
    again = load_learner(path, name)
    assert again.name == name
    assert type(again.model) is type(learner.model)
    x = rng.random(15)
    np.testing.assert_allclose(again.predict(x), learner.predict(x), rtol=1e-12, atol=1e-15)
    a, b = learner.learn(x, -1, learner.predict(x)), again.learn(x, -1, again.predict(x))
    assert a == b
    np.testing.assert_allclose(again.predict(x), learner.predict(x), rtol=1e-12, atol=1e-15)
    # without a name, the paper's learner for that model comes back
    assert load_learner(path).name in ('mlp_art_rl', 'mlp_rl', 'mlp')


def test_qlearner_round_trip_and_bad_files(tmp_path):
    q = QLearner(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(50):
        x = rng.random(15)
        q.learn(x, 1, q.predict(x))
    path = str(tmp_path / 'q.npz')
    q.save(path)
    again = load_learner(path, 'qlearning')
    np.testing.assert_array_equal(again.q_, q.q_)
    assert again.updates_ == q.updates_ > 0
    assert isinstance(load_learner(path), QLearner)
    bad = tmp_path / 'bad.npz'
    bad.write_text('nope')
    with pytest.raises(ValueError, match='bad.npz'):
        load_learner(str(bad), 'qlearning')
    with pytest.raises(ValueError, match='bad.npz'):
        load_learner(str(bad))


def test_agent_end_episode_reaches_the_learner():
    q = QLearner(seed=0)
    agent = Agent(q)
    x = np.full(15, 0.5)
    q.learn(x, 1, q.predict(x))
    assert q._pending is not None
    agent.end_episode()
    assert q._pending is None and q.updates_ == 1
