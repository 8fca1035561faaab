"""The learners with TD credit (uhlm, rnn_rl, td_falcon, qlearning) on synthetic streams:
each improves over its frozen initial self, credits the executed unit, matches a hand-computed
3-state chain, and round-trips through its file while a corrupt file is refused."""
import copy
import zipfile

import numpy as np
import pytest

from uhlm_ros import learners

TD_LEARNERS = ('uhlm', 'rnn_rl', 'td_falcon', 'qlearning')
# Settings of the synthetic task (a fixed exploration rate: the episodes here are short).
BANDIT = {'uhlm': dict(exploration=0.1, exploration_decay=1.0),
          'rnn_rl': dict(exploration=0.1, exploration_decay=1.0, rate=2.0, k=0.2,
                         jitter=2.0),
          'td_falcon': dict(rho_state=0.99, exploration=0.1, exploration_decay=1.0),
          'qlearning': dict(exploration=0.1)}


def _x(bearing=0.5, obstacle=1.0, distance=0.5):
    x = np.full(15, obstacle)
    x[12], x[13], x[14] = distance, bearing, 0.5
    return x


def _bandit(learner, steps, seed, learn=True, episode_steps=50):
    """The awarded action depends on the bearing (LEFT if > 0.5, else RIGHT); episodes of
    ``episode_steps`` steps. Returns the share of correct actions over the last 300 steps."""
    rng = np.random.default_rng(seed)
    correct = []
    for i in range(steps):
        bearing = float(rng.uniform(0.05, 0.95))
        x = _x(bearing)
        y = learner.predict(x)
        a = int(np.argmax(y))
        good = 1 if bearing > 0.5 else 2
        correct.append(a == good)
        if learn:
            learner.learn(x, 1.0 if a == good else -1.0, y)
            if i % episode_steps == episode_steps - 1:
                learner.end_episode()
    return float(np.mean(correct[-300:]))


@pytest.mark.parametrize('name', TD_LEARNERS)
def test_improves_over_its_frozen_initial_self(name):
    learner = learners.make(name, seed=1, **BANDIT[name])
    frozen = copy.deepcopy(learner)
    frozen.explore = False
    learned = _bandit(learner, 2500, seed=2)
    learner.explore = False
    after = _bandit(learner, 400, seed=3, learn=False)
    before = _bandit(frozen, 400, seed=3, learn=False)
    assert before < 0.6
    assert after > before + 0.25, (name, before, after, learned)


def _credited_change(name, award):
    learner = learners.make(name, seed=0, exploration=0.0, **(
        {'train_hidden': False} if name == 'uhlm' else {}))
    x = _x(0.3)
    learner.predict(x)
    y = np.zeros(4)
    y[2] = 1.0                            # the record says: action 2 was executed
    before = copy.deepcopy(learner)
    learner.learn(x, award, y)
    learner.end_episode()                 # completes the transition (terminal)
    if name in ('td_falcon', 'qlearning'):
        f = (lambda lr: lr._q_values(lr._code(x))[0]) if name == 'td_falcon' else \
            (lambda lr: lr.q_[lr.state(x)])
    else:
        before.end_episode()
        learner.end_episode()
        f = (lambda lr: lr.predict(x))
        before.explore = learner.explore = False
    return f(learner) - f(before)


@pytest.mark.parametrize('name', TD_LEARNERS)
@pytest.mark.parametrize('award', [1.0, -1.0])
def test_the_executed_unit_is_the_one_credited(name, award):
    change = _credited_change(name, award)
    others = np.delete(change, 2)
    assert np.sign(change[2]) == np.sign(award) if name != 'td_falcon' else change[2] != 0
    if name == 'rnn_rl':                  # the shared hidden layer moves the others a little
        assert abs(change[2]) > 3 * np.max(np.abs(others))
    else:
        assert np.abs(others).max() < 1e-12


def test_uhlm_with_hidden_training_credits_mostly_the_executed_unit():
    learner = learners.make('uhlm', seed=0, exploration=0.0)
    x = _x(0.3)
    before = learner.predict(x).copy()
    learner.learn(x, -1.0, np.eye(4)[3])
    learner.end_episode()
    learner.explore = False
    change = learner.predict(x) - before
    assert change[3] < 0 and abs(change[3]) > 3 * np.max(np.abs(change[:3]))


def _chain_episode(learner, xa, xb, xc):
    """A -> (a rule step) -> B -> C -> end, awards 1 (+0.5 on the rule step), -1, 2."""
    learner.learn(xa, 1.0, learner.predict(xa))
    learner.award_only(0.5)
    learner.learn(xb, -1.0, learner.predict(xb))
    learner.learn(xc, 2.0, learner.predict(xc))
    learner.end_episode()


@pytest.mark.parametrize('name', ['uhlm', 'rnn_rl'])
def test_td_values_match_a_three_state_chain_by_hand(name):
    learner = learners.make(name, seed=0, vigilance=0.01, gamma=0.5, value_rate=0.5,
                            replay=False, exploration=0.0)
    xa, xb, xc = np.zeros(15), np.full(15, 0.5), np.full(15, 0.6)
    _chain_episode(learner, xa, xb, xc)
    # A: k = 2, R = 1 + 0.5 * 0.5 = 1.25, V(B) unknown -> nearest (A) = 0: delta 1.25
    # B: R = -1, bootstrap 0.5 * V(nearest to C = B) = 0: delta -1; C: terminal, delta 2
    np.testing.assert_allclose(learner.values_[:3], [0.625, -0.5, 1.0])
    _chain_episode(learner, xa, xb, xc)
    # A: 1.25 + 0.5^2 * (-0.5) - 0.625 = 0.5; B: -1 + 0.5 * 1.0 + 0.5 = 0; C: 2 - 1 = 1
    np.testing.assert_allclose(learner.values_[:3], [0.875, -0.5, 1.5])
    assert learner.n_clusters == 3


def test_td_values_without_semi_mdp_ignore_the_rule_steps():
    learner = learners.make('uhlm', seed=0, vigilance=0.01, gamma=0.5, value_rate=0.5,
                            replay=False, exploration=0.0, semi_mdp=False)
    _chain_episode(learner, np.zeros(15), np.full(15, 0.5), np.full(15, 0.6))
    np.testing.assert_allclose(learner.values_[:3], [0.5, -0.5, 1.0])


def test_td_falcon_bounded_q_by_hand():
    f = learners.make('td_falcon', seed=0, rho_state=0.99, discount=0.5, td_rate=0.5,
                      q_init=0.5, exploration=0.0)
    xa, xb = np.zeros(15), np.ones(15)
    ya = f.predict(xa)
    a = int(np.argmax(ya))
    f.learn(xa, 1.0, ya)
    f.award_only(-1.0)
    yb = f.predict(xb)
    b = int(np.argmax(yb))
    # R = 1 + 0.5 * (-1) = 0.5 -> r = 0.75; TDerr = 0.75 + 0.5^2 * 0.5 - 0.5 = 0.375
    # bounded rule: Q = 0.5 + 0.5 * 0.375 * (1 - 0.5) = 0.59375
    assert f._q_values(f._code(xa))[0][a] == pytest.approx(0.59375)
    f.learn(xb, -1.0, yb)
    f.end_episode()
    # terminal: r = 0, TDerr = -0.5, Q = 0.5 + 0.5 * (-0.5) * 0.5 = 0.375
    assert f._q_values(f._code(xb))[0][b] == pytest.approx(0.375)
    q = f._q_values(f._code(xa))[0]
    assert np.all((q >= 0) & (q <= 1)) and f.n_clusters == 2


def test_qlearning_semi_mdp_by_hand():
    q = learners.make('qlearning', seed=0, alpha=0.5, gamma=0.9, exploration=0.0)
    x1, x2 = _x(0.75), _x(0.25)
    y = q.predict(x1)
    a = int(np.argmax(y))
    q.learn(x1, 1.0, y)
    q.award_only(0.5)
    q.q_[q.state(x2)][3] = 2.0
    q.predict(x2)
    # 0.5 * (1 + 0.9 * 0.5 + 0.9^2 * 2) = 1.535
    assert q.q_[q.state(x1)][a] == pytest.approx(1.535)


@pytest.mark.parametrize('name', TD_LEARNERS)
def test_save_load_round_trips_and_a_corrupt_file_is_refused(tmp_path, name):
    learner = learners.make(name, seed=4, **BANDIT[name])
    _bandit(learner, 300, seed=5)
    learner.end_episode()
    path = tmp_path / 'l.npz'
    learner.save(str(path))
    again = learners.load(str(path))
    assert type(again) is type(learner) and again.get_params() == learner.get_params()
    assert again.n_clusters == learner.n_clusters
    a = _bandit(learner, 100, seed=6)
    b = _bandit(again, 100, seed=6)
    assert a == b                              # same outputs, same exploration draws
    x = _x(0.7)
    np.testing.assert_allclose(learner.predict(x), again.predict(x), rtol=1e-12, atol=1e-15)
    # truncated, garbage and inconsistent files are refused, naming the file
    data = path.read_bytes()
    cut = tmp_path / 'cut.npz'
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(ValueError, match='cut.npz'):
        learners.load(str(cut))
    with np.load(str(path)) as z:
        arrays = {k: z[k] for k in z.files}
    key = next(k for k in arrays if k.startswith('learned.') and arrays[k].ndim >= 1
               and arrays[k].size > 1)
    arrays[key] = arrays[key][:-1]
    wrong = tmp_path / 'wrong.npz'
    np.savez(str(wrong), **arrays)
    with pytest.raises(ValueError, match='wrong.npz'):
        learners.load(str(wrong))
    assert zipfile.is_zipfile(str(path))       # the good file is left as it was
