"""MLP, EBP and EBPP against hand computations and finite differences."""
import math

import numpy as np
import pytest

from uhlm_ros.models.mlp import ebp_phi, ebpp_phi, EBPP_VARIANTS, MLP


def sig(z):
    return 1.0 / (1.0 + math.exp(-z))


def test_ebp_phi_by_hand():
    # y(1-y)(d-y): 0.2*0.8*0.3 = 0.048 and 0.7*0.3*(-0.6) = -0.126
    np.testing.assert_allclose(ebp_phi([0.2, 0.7], [0.5, 0.1]), [0.048, -0.126], rtol=1e-12)


def test_ebpp_phi_gaussian_by_hand():
    # k=2, sigma=0.5: 2*0.16*exp(-0.09/0.5) and 2*0.21*exp(-0.36/0.5); positive whatever d is
    got = ebpp_phi([0.2, 0.7], [0.5, 0.1], 'gaussian', k=2.0, sigma=0.5)
    np.testing.assert_allclose(got, [0.32 * math.exp(-0.18), 0.42 * math.exp(-0.72)],
                               rtol=1e-12)
    signed = ebpp_phi([0.2, 0.7, 0.4], [0.5, 0.1, 0.4], 'gaussian-signed', k=2.0, sigma=0.5)
    np.testing.assert_allclose(signed, [0.32 * math.exp(-0.18), -0.42 * math.exp(-0.72),
                                        2 * 0.24], rtol=1e-12)


def test_ebpp_phi_reciprocal_by_hand():
    # k y(1-y)/(d-y): 2*0.16/0.3, 2*0.21/(-0.6) = -0.7; d == y gives k
    got = ebpp_phi([0.2, 0.7, 0.4], [0.5, 0.1, 0.4], 'reciprocal', k=2.0)
    np.testing.assert_allclose(got, [0.32 / 0.3, -0.7, 2.0], rtol=1e-12)
    # clipped: |d-y| floored at 0.05: 2*0.25/0.05 = 10, sign kept, tie -> +
    got = ebpp_phi([0.5, 0.5, 0.5, 0.2], [0.51, 0.49, 0.5, 0.5], 'reciprocal-clipped', k=2.0,
                   clip=0.05)
    np.testing.assert_allclose(got, [10.0, -10.0, 10.0, 0.32 / 0.3], rtol=1e-12)


def _params(net):
    return [p for pair in zip(net.weights_, net.biases_) for p in pair]


def _loss(net, x, d):
    y = net.forward(x)
    return 0.5 * float(np.sum((d - y) ** 2))


@pytest.mark.parametrize('hidden', [(), (4,), (4, 3)])
def test_ebp_is_gradient_descent(hidden):
    rng = np.random.default_rng(3)
    net = MLP(3, 2, hidden=hidden, rate=0.1, seed=7)
    x = rng.uniform(-1, 1, 3)
    d = np.array([0.9, 0.1])
    before = [p.copy() for p in _params(net)]
    grads = []
    eps = 1e-6
    for p in _params(net):
        g = np.zeros_like(p)
        for idx in np.ndindex(p.shape):
            old = p[idx]
            p[idx] = old + eps
            up = _loss(net, x, d)
            p[idx] = old - eps
            down = _loss(net, x, d)
            p[idx] = old
            g[idx] = (up - down) / (2 * eps)
        grads.append(g)
    net.ebp(x, d, iterations=1)
    for b, a, g in zip(before, _params(net), grads):
        np.testing.assert_allclose(a - b, -0.1 * g, rtol=1e-5, atol=1e-10)


def test_ebp_moves_toward_target():
    net = MLP(5, 3, hidden=(6,), rate=0.5, seed=1)
    x = np.linspace(0, 1, 5)
    d = np.array([0.95, 0.05, 0.5])
    y0 = net.forward(x)
    net.ebp(x, d, iterations=3)
    y1 = net.forward(x)
    assert np.linalg.norm(d - y1) < np.linalg.norm(d - y0)


@pytest.mark.parametrize('variant', ['reciprocal', 'reciprocal-clipped', 'gaussian-signed'])
def test_ebpp_moves_away_from_danger(variant):
    net = MLP(5, 3, hidden=(6,), rate=0.05, ebpp_variant=variant, k=1.0, sigma=0.2, seed=2)
    x = np.linspace(0, 1, 5)
    y0 = net.forward(x)
    danger = y0 + np.array([0.03, -0.02, 0.04])   # mixed sides of the output
    net.ebpp(x, danger, iterations=1)
    y1 = net.forward(x)
    assert np.linalg.norm(y1 - danger) > np.linalg.norm(y0 - danger)
    # every component moved away from its danger value
    assert np.all(np.abs(y1 - danger) > np.abs(y0 - danger))


def test_literal_gaussian_pushes_all_outputs_down():
    """Paper's Gaussian phi > 0: a = -1 lowers every output, even toward a danger below it."""
    net = MLP(5, 3, hidden=(6,), rate=0.05, ebpp_variant='gaussian', seed=2)
    x = np.linspace(0.1, 1, 5)
    y0 = net.forward(x)
    danger = y0 + np.array([0.03, -0.02, 0.04])
    net.ebpp(x, danger)
    y1 = net.forward(x)
    assert np.all(y1 < y0)
    assert abs(y1[1] - danger[1]) < abs(y0[1] - danger[1])     # attracted, not repelled


def test_literal_init_is_degenerate_and_jitter_breaks_it():
    # The paper's literal 1/n init gives every hidden unit the same weights, so they stay the same
    # unit through training. Stated as it holds in floating point: a BLAS kernel may round the
    # columns of one product differently (SIMD lanes, remainder columns), so literal columns agree
    # within 1e-12, not bit for bit; jitter puts them measurably apart (> 1e-6).
    rng = np.random.default_rng(0)
    xs = rng.uniform(0, 1, (20, 4))
    ds = rng.uniform(0, 1, (20, 2))
    for init in ('literal', 'jitter'):
        net = MLP(4, 2, hidden=(5,), init=init, rate=0.5, seed=4)
        if init == 'literal':
            # straight from the constructor, no product yet: exactly 1/n
            assert np.all(net.weights_[0] == 0.25) and np.all(net.weights_[1] == 0.2)
        for x, d in zip(xs, ds):
            net.ebp(x, d)
        w0 = net.weights_[0]
        column_spread = np.abs(w0 - w0[:, :1]).max()
        h = 1 / (1 + np.exp(-(xs @ w0 + net.biases_[0])))
        unit_spread = np.ptp(h, axis=1).max()
        assert np.ptp(w0) > 1e-3            # training moved the weights off 1/n
        if init == 'literal':
            assert column_spread < 1e-12 and unit_spread < 1e-12
        else:
            assert column_spread > 1e-6 and unit_spread > 1e-6


def test_presynaptic_literal_by_hand():
    # one layer, weights 0.5, x = (0.3, 0.6): y = sig(0.45), phi = y(1-y)(d-y)
    for mode in ('output', 'literal'):
        net = MLP(2, 1, hidden=(), init='literal', rate=0.2, presynaptic=mode)
        net.ebp([0.3, 0.6], [1.0])
        y = sig(0.45)
        phi = y * (1 - y) * (1.0 - y)
        pre = [0.3, 0.6] if mode == 'output' else [1.0, 1.0]   # identity input units: x' = 1
        np.testing.assert_allclose(net.weights_[0][:, 0],
                                   [0.5 + 0.2 * phi * pre[0], 0.5 + 0.2 * phi * pre[1]])
        np.testing.assert_allclose(net.biases_[0], [0.2 * phi])


def test_hidden_presynaptic_literal_uses_derivative():
    net = MLP(1, 1, hidden=(1,), init='literal', rate=1.0, presynaptic='literal')
    net.ebp([1.0], [1.0])
    h = sig(1.0)
    y = sig(h)
    phi = y * (1 - y) * (1 - y)
    assert net.weights_[1][0, 0] == pytest.approx(1.0 + phi * h * (1 - h), rel=1e-12)


def test_iterations_parameter_repeats_ebp():
    a = MLP(3, 2, seed=5, iterations=1)
    b = MLP(3, 2, seed=5, iterations=3)
    x, d = [0.1, 0.5, 0.9], [0.9, 0.2]
    for _ in range(3):
        a.ebp(x, d)
    b.ebp(x, d)
    for wa, wb in zip(a.weights_, b.weights_):
        np.testing.assert_allclose(wa, wb, rtol=1e-12)


def test_predict_and_train_dispatch():
    x, d = [0.2, 0.4, 0.6], [0.9, 0.1]
    base = MLP(3, 2, seed=9)
    w = [p.copy() for p in _params(base)]
    y = base.predict(x)
    # predict and award 0 write nothing: the parameters stay the very same numbers (exact)
    assert all(np.array_equal(p, q) for p, q in zip(w, _params(base)))
    # the batch goes through a matrix product, the single input through a vector product: the
    # same numbers up to the BLAS kernels' rounding
    np.testing.assert_allclose(base.predict(np.array([x, x]))[1], y, rtol=1e-12, atol=0)
    assert base.train(x, d, 0) is None
    assert all(np.array_equal(p, q) for p, q in zip(w, _params(base)))
    for award, method in ((1, 'ebp'), (-1, 'ebpp')):
        a, b = MLP(3, 2, seed=9), MLP(3, 2, seed=9)
        assert a.train(x, d, award) == method
        getattr(b, method)(x, d)
        for p, q in zip(_params(a), _params(b)):
            np.testing.assert_allclose(p, q, rtol=1e-12, atol=1e-15)


def test_seed_reproducible_and_generator_accepted():
    a, b = MLP(4, 2, seed=11), MLP(4, 2, seed=11)
    np.testing.assert_array_equal(a.weights_[0], b.weights_[0])
    c = MLP(4, 2, seed=np.random.default_rng(11))
    np.testing.assert_array_equal(a.weights_[0], c.weights_[0])
    assert not np.array_equal(MLP(4, 2, seed=12).weights_[0], a.weights_[0])


@pytest.mark.parametrize('kwargs', [
    {'rate': -0.1}, {'sigma': 0.0}, {'sigma': -1}, {'k': 0.0}, {'k': float('nan')},
    {'hidden': (0,)}, {'iterations': 0}, {'init': 'zeros'},
    {'presynaptic': 'x'}, {'ebpp_variant': 'cubic'}, {'jitter': -1}, {'clip': 0},
    {'seed': 'abc'}, {'n_inputs': 0},
    {'rate': float('inf')},
])
def test_bad_hyper_parameters(kwargs):
    args = {'n_inputs': 3, 'n_outputs': 2}
    args.update(kwargs)
    with pytest.raises(ValueError):
        MLP(**args)


@pytest.mark.parametrize('x', [[0.1, 0.2], [0.1, 0.2, 0.3, 0.4], [0.1, float('nan'), 0.3],
                               [0.1, float('inf'), 0.3], [[[0.1, 0.2, 0.3]]]])
def test_bad_inputs(x):
    net = MLP(3, 2)
    with pytest.raises(ValueError):
        net.forward(x)
    if np.ndim(x) == 1:
        with pytest.raises(ValueError):
            net.ebp(x, [0.5, 0.5])
    with pytest.raises(ValueError):
        net.ebp([0.1, 0.2, 0.3], [0.5, float('nan')])
    with pytest.raises(ValueError):
        net.train([0.1, 0.2, 0.3], [0.5, 0.5], 0.5)


def test_all_variants_listed():
    assert set(EBPP_VARIANTS) == {'gaussian', 'gaussian-signed', 'reciprocal',
                                  'reciprocal-clipped'}
