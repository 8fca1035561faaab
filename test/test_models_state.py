"""Save/load: exact round trips for every model kind, clear errors, atomic saves.

The saved arrays come back as the very same numbers (compared exactly). What the loaded model
computes from them goes through BLAS products, so it is compared up to rounding (_close).
"""
import dataclasses
import math
import os

import numpy as np
import pytest

from uhlm_ros.models import state as state_mod
from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.common import StepInfo
from uhlm_ros.models.mlp import MLP, PlainMLPLearner
from uhlm_ros.models.mlp_art2 import MLPART2
from uhlm_ros.models.mlp_art_rl import MLPARTRL
from uhlm_ros.models.mlp_rl import MLPRL
from uhlm_ros.models.state import FORMAT_VERSION, load_model, ModelFileError
from uhlm_ros.models.teacher import SOMTeacher


def _close(a, b):
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def _parameters(model):
    net = model if isinstance(model, MLP) else model.mlp_
    return net.weights_ + net.biases_


def _assert_same_parameters(a, b):
    pa, pb = _parameters(a), _parameters(b)
    assert len(pa) == len(pb)
    for p, q in zip(pa, pb):
        np.testing.assert_array_equal(p, q)


def _assert_same_step(a, b):
    """Two step reports: the same branch, cluster and counts; float fields up to rounding."""
    if not isinstance(a, StepInfo):
        assert a == b
        return
    for field in dataclasses.fields(StepInfo):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, float):
            both_nan = math.isnan(x) and math.isnan(y)
            assert both_nan or x == pytest.approx(y, rel=1e-12, abs=1e-15), field.name
        else:
            assert x == y, field.name


def _steps(seed, n=40):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(0, 1, 15), int(rng.choice([-1, 0, 1])), rng.uniform(0, 1, 4))
            for _ in range(n)]


def test_mlp_art_rl_round_trip_is_exact(tmp_path):
    m = MLPARTRL(hidden=(6, 5), vigilance=0.01, seed=3, max_clusters=50, ebpp='reciprocal')
    for x, a, y in _steps(0):
        m.learn(x, a, y=y)
    assert m.n_clusters_ > 1
    path = tmp_path / 'model.npz'
    m.save(path)
    loaded = load_model(path)
    assert type(loaded) is MLPARTRL and loaded.get_params() == m.get_params()
    assert loaded.vigilance_ == m.vigilance_
    assert loaded.last_created_award_ == m.last_created_award_
    np.testing.assert_array_equal(loaded.cluster_awards_, m.cluster_awards_)
    np.testing.assert_array_equal(loaded.cluster_centers_, m.cluster_centers_)
    np.testing.assert_array_equal(loaded.art_.counts_, m.art_.counts_)
    _assert_same_parameters(loaded, m)
    for x, a, y in _steps(1):
        _close(loaded.predict(x), m.predict(x))
        _assert_same_step(loaded.learn(x, a, y=y), m.learn(x, a, y=y))
        _assert_same_step(loaded.learn(x, a), m.learn(x, a))
        _close(loaded.predict(x), m.predict(x))
    np.testing.assert_array_equal(loaded.art_.counts_, m.art_.counts_)


def test_rng_state_round_trips(tmp_path):
    gen = np.random.Generator(np.random.MT19937(5))
    for seed in (4, gen):
        net = MLP(3, 2, seed=seed)
        net.rng_.random(7)
        net.save(tmp_path / 'mlp.npz')
        back = load_model(tmp_path / 'mlp.npz')
        assert type(back.rng_.bit_generator) is type(net.rng_.bit_generator)
        np.testing.assert_array_equal(back.rng_.random(5), net.rng_.random(5))
        _assert_same_parameters(back, net)
        _close(back.forward([0.1, 0.2, 0.3]), net.forward([0.1, 0.2, 0.3]))


@pytest.mark.parametrize('make', [
    lambda: MLP(4, 3, hidden=(), ebpp_variant='gaussian', presynaptic='literal', seed=1),
    lambda: PlainMLPLearner(4, 3, seed=2, iterations=5),
    lambda: MLPRL(4, 3, memory_steps=3, seed=3),
    lambda: MLPART2(4, 3, vigilance=0.02, seed=4),
    lambda: MLPART2(4, 3, teacher=SOMTeacher(3, n_units=4), seed=5),
])
def test_every_kind_round_trips(tmp_path, make):
    a, b = make(), make()
    rng = np.random.default_rng(0)
    xs = rng.uniform(0, 1, (30, 4))
    awards = rng.choice([-1, 0, 1], 30)

    def step(model, x, award):
        if isinstance(model, MLP):
            return model.train(x, rng.uniform(0, 1, 3), award)
        if isinstance(model, MLPART2):
            return model.partial_fit(x)
        return model.learn(x, award, y=model.predict(x) + 0.05)

    for x, award in zip(xs[:15], awards[:15]):
        step(a, x, award)
    a.save(tmp_path / 'm.npz')
    back = load_model(tmp_path / 'm.npz')
    assert type(back) is type(a)
    _assert_same_parameters(back, a)
    for x, award in zip(xs[15:], awards[15:]):
        state = rng.bit_generator.state
        r1 = step(a, x, award)
        rng.bit_generator.state = state
        r2 = step(back, x, award)
        if isinstance(a, MLPART2):
            assert r1.cluster == r2.cluster
        else:
            _assert_same_step(r1, r2)
        _close(a.predict(x), back.predict(x))
    del b


def test_art2_round_trip(tmp_path):
    art = ART2(2, vigilance=0.3, max_clusters=9)
    for p in np.random.default_rng(0).uniform(0, 1, (20, 2)):
        art.present(p)
    state_mod.save_model(art, tmp_path / 'a.npz')
    back = load_model(tmp_path / 'a.npz')
    assert back.get_params() == art.get_params()
    np.testing.assert_array_equal(back.cluster_centers_, art.cluster_centers_)
    np.testing.assert_array_equal(back.counts_, art.counts_)


def _assert_error(path):
    before = open(path, 'rb').read() if os.path.exists(path) else None
    with pytest.raises(ModelFileError) as err:
        load_model(path)
    assert str(path) in str(err.value)
    assert isinstance(err.value, ValueError)
    if before is not None:
        assert open(path, 'rb').read() == before            # never overwritten


def test_missing_truncated_foreign_and_wrong_version(tmp_path):
    _assert_error(tmp_path / 'missing.npz')
    good = tmp_path / 'good.npz'
    MLPARTRL(seed=0).save(good)
    data = good.read_bytes()
    trunc = tmp_path / 'trunc.npz'
    trunc.write_bytes(data[:len(data) // 2])
    _assert_error(trunc)
    text = tmp_path / 'notes.npz'
    text.write_text('hello, not a model\n')
    _assert_error(text)
    foreign = tmp_path / 'foreign.npz'
    np.savez(foreign, a=np.arange(3))
    _assert_error(foreign)
    npy = tmp_path / 'plain.npy'
    np.save(npy, np.arange(3))
    _assert_error(npy)
    with np.load(good) as npz:
        arrays = {k: npz[k] for k in npz.files}
    old = tmp_path / 'old.npz'
    np.savez(old, **dict(arrays, __version__=np.array(FORMAT_VERSION + 1)))
    _assert_error(old)
    bad_kind = tmp_path / 'kind.npz'
    np.savez(bad_kind, **dict(arrays, __kind__=np.array('Nope')))
    _assert_error(bad_kind)
    bad_shape = tmp_path / 'shape.npz'
    np.savez(bad_shape, **{**arrays, 'mlp.W0': np.zeros((3, 3))})
    _assert_error(bad_shape)
    pickled = tmp_path / 'pickled.npz'
    np.savez(pickled, **{**arrays, '__params__': np.array([{'a': 1}], dtype=object)})
    _assert_error(pickled)


def test_failed_save_leaves_old_file(tmp_path, monkeypatch):
    path = tmp_path / 'model.npz'
    MLPARTRL(seed=0).save(path)
    before = path.read_bytes()
    other = MLPARTRL(seed=1)

    def boom(*args, **kwargs):
        raise OSError('disk full')

    monkeypatch.setattr(state_mod.np, 'savez', boom)
    with pytest.raises(OSError):
        other.save(path)
    monkeypatch.undo()
    monkeypatch.setattr(state_mod.os, 'replace', boom)
    with pytest.raises(OSError):
        other.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ['model.npz']      # no temp file left behind
    other.save(path)
    _assert_same_parameters(load_model(path), other)
    _close(load_model(path).predict(np.ones(15)), other.predict(np.ones(15)))
