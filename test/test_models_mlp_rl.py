"""MLP-RL (award-driven attraction/repulsion with memory) and the plain-MLP comparison learner."""
import numpy as np
import pytest

from uhlm_ros.models.mlp import MLP, PlainMLPLearner
from uhlm_ros.models.mlp_rl import MLPRL

X1 = np.linspace(0.0, 1.0, 6)
X2 = X1[::-1].copy()


def params(model):
    return [p.copy() for p in model.mlp_.weights_ + model.mlp_.biases_]


def same(a, b):
    """The very same numbers: for parameters that no step touched."""
    return all(np.array_equal(p, q) for p, q in zip(a, b))


def close(a, b):
    """The same up to rounding: two nets trained through the same BLAS products."""
    return all(np.allclose(p, q, rtol=1e-12, atol=1e-15) for p, q in zip(a, b))


def twin(**kwargs):
    return MLP(6, 3, hidden=(5,), rate=0.5, seed=1, **kwargs)


def test_award_then_memory_steps_then_idle():
    m = MLPRL(6, 3, hidden=(5,), memory_steps=2, rate=0.5, seed=1)
    ref = twin()
    y = m.predict(X1) + np.array([0.1, -0.1, 0.05])     # the output that was produced
    info = m.learn(X1, 1, y=y)
    ref.ebp(X1, y)
    assert info.branch == 'award' and info.trained == 'ebp' and info.memory_left == 2
    np.testing.assert_array_equal(m.memory_target_, y)        # a copy of the y handed in
    for left in (1, 0):
        info = m.learn(X2, 0)                           # memory: same target, new input
        ref.ebp(X2, y)
        assert info.branch == 'memory' and info.trained == 'ebp' and info.memory_left == left
    assert close([*ref.weights_, *ref.biases_], params(m))
    before = params(m)
    info = m.learn(X2, 0)
    assert info.branch == 'idle' and info.trained is None and same(before, params(m))


def test_punishment_repels_and_new_award_replaces_memory():
    m = MLPRL(6, 3, hidden=(5,), memory_steps=3, rate=0.5, seed=1)
    ref = twin()
    danger = m.predict(X1)
    info = m.learn(X1, -1)
    ref.ebpp(X1, danger)
    assert info.trained == 'ebpp' and info.cluster_award == -1
    assert np.linalg.norm(m.predict(X1) - danger) > 0
    info = m.learn(X2, 0)
    ref.ebpp(X2, danger)
    assert info.trained == 'ebpp' and close([*ref.weights_, *ref.biases_], params(m))
    y = m.predict(X2)
    info = m.learn(X2, 1, y=y)
    assert info.branch == 'award' and info.trained == 'ebp' and info.memory_left == 3
    np.testing.assert_array_equal(m.memory_target_, y)


def test_zero_memory_steps():
    m = MLPRL(6, 3, memory_steps=0, seed=0)
    assert m.learn(X1, 1).branch == 'award'
    assert m.learn(X1, 0).branch == 'idle'
    with pytest.raises(ValueError):
        MLPRL(6, 3, memory_steps=-1)
    with pytest.raises(ValueError):
        m.learn(X1[:5], 1)


def test_plain_learner_trains_only_on_positive_award():
    m = PlainMLPLearner(6, 3, hidden=(5,), rate=0.5, seed=1)
    ref = twin()
    before = params(m)
    assert m.learn(X1, -1).branch == 'idle' and m.learn(X1, 0).trained is None
    assert same(before, params(m))
    target = np.array([0.9, 0.1, 0.5])
    info = m.learn(X1, 1, y=target)
    ref.ebp(X1, target)
    assert info.branch == 'ebp' and info.trained == 'ebp'
    assert close([*ref.weights_, *ref.biases_], params(m))
    # EBP toward the output the network itself produced is a no-op (phi = 0 when d == y)
    before = params(m)
    m.learn(X2, 1)
    assert all(np.allclose(p, q, atol=1e-15) for p, q in zip(before, params(m)))


def test_same_step_interface():
    from uhlm_ros.models.mlp_art_rl import MLPARTRL
    for cls in (MLPARTRL, MLPRL, PlainMLPLearner):
        model = cls(n_inputs=15, n_outputs=4, seed=0)
        y = model.predict(np.full(15, 0.5))
        assert y.shape == (4,)
        info = model.learn(np.full(15, 0.5), 1, y=y)
        assert info.branch and info.trained in (None, 'ebp', 'ebpp')
