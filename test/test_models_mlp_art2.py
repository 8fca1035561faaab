"""MLP-ART2 on a synthetic invariant-recognition task, and with a second teacher (SOM)."""
import numpy as np
import pytest

from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.mlp_art2 import MLPART2
from uhlm_ros.models.teacher import SOMTeacher, Teacher

N_FAMILIES = 4
WIDTH = 16


def families(seed, per_family=30, noise=0.02):
    """Cosine prototypes 90 degrees apart, each seen under circular shifts of -1..1 and noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(WIDTH)
    protos = [0.5 + 0.5 * np.cos(2 * np.pi * (t / WIDTH + f / N_FAMILIES))
              for f in range(N_FAMILIES)]
    labels = rng.permutation(np.repeat(np.arange(N_FAMILIES), per_family))
    xs = np.array([np.roll(protos[f], rng.integers(-1, 2)) + rng.normal(0.0, noise, WIDTH)
                   for f in labels])
    return np.clip(xs, 0.0, 1.0), labels


def spread(outputs, labels):
    """Mean distance of each pattern's output to its family's mean output."""
    return np.mean([np.linalg.norm(outputs[labels == f] - outputs[labels == f].mean(0),
                                   axis=1).mean() for f in range(N_FAMILIES)])


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_invariant_recognition_task(seed):
    xs, labels = families(seed)
    model = MLPART2(WIDTH, 4, hidden=(8,), vigilance=0.012, rate=0.5, iterations=1, jitter=4.0,
                    seed=seed)
    before = spread(model.transform(xs), labels)
    previous = None
    for epoch in range(3):
        model.fit(xs)
        assign = model.predict(xs)
        stability = np.nan if previous is None else np.mean(assign == previous)
        previous = assign
    family_purity = np.mean([np.mean(assign[labels == f] == np.bincount(assign[labels == f])
                                     .argmax()) for f in range(N_FAMILIES)])
    cluster_purity = sum(np.bincount(labels[assign == c]).max()
                         for c in np.unique(assign)) / len(assign)
    after = spread(model.transform(xs), labels)
    print('seed %d: %d clusters for %d families, family purity %.2f, cluster purity %.2f, '
          'stability over the last epoch %.2f, within-family spread %.4f -> %.4f'
          % (seed, model.n_clusters_, N_FAMILIES, family_purity, cluster_purity, stability,
             before, after))
    assert N_FAMILIES <= model.n_clusters_ <= 2 * N_FAMILIES
    assert cluster_purity >= 0.8          # a cluster holds (mostly) one family
    assert family_purity >= 0.6           # most of a family lands in one cluster
    assert stability >= 0.9               # assignments settle
    assert after < before                 # EBP pulls a family's outputs together


def test_literal_init_collapses_everything_into_one_cluster():
    xs, _ = families(0)
    model = MLPART2(WIDTH, 4, hidden=(8,), vigilance=0.012, init='literal', seed=0).fit(xs)
    assert model.n_clusters_ == 1


def test_ebp_only_when_captured():
    model = MLPART2(3, 2, hidden=(3,), vigilance=0.0, seed=0)
    w = [p.copy() for p in model.mlp_.weights_]
    out = model.partial_fit([0.1, 0.5, 0.9])
    assert out.created and out.target is None
    assert all(np.array_equal(a, b) for a, b in zip(w, model.mlp_.weights_))
    out = model.partial_fit([0.9, 0.5, 0.1])             # vigilance 0: a new cluster again
    assert out.created and model.n_clusters_ == 2
    model2 = MLPART2(3, 2, hidden=(3,), vigilance=1.0, seed=0)
    model2.partial_fit([0.1, 0.5, 0.9])
    out = model2.partial_fit([0.9, 0.5, 0.1])
    assert not out.created and out.target is not None
    assert not all(np.array_equal(a, b) for a, b in zip(w, model2.mlp_.weights_))


def test_runs_with_a_som_teacher():
    xs, labels = families(0)
    som = SOMTeacher(4, n_units=6, rate=0.3, neighbourhood=0.5)
    assert isinstance(som, Teacher) and isinstance(ART2(4), Teacher)
    model = MLPART2(WIDTH, 4, hidden=(8,), jitter=4.0, teacher=som, seed=0)
    model.fit(xs, epochs=2)
    assign = model.predict(xs)
    assert som.n_clusters_ == 0                          # the given teacher is not mutated
    assert model.n_clusters_ == 6 and set(assign) <= set(range(6))
    assert model.teacher_.counts_.sum() == 2 * len(xs) - 6 + 6


def test_som_teacher_update_by_hand():
    som = SOMTeacher(1, n_units=3, rate=0.5, neighbourhood=1.0)
    for v in (0.0, 1.0, 2.0):
        assert som.present([v]).created
    out = som.present([0.2])                             # winner 0, h = exp(-u^2 / 2)
    h = np.exp(-np.array([0.0, 1.0, 4.0]) / 2.0)
    expected = np.array([0.0, 1.0, 2.0]) + 0.5 * h * (0.2 - np.array([0.0, 1.0, 2.0]))
    assert out.cluster == 0 and not out.created
    np.testing.assert_allclose(som.cluster_centers_[:, 0], expected)
    np.testing.assert_allclose(out.target, [expected[0]])


def test_bad_arguments():
    with pytest.raises(ValueError):
        MLPART2(3, 2, teacher=object())
    with pytest.raises(ValueError):
        MLPART2(3, 2, teacher=ART2(5))
    with pytest.raises(ValueError):
        MLPART2(3, 2, vigilance=-1)
    with pytest.raises(ValueError):
        MLPART2(3, 2).fit([[0.1, 0.2]])
    with pytest.raises(ValueError):
        SOMTeacher(2, rate=1.5)
