"""MLP-ART-RL: every branch of the paper's procedure, and one step by hand."""
import math

import numpy as np
import pytest

from uhlm_ros.models.mlp_art_rl import BRANCHES, MLPARTRL


def sig(z):
    return 1.0 / (1.0 + math.exp(-z))


def weights(model):
    return [p.copy() for p in model.mlp_.weights_ + model.mlp_.biases_]


def same(a, b):
    """The very same numbers: for parameters that no step touched."""
    return all(np.array_equal(p, q) for p, q in zip(a, b))


X = np.linspace(0.0, 1.0, 15)


def far_y(model, x, shift):
    return np.clip(model.predict(x) + shift, 0.0, 1.0)


def test_idle_when_no_cluster_and_no_award():
    m = MLPARTRL(seed=0, vigilance=0.02)
    w = weights(m)
    info = m.learn(X, 0)
    assert info.branch == 'idle-empty' and not info.created and info.trained is None
    assert info.cluster == -1 and math.isinf(info.distance)
    assert m.vigilance_ == 0.02 and m.n_clusters_ == 0 and same(w, weights(m))


@pytest.mark.parametrize('award', [1, -1])
def test_created_stores_output_and_award_without_training(award):
    m = MLPARTRL(seed=0, vigilance=0.02)
    w = weights(m)
    y = m.predict(X)
    info = m.learn(X, award)
    assert info.branch == 'created' and info.created and info.cluster == 0
    assert info.cluster_award == award and info.trained is None
    # learn computes the output again (the same BLAS products as predict): equal up to rounding
    np.testing.assert_allclose(m.cluster_centers_, [y], rtol=1e-12, atol=0)
    np.testing.assert_array_equal(m.cluster_awards_, [award])
    assert m.vigilance_ == 0.02 and same(w, weights(m))      # new cluster not trained on


def test_prev_created_same_award_sets_r_and_recognizes():
    m = MLPARTRL(seed=0, vigilance=0.02)
    m.learn(X, 1)
    c0 = m.cluster_centers_[0]
    y = far_y(m, X, np.array([0.1, -0.1, 0.05, 0.0]))
    w = weights(m)
    info = m.learn(X, 1, y=y)
    dist = float(np.linalg.norm(y - c0))
    assert info.branch == 'r-prev-created' and not info.created
    assert info.vigilance == pytest.approx(dist) and m.vigilance_ == info.vigilance
    assert info.cluster == 0 and info.trained == 'ebp' and info.cluster_award == 1
    assert m.n_clusters_ == 1 and not same(w, weights(m))
    np.testing.assert_allclose(m.cluster_centers_[0], c0 + (y - c0) / 2)


def test_prev_created_other_award_creates():
    m = MLPARTRL(seed=0, vigilance=0.02)
    m.learn(X, 1)
    info = m.learn(X, -1, y=far_y(m, X, 0.2))
    assert info.branch == 'created' and m.n_clusters_ == 2
    np.testing.assert_array_equal(m.cluster_awards_, [1, -1])
    assert m.vigilance_ == 0.02


def test_award_not_right_after_creation_creates():
    m = MLPARTRL(seed=0, vigilance=0.02)
    m.learn(X, 1)
    m.learn(X, 0)                                   # recognised (distance 0): no creation
    info = m.learn(X, 1, y=far_y(m, X, 0.2))
    assert info.branch == 'created' and m.n_clusters_ == 2


def test_no_award_sets_r_and_recognizes_nearest():
    m = MLPARTRL(seed=0, vigilance=0.02)
    m.learn(X, 1)
    m.learn(X, -1, y=far_y(m, X, 0.3))             # cluster 1, punished
    y = far_y(m, X, 0.25)                          # nearest to cluster 1
    dists = np.linalg.norm(m.cluster_centers_ - y, axis=1)
    info = m.learn(X, 0, y=y)
    assert info.branch == 'r-no-award' and info.cluster == 1
    assert info.vigilance == pytest.approx(dists.min()) and info.distance == info.vigilance
    assert info.trained == 'ebpp' and info.cluster_award == -1


def test_recognized_chooses_by_stored_award_and_keeps_r():
    for award, mode in ((1, 'ebp'), (-1, 'ebpp')):
        m = MLPARTRL(seed=0, vigilance=0.05)
        m.learn(X, award)
        m.learn(X, 0)                              # break the "previous step created" chain
        y = m.cluster_centers_[0] + 0.01           # within r = 0.05 (distance 0.02)
        # the current award (opposite sign) does not matter once a cluster is recognised
        info = m.learn(X, -award, y=y)
        assert info.branch == 'recognized' and info.trained == mode
        assert info.vigilance == 0.05 and m.n_clusters_ == 1


def test_ebpp_branch_repels_from_danger_cluster():
    m = MLPARTRL(seed=0, vigilance=0.05, rate=0.2)
    m.learn(X, -1)
    danger = m.cluster_centers_[0]
    y0 = m.predict(X)
    m.learn(X, 0)
    m.learn(X, 0)
    assert np.linalg.norm(m.predict(X) - danger) > np.linalg.norm(y0 - danger)


def test_ebp_branch_attracts_to_good_cluster():
    m = MLPARTRL(seed=0, vigilance=0.02, rate=0.5)
    m.learn(X, 1)
    good = m.cluster_centers_[0].copy()
    x2 = X[::-1].copy()
    d0 = np.linalg.norm(m.predict(x2) - good)
    info = m.learn(x2, 0)
    assert info.trained == 'ebp'
    assert np.linalg.norm(m.predict(x2) - m.cluster_centers_[0]) < d0


def test_cap_recognizes_nearest_instead_of_creating():
    m = MLPARTRL(seed=0, vigilance=0.02, max_clusters=1)
    m.learn(X, 1)
    m.learn(X, 0)
    info = m.learn(X, -1, y=far_y(m, X, 0.2))
    assert info.branch == 'r-cap' and m.n_clusters_ == 1 and info.trained == 'ebp'
    assert m.vigilance_ == pytest.approx(info.distance)


def test_r_never_decreases_over_random_steps():
    m = MLPARTRL(seed=1, vigilance=0.001)
    rng = np.random.default_rng(0)
    seen = set()
    r = m.vigilance_
    for _ in range(300):
        x = rng.uniform(0, 1, 15)
        info = m.learn(x, rng.choice([-1, 0, 1]), y=rng.uniform(0, 1, 4))
        assert info.branch in BRANCHES and m.vigilance_ >= r
        r = m.vigilance_
        seen.add(info.branch)
    assert {'created', 'r-no-award', 'recognized'} <= seen


def test_one_step_by_hand_2_2_2():
    """Literal 1/n init (all weights 0.5), rate 0.5: create a cluster, then one r-no-award step."""
    m = MLPARTRL(n_inputs=2, n_outputs=2, hidden=(2,), vigilance=0.01, rate=0.5, iterations=1,
                 init='literal', seed=0)
    y1 = sig(2 * 0.5 * sig(0.5))            # x1 = (1, 0): h = sig(0.5), y = sig(0.5 h + 0.5 h)
    info = m.learn([1.0, 0.0], 1)
    assert info.branch == 'created'
    np.testing.assert_allclose(m.cluster_centers_, [[y1, y1]], rtol=1e-12)
    h2 = sig(1.0)                           # x2 = (1, 1): net 0.5 + 0.5
    y2 = sig(h2)
    dist = math.sqrt(2) * abs(y2 - y1)
    assert dist > 0.01
    info = m.learn([1.0, 1.0], 0)
    assert info.branch == 'r-no-award' and info.trained == 'ebp' and info.cluster == 0
    assert info.vigilance == pytest.approx(dist, rel=1e-12)
    c = y1 + (y2 - y1) / (1 + 1)            # ART-2 update with N = 1
    np.testing.assert_allclose(m.cluster_centers_, [[c, c]], rtol=1e-12)
    phi = y2 * (1 - y2) * (c - y2)          # output phi, same for both outputs
    phi_h = h2 * (1 - h2) * (0.5 * phi + 0.5 * phi)
    np.testing.assert_allclose(m.mlp_.weights_[1], np.full((2, 2), 0.5 + 0.5 * phi * h2),
                               rtol=1e-12)
    np.testing.assert_allclose(m.mlp_.biases_[1], [0.5 * phi] * 2, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(m.mlp_.weights_[0], np.full((2, 2), 0.5 + 0.5 * phi_h),
                               rtol=1e-12)
    np.testing.assert_allclose(m.mlp_.biases_[0], [0.5 * phi_h] * 2, rtol=1e-12, atol=1e-15)


def test_predict_has_no_side_effect():
    m = MLPARTRL(seed=3)
    m.learn(X, 1)
    w, r, n = weights(m), m.vigilance_, m.n_clusters_
    m.predict(X)
    m.predict(np.stack([X, X]))
    assert same(w, weights(m)) and m.vigilance_ == r and m.n_clusters_ == n


@pytest.mark.parametrize('kwargs', [{'rate': -1}, {'sigma': 0}, {'k': 0}, {'vigilance': -0.1},
                                    {'hidden': (0,)}, {'max_clusters': 0}, {'ebpp': 'x'},
                                    {'iterations': 0}, {'vigilance': float('nan')}])
def test_bad_hyper_parameters(kwargs):
    with pytest.raises(ValueError):
        MLPARTRL(**kwargs)


def test_bad_step_arguments():
    m = MLPARTRL(seed=0)
    with pytest.raises(ValueError):
        m.learn(X, 2)
    with pytest.raises(ValueError):
        m.learn(X, float('nan'))
    with pytest.raises(ValueError):
        m.learn(X[:14], 1)
    bad = X.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError):
        m.learn(bad, 1)
    with pytest.raises(ValueError):
        m.learn(X, 1, y=[0.5, 0.5, 0.5])
    with pytest.raises(ValueError):
        m.predict(bad)
    assert m.n_clusters_ == 0
