"""MLP-ART2 on transformed digits (experiments.invariance): the stream, metrics, a tiny run."""
import csv
import subprocess
import sys

import numpy as np
import pytest

from uhlm_ros.experiments import invariance as inv


def dot(row, col, value=1.0):
    image = np.zeros((8, 8))
    image[row, col] = value
    return image


def test_shift_moves_a_pixel_by_one_and_drops_what_leaves_the_image():
    image = dot(3, 4)
    assert np.array_equal(inv.shift(image, 1, 0), dot(4, 4))
    assert np.array_equal(inv.shift(image, 0, -1), dot(3, 3))
    assert np.array_equal(inv.shift(image, -1, 1), dot(2, 5))
    assert np.array_equal(inv.shift(image, 0, 0), image)
    assert not inv.shift(dot(7, 0), 1, 0).any()          # shifted out: zeros come in


def test_rotate_quarter_turns_and_identity():
    rng = np.random.default_rng(0)
    image = rng.uniform(size=(8, 8))
    assert np.allclose(inv.rotate(image, 0.0), image)
    assert np.allclose(inv.rotate(image, 90.0), np.rot90(image))
    assert np.allclose(inv.rotate(image, -90.0), np.rot90(image, -1))
    small = inv.rotate(image, 10.0)
    assert small.shape == (8, 8) and 0.0 < np.abs(small - image).mean() < 0.5


def test_transform_without_rotation_or_noise_is_one_of_the_nine_shifts():
    image = dot(3, 4)
    rng = np.random.default_rng(1)
    shifts = {(dy, dx): inv.shift(image, dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)}
    seen = set()
    for _ in range(60):
        out = inv.transform(image, rng, max_rotation=0.0, noise=0.0)
        match = [k for k, v in shifts.items() if np.array_equal(out, v)]
        assert len(match) == 1
        seen.add(match[0])
    assert len(seen) == 9                                # every shift of -1..1 x -1..1 occurs
    identity = inv.transform(image, rng, max_shift=0, max_rotation=0.0, noise=0.0)
    assert np.array_equal(identity, image)


def test_transformations_are_deterministic_per_seed():
    rng = np.random.default_rng(5)
    images = rng.uniform(size=(30, 8, 8))
    labels = np.arange(30) % 10
    pool = np.arange(30)
    a = inv.make_run(images, labels, pool, seed=7, n_images=12, copies=2)
    b = inv.make_run(images, labels, pool, seed=7, n_images=12, copies=2)
    c = inv.make_run(images, labels, pool, seed=8, n_images=12, copies=2)
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    assert not np.array_equal(a['stream'], c['stream'])
    assert a['stream'].shape == (24, 64) and a['copy_a'].shape == (12, 64)
    assert not np.array_equal(a['copy_a'], a['copy_b'])  # two fresh copies of each image
    assert np.array_equal(np.sort(a['stream_labels']), np.sort(np.repeat(a['labels'], 2)))
    assert a['stream'].min() >= 0.0 and a['stream'].max() <= 1.0
    one = inv.transformed(images[:3], np.random.default_rng(3))
    assert np.array_equal(one, inv.transformed(images[:3], np.random.default_rng(3)))


def test_split_is_disjoint_and_covers_every_image():
    split = inv.split_indices(1797)
    tune, held = split['tuning'], split['held-out']
    assert len(tune) == 599 and len(held) == 1198
    assert not set(tune) & set(held)
    assert np.array_equal(np.sort(np.concatenate([tune, held])), np.arange(1797))


TRUE = [0, 0, 0, 1, 1, 1]
PRED = [0, 0, 1, 1, 2, 2]


def test_purity_by_hand():
    # clusters {0, 0} -> 2, {0, 1} -> 1, {1, 1} -> 2: 5 of 6 items are in their majority
    assert inv.purity(TRUE, PRED) == pytest.approx(5 / 6)
    assert inv.purity(TRUE, [7, 7, 7, 3, 3, 3]) == 1.0  # cluster names do not matter
    assert inv.purity([0, 0, 1, 2], [5, 5, 5, 5]) == 0.5  # one cluster: the largest class
    assert inv.purity(TRUE, list(range(6))) == 1.0      # singletons are pure
    with pytest.raises(ValueError):
        inv.purity([0, 1], [0])


def test_stability_by_hand():
    assert inv.stability([0, 1, 2, 3], [0, 1, 3, 3]) == 0.75
    assert inv.stability([4, 4], [4, 4]) == 1.0
    assert inv.stability([0, 1], [1, 0]) == 0.0         # the same model: names matter here
    with pytest.raises(ValueError):
        inv.stability([0, 1], [0])


def test_adjusted_rand_by_hand():
    pytest.importorskip('sklearn')
    # pairs together in both: 1 (rows 0,1) + 1 (rows 4,5) = 2; rows 3 + 3 pairs = 6 same-class
    # pairs; columns 1 + 1 + 1 = 3 same-cluster pairs; 15 pairs in all. Expected 6 * 3 / 15 =
    # 1.2, maximum (6 + 3) / 2 = 4.5: ARI = (2 - 1.2) / (4.5 - 1.2) = 8 / 33.
    assert inv.adjusted_rand(TRUE, PRED) == pytest.approx(8 / 33)
    assert inv.adjusted_rand(TRUE, [7, 7, 7, 3, 3, 3]) == pytest.approx(1.0)


def test_summary_pairs_the_seeds():
    results = {}
    for seed in range(4):
        for method, base in (('mlp_art2', 0.2), ('art2', 0.1), ('kmeans', 0.2)):
            results[(method, seed)] = dict(ari=base + 0.01 * seed, purity=0.5, clusters=10.0,
                                           stability=0.5 + (0.1 if method == 'art2' else 0))
    means, diffs = inv.summarise(results)
    assert means[('art2', 'ari')][0] == pytest.approx(0.115)
    assert diffs[('art2', 'ari')]['mean'] == pytest.approx(0.1)
    assert inv.verdict(diffs[('art2', 'ari')]) == 'higher'       # constant +0.1: interval 0 wide
    assert inv.verdict(diffs[('art2', 'stability')]) == 'lower'
    assert inv.verdict(diffs[('kmeans', 'purity')]) == 'no difference'
    assert inv.claim_verdict(diffs).startswith('Supported')
    table = inv.markdown_table(means, diffs, {'mlp_art2': 0.01, 'art2': 2.0, 'kmeans': 40})
    assert table.count('\n') == 6 and 'k = 40' in table


def test_matched_picks_the_nearest_number_of_clusters():
    rows = [dict(method='mlp_art2', param=0.01, clusters=13.0),
            dict(method='mlp_art2', param=0.02, clusters=3.0),
            dict(method='art2', param=2.0, clusters=90.0),
            dict(method='art2', param=2.4, clusters=16.0),
            dict(method='art2', param=2.6, clusters=8.0),
            dict(method='kmeans', param=10, clusters=10.0),
            dict(method='kmeans', param=15, clusters=15.0)]
    chosen = {'mlp_art2': 0.01, 'art2': 2.0, 'kmeans': 10}
    assert inv.matched(chosen, rows) == {'mlp_art2': 0.01, 'art2': 2.4, 'kmeans': 15}
    assert chosen['art2'] == 2.0                                # a new dict


def test_the_module_imports_without_sklearn_and_names_the_extra(monkeypatch, capsys):
    code = 'import sys, uhlm_ros.experiments.invariance; print("sklearn" in sys.modules)'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.stdout.strip() == 'False', out.stderr
    monkeypatch.setitem(sys.modules, 'sklearn.datasets', None)     # import fails
    assert inv.main(['--seeds', '2', '--out', 'unused']) == 2
    assert capsys.readouterr().err.strip() == \
        'invariance: scikit-learn is not installed: pip install .[images]'


def test_a_tiny_study_end_to_end(tmp_path, capsys):
    pytest.importorskip('sklearn')
    argv = ['--seeds', '2', '--tuning-seeds', '1', '--images', '20', '--copies', '2',
            '--out', str(tmp_path), '--no-plot']
    assert inv.main(argv) == 0
    printed = capsys.readouterr().out
    assert '| adjusted Rand index |' in printed and 'MLP-ART2 - ART-2' in printed
    with open(tmp_path / 'runs.csv') as f:
        rows = list(csv.DictReader(f))
    assert sorted((r['method'], r['seed']) for r in rows) == \
        sorted((m, str(s)) for m in inv.METHODS for s in (0, 1))
    for r in rows:
        assert -1.0 <= float(r['ari']) <= 1.0
        assert 0.0 < float(r['purity']) <= 1.0 and 0.0 <= float(r['stability']) <= 1.0
        assert 1 <= float(r['clusters']) <= 40
    with open(tmp_path / 'tuning.csv') as f:
        tuning = list(csv.DictReader(f))
    assert sum(int(r['chosen']) for r in tuning) == 3           # one per method
    assert (tmp_path / 'summary.csv').exists()
    assert inv.main(argv) == 0                                  # the same seeds: the same rows
    with open(tmp_path / 'runs.csv') as f:
        again = list(csv.DictReader(f))
    strip = [{k: v for k, v in r.items() if k != 'wall_time'} for r in rows]
    assert strip == [{k: v for k, v in r.items() if k != 'wall_time'} for r in again]
