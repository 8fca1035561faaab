"""MLP-ART2 on real images: does the MLP make ART-2's recognition invariant (paper III.A)?

The paper says MLP-ART2 "provides the invariant recognition of images" in sequences of visual
images. Its image sequences (its references 7-9) are not available: this study (a departure:
other images) tests the claim on scikit-learn's bundled digits (8x8, 1797 images, no download),
pixels 0..16 divided by 16 to [0, 1] for every method (inputs of the size the MLP's sigmoid
units are built for, and one scale for every method). In the stream every image appears
several times under small random transformations (a rotation of up to 15 degrees, an integer
shift of -1..1 pixel along each axis, additive Gaussian noise), learned online, one
presentation at a time, by three clusterers:

* ``mlp_art2``: :class:`~uhlm_ros.models.mlp_art2.MLPART2` on the pixels scaled to [0, 1];
* ``art2``: :class:`~uhlm_ros.models.art2.ART2` alone on the same scaled pixels;
* ``kmeans``: scikit-learn's ``MiniBatchKMeans.partial_fit`` on small batches in stream order.

Each has one parameter (vigilance R, or the number of clusters k), chosen on a tuning split
(images and seeds the held-out split never uses) by the mean adjusted Rand index, then measured
on the held-out split over seeds 0..9, the same stream for every method at a seed (a paired
design). After its stream a clusterer is frozen and assigns two fresh transformed copies of
every image of the run: ARI and purity against the digit labels are over both copies, stability
is the fraction of images whose two copies land in the same cluster.

Departures from III.A, each also named where the code makes it: the MLP's initial weights are
(1 + U(-jitter, jitter)) / n, not exactly 1/n (step 1; the literal init is degenerate); its
units have biases and EBP uses the presynaptic output (the models' defaults, docs/learners.md);
R is one fixed value chosen on the tuning split, where the paper adapts it by heuristics it does
not give. Not in the paper at all: how recognition is measured (the frozen assignment above).

The transforms, purity and stability are numpy only; scikit-learn (the data, ARI, k-means) is
imported when needed (``pip install .[images]``).

    python -m uhlm_ros.experiments.invariance [--seeds 10] [--images 300] [--out DIR]
"""
import argparse
import csv
import math
import os
import sys
import time

import numpy as np

from uhlm_ros.experiments.stats import fmt_ci, mean_ci, paired_comparison
from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.mlp_art2 import MLPART2

SKLEARN_MISSING = 'scikit-learn is not installed: pip install .[images]'
METHODS = ('mlp_art2', 'art2', 'kmeans')
METRICS = ('ari', 'purity', 'clusters', 'stability')
HELD_OUT_SEEDS = tuple(range(10))
TUNING_SEEDS = tuple(range(100, 103))       # disjoint from the held-out seeds, as in tune.py
SPLIT_SEED = 12345                          # fixed permutation of the 1797 images into splits
TUNING_FRACTION = 1.0 / 3.0
# The candidates of each method's one parameter (scanned on the tuning split only). The paper
# "used different heuristics for calculation of this parameter and adaptation of it" (III.A),
# without giving them: here R is one fixed value per method (a departure), the best on tuning.
GRIDS = {
    'mlp_art2': tuple(float(v) for v in np.round(np.geomspace(0.0005, 0.5, 31), 6)),
    'art2': tuple(float(v) for v in np.round(np.arange(1.0, 3.51, 0.1), 2)),
    'kmeans': (5, 10, 15, 20, 30, 40, 50, 60, 75, 100, 150, 200, 300),
}
# MLP-ART2's fixed architecture and learning parameters (not tuned: only R is): 64-16-8, one
# EBP iteration per captured pattern (III.A step 5: "there may be only one iteration"), the
# jitter of test/test_models_mlp_art2.py. --mlp NAME=VALUE changes them.
MLP_PARAMS = dict(n_outputs=8, hidden=(16,), rate=0.5, iterations=1, init='jitter', jitter=4.0)
KMEANS_BATCH = 10


class SklearnMissing(ImportError):
    """scikit-learn is needed (data, ARI, k-means) and is not installed."""


def _sklearn(module):
    """Import a scikit-learn module, or raise SklearnMissing with the one-line hint."""
    try:
        import sklearn.cluster
        import sklearn.datasets
        import sklearn.metrics
    except ImportError as exc:
        raise SklearnMissing(SKLEARN_MISSING) from exc
    return {'sklearn.cluster': sklearn.cluster, 'sklearn.datasets': sklearn.datasets,
            'sklearn.metrics': sklearn.metrics}[module]


# -- the transformations (numpy only) ------------------------------------------------------
def shift(image, dy, dx):
    """The image moved by (dy, dx) whole pixels (down, right), zeros shifted in."""
    image = np.asarray(image, dtype=np.float64)
    out = np.zeros_like(image)
    h, w = image.shape
    dy, dx = int(dy), int(dx)
    if abs(dy) >= h or abs(dx) >= w:
        return out
    out[max(dy, 0):h + min(dy, 0), max(dx, 0):w + min(dx, 0)] = \
        image[max(-dy, 0):h + min(-dy, 0), max(-dx, 0):w + min(-dx, 0)]
    return out


def rotate(image, degrees):
    """The image rotated by `degrees` (counter-clockwise as displayed) about its centre.

    Bilinear interpolation; source points outside the image read as 0.
    """
    image = np.asarray(image, dtype=np.float64)
    h, w = image.shape
    cy, cx = (h - 1) / 2.0, (w - 1) / 2.0
    t = math.radians(degrees)
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    y, x = rows - cy, cols - cx
    # inverse map: the output pixel at (y, x) reads the source at R(-t) (x, y), rows down
    sx = math.cos(t) * x - math.sin(t) * y + cx
    sy = math.sin(t) * x + math.cos(t) * y + cy
    y0, x0 = np.floor(sy).astype(int), np.floor(sx).astype(int)
    fy, fx = sy - y0, sx - x0
    padded = np.zeros((h + 2, w + 2))
    padded[1:-1, 1:-1] = image

    def at(r, c):
        inside = (r >= -1) & (r <= h) & (c >= -1) & (c <= w)
        return np.where(inside, padded[np.clip(r + 1, 0, h + 1), np.clip(c + 1, 0, w + 1)],
                        0.0)
    return ((1 - fy) * (1 - fx) * at(y0, x0) + (1 - fy) * fx * at(y0, x0 + 1)
            + fy * (1 - fx) * at(y0 + 1, x0) + fy * fx * at(y0 + 1, x0 + 1))


def transform(image, rng, max_shift=1, max_rotation=15.0, noise=0.05):
    """One random transformation of an image in [0, 1]: rotate, shift, add noise, clip.

    Rotation uniform in [-max_rotation, max_rotation] degrees, shifts independent integers in
    [-max_shift, max_shift], noise N(0, noise^2) per pixel; draws come from `rng` in that order.
    """
    angle = rng.uniform(-max_rotation, max_rotation)
    dy, dx = rng.integers(-max_shift, max_shift + 1, size=2)
    out = shift(rotate(image, angle), dy, dx)
    out += rng.normal(0.0, noise, size=out.shape)
    return np.clip(out, 0.0, 1.0)


def transformed(images, rng, **kwargs):
    """(n, h*w) array: one transformation of each (h, w) image, in order."""
    return np.array([transform(im, rng, **kwargs).ravel() for im in images])


# -- metrics ---------------------------------------------------------------------------------
def purity(labels_true, labels_pred):
    """Fraction of items whose true label is the majority label of their predicted cluster."""
    labels_true = np.asarray(labels_true)
    labels_pred = np.asarray(labels_pred)
    if labels_true.shape != labels_pred.shape or labels_true.ndim != 1:
        raise ValueError('purity needs two label vectors of the same length')
    if labels_true.size == 0:
        return math.nan
    total = 0
    for c in np.unique(labels_pred):
        _, counts = np.unique(labels_true[labels_pred == c], return_counts=True)
        total += counts.max()
    return total / labels_true.size


def stability(pred_a, pred_b):
    """Fraction of items whose two transformed copies got the same predicted cluster."""
    pred_a, pred_b = np.asarray(pred_a), np.asarray(pred_b)
    if pred_a.shape != pred_b.shape or pred_a.ndim != 1:
        raise ValueError('stability needs two label vectors of the same length')
    return float(np.mean(pred_a == pred_b)) if pred_a.size else math.nan


def adjusted_rand(labels_true, labels_pred):
    """scikit-learn's adjusted Rand index."""
    return float(_sklearn('sklearn.metrics').adjusted_rand_score(labels_true, labels_pred))


# -- data and streams ------------------------------------------------------------------------
def load_digits():
    """(images (1797, 8, 8) scaled from 0..16 to [0, 1], labels (1797,))."""
    digits = _sklearn('sklearn.datasets').load_digits()
    return digits.images / 16.0, digits.target.astype(np.int64)


def split_indices(n, tuning_fraction=TUNING_FRACTION, seed=SPLIT_SEED):
    """{'tuning': ..., 'held-out': ...}: disjoint image indices from one fixed permutation."""
    order = np.random.default_rng(seed).permutation(n)
    cut = int(round(n * tuning_fraction))
    return {'tuning': np.sort(order[:cut]), 'held-out': np.sort(order[cut:])}


def make_run(images, labels, pool, seed, n_images=300, copies=3, **kwargs):
    """The stream of one run and its evaluation copies, all from one Generator(seed).

    `n_images` images drawn from `pool` without replacement; the stream presents each
    `copies` times under fresh transformations, in a random order; then two more fresh
    copies of each image (A, B) for the frozen evaluation. Returns a dict of arrays.
    """
    rng = np.random.default_rng(seed)
    chosen = rng.choice(pool, size=min(n_images, len(pool)), replace=False)
    order = rng.permutation(np.repeat(np.arange(len(chosen)), copies))
    stream = transformed(images[chosen[order]], rng, **kwargs)
    copy_a = transformed(images[chosen], rng, **kwargs)
    copy_b = transformed(images[chosen], rng, **kwargs)
    return dict(index=chosen, stream=stream, stream_labels=labels[chosen[order]],
                labels=labels[chosen], copy_a=copy_a, copy_b=copy_b)


# -- the three online clusterers ---------------------------------------------------------------
class OnlineART2:
    """ART-2 alone on the pixels: ``present`` each pattern; frozen nearest-centre assignment.

    ``present`` returns a TeacherOutcome (the cluster captured or created, and the EBP target
    that only MLP-ART2 uses); the evaluation assigns with ``assign`` and changes nothing.
    """

    def __init__(self, n_features, vigilance, seed=None):
        self.model = ART2(n_features, vigilance=vigilance)

    def learn(self, stream):
        for x in stream:
            self.model.present(x)
        return self

    def predict(self, patterns):
        return np.array([self.model.assign(x) for x in patterns], dtype=np.int64)

    @property
    def n_clusters(self):
        return self.model.n_clusters_


class OnlineMLPART2(OnlineART2):
    """MLP-ART2 (III.A steps 1-6): ``partial_fit`` each pattern once, in stream order."""

    def __init__(self, n_features, vigilance, seed=None):
        # III.A step 1 says the weights are 1/n: that init is degenerate (every unit of a layer
        # stays identical), so init='jitter', (1 + U(-jitter, jitter)) / n (a departure). The
        # units' biases and EBP's presynaptic output (not the paper's x'_i) are the MLP's
        # defaults (departures, docs/learners.md). Step 6: one pass over the stream.
        self.model = MLPART2(n_features, vigilance=vigilance, seed=seed, **MLP_PARAMS)

    def learn(self, stream):
        for x in stream:
            self.model.partial_fit(x)
        return self

    def predict(self, patterns):
        return np.asarray(self.model.predict(patterns), dtype=np.int64)


class OnlineKMeans:
    """MiniBatchKMeans.partial_fit on consecutive batches of the stream (k fixed)."""

    def __init__(self, n_features, k, seed=None, batch=KMEANS_BATCH):
        cluster = _sklearn('sklearn.cluster')
        self.k, self.batch = int(k), int(batch)
        self.model = cluster.MiniBatchKMeans(n_clusters=self.k, random_state=seed,
                                             n_init=1, batch_size=self.batch)

    def learn(self, stream):
        # partial_fit initialises its centres on its first batch, which needs >= k samples:
        # the first batch is max(batch, k) patterns, the rest `batch` each
        start = max(self.batch, self.k)
        self.model.partial_fit(stream[:start])
        for i in range(start, len(stream), self.batch):
            self.model.partial_fit(stream[i:i + self.batch])
        return self

    def predict(self, patterns):
        return np.asarray(self.model.predict(patterns), dtype=np.int64)

    @property
    def n_clusters(self):
        return self.k


CLUSTERERS = {'mlp_art2': OnlineMLPART2, 'art2': OnlineART2, 'kmeans': OnlineKMeans}


def evaluate(method, param, run, seed):
    """Learn the run's stream with one clusterer; return its metrics (a dict) on A and B."""
    clusterer = CLUSTERERS[method](run['stream'].shape[1], param, seed=seed)
    t0 = time.perf_counter()
    clusterer.learn(run['stream'])
    pred_a, pred_b = clusterer.predict(run['copy_a']), clusterer.predict(run['copy_b'])
    labels = np.concatenate([run['labels'], run['labels']])
    pred = np.concatenate([pred_a, pred_b])
    return dict(ari=adjusted_rand(labels, pred), purity=purity(labels, pred),
                clusters=float(clusterer.n_clusters), stability=stability(pred_a, pred_b),
                wall_time=time.perf_counter() - t0)


# -- tuning and the paired study ---------------------------------------------------------------
def runs_of(images, labels, pool, seeds, n_images, copies, transform_args):
    """{seed: make_run(...)} for every seed (each stream built once, shared by the methods)."""
    return {s: make_run(images, labels, pool, s, n_images, copies, **transform_args)
            for s in seeds}


def usable_grid(method, grid, runs):
    """The candidates that every run can take: k-means needs k <= the patterns of a stream."""
    if method != 'kmeans':
        return tuple(grid)
    most = min(len(run['stream']) for run in runs.values())
    return tuple(k for k in grid if k <= most)


def tune(runs, grids=None, methods=METHODS, progress=None):
    """Score every candidate of every method on the tuning runs.

    Returns ({method: chosen parameter}, rows): the chosen parameter has the highest mean ARI
    over the runs (the first of equals); rows hold the mean of every metric per candidate.
    """
    grids = GRIDS if grids is None else grids
    chosen, rows = {}, []
    for method in methods:
        best = None
        for param in usable_grid(method, grids[method], runs):
            results = [evaluate(method, param, run, seed) for seed, run in sorted(runs.items())]
            row = dict(method=method, param=param)
            row.update({m: float(np.mean([r[m] for r in results]))
                        for m in METRICS + ('wall_time',)})
            rows.append(row)
            if best is None or row['ari'] > best['ari']:
                best = row
            if progress:
                progress(row)
        chosen[method] = best['param']
    return chosen, rows


def matched(chosen, rows, target='mlp_art2'):
    """`chosen` with every other method's parameter replaced by its tuning candidate whose mean
    number of clusters is nearest `target`'s (the first of equals): a comparison at an equal
    number of clusters, where stability is not bought by merging clusters."""
    goal = [r['clusters'] for r in rows if r['method'] == target and r['param'] == chosen[target]]
    out = dict(chosen)
    for method in chosen:
        if method != target:
            cands = [r for r in rows if r['method'] == method]
            out[method] = min(cands, key=lambda r: abs(r['clusters'] - goal[0]))['param']
    return out


def study(runs, chosen, methods=METHODS, progress=None):
    """{(method, seed): metrics} on the held-out runs with each method's chosen parameter."""
    out = {}
    for seed, run in sorted(runs.items()):
        for method in methods:
            out[(method, seed)] = evaluate(method, chosen[method], run, seed)
            if progress:
                progress(method, seed, out[(method, seed)])
    return out


def summarise(results, methods=METHODS, baseline='mlp_art2'):
    """Means with t 95% intervals per method and metric, and paired differences of
    `baseline` minus each other method (stats.paired_comparison, over the shared seeds)."""
    seeds = sorted({s for _, s in results})
    means, diffs = {}, {}
    for metric in METRICS:
        per = {m: {s: results[(m, s)][metric] for s in seeds if (m, s) in results}
               for m in methods}
        for m in methods:
            means[(m, metric)] = mean_ci(per[m].values())
        for m in methods:
            if m != baseline:
                diffs[(m, metric)] = paired_comparison(per[baseline], per[m])
    return means, diffs


LABELS = {'mlp_art2': 'MLP-ART2', 'art2': 'ART-2', 'kmeans': 'k-means',
          'ari': 'adjusted Rand index', 'purity': 'purity', 'clusters': 'clusters',
          'stability': 'stability'}
DIGITS = {'ari': 3, 'purity': 3, 'clusters': 1, 'stability': 3}


def verdict(comparison):
    """'higher' / 'lower' (the 95% interval of the difference excludes 0) or 'no difference'."""
    return {'a>b': 'higher', 'a<b': 'lower'}.get(comparison['verdict'], 'no difference')


PHRASES = {'higher': 'higher than', 'lower': 'lower than', 'no difference': 'not resolved from'}


def markdown_table(means, diffs, chosen, methods=METHODS, baseline='mlp_art2',
                   basis='tuned'):
    """The study's table: mean [95% CI] per method, paired differences baseline - other."""
    others = [m for m in methods if m != baseline]
    head = ['metric'] + [LABELS[m] for m in methods] + \
        ['%s - %s' % (LABELS[baseline], LABELS[m]) for m in others]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    lines.append('| parameter (%s) | ' % basis + ' | '.join(
        ('R = %g' if m != 'kmeans' else 'k = %g') % chosen[m] for m in methods) +
        ' |' + ' |' * len(others))
    for metric in METRICS:
        d = DIGITS[metric]
        cells = [fmt_ci(*means[(m, metric)][:3], digits=d) for m in methods]
        cells += [fmt_ci(diffs[(m, metric)]['mean'], diffs[(m, metric)]['low'],
                         diffs[(m, metric)]['high'], digits=d) for m in others]
        lines.append('| %s | %s |' % (LABELS[metric], ' | '.join(cells)))
    return '\n'.join(lines)


def claim_verdict(diffs, baseline='mlp_art2'):
    """One paragraph: the paper's claim judged by the paired 95% intervals.

    The claim (III.A: the MLP turns the pixels into "close to invariant" features, so ART-2
    recognises better through it) is judged against ART-2 alone on the same pixels, the direct
    ablation, by the ARI; stability and k-means are reported beside it.
    """
    def phrase(m, metric):
        c = diffs[(m, metric)]
        return '%s %s %s (%s)' % (LABELS[metric], PHRASES[verdict(c)], LABELS[m],
                                  fmt_ci(c['mean'], c['low'], c['high'], DIGITS[metric]))
    ari = verdict(diffs[('art2', 'ari')])
    head = {'higher': 'Supported: MLP-ART2 recognises the transformed digits better than '
                      'ART-2 alone',
            'lower': 'Not supported: MLP-ART2 recognises the transformed digits worse than '
                     'ART-2 alone',
            'no difference': 'Not shown: the ARI of MLP-ART2 and of ART-2 alone are not '
                             'resolved at 95%'}[ari]
    others = [m for m in METHODS if m != baseline and (m, 'ari') in diffs]
    parts = [phrase(m, metric) for m in others for metric in ('ari', 'stability')]
    return '%s (paired over %d seeds). %s: %s.' % (head, diffs[('art2', 'ari')]['n'],
                                                   LABELS[baseline], '; '.join(parts))


# -- output ------------------------------------------------------------------------------------
def _write_csv(path, header, rows):
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def write_outputs(out, results, chosen, tuning_rows, means, diffs, plot=True):
    """runs.csv (one row per method and held-out seed), tuning.csv, summary.csv and, with
    `plot`, tuning.png; returns the paths written."""
    os.makedirs(out, exist_ok=True)
    paths = [os.path.join(out, name) for name in ('runs.csv', 'tuning.csv', 'summary.csv')]
    _write_csv(paths[0], ('method', 'seed', 'param') + METRICS + ('wall_time',),
               [[m, s, chosen[m]] + [r[k] for k in METRICS + ('wall_time',)]
                for (m, s), r in sorted(results.items())])
    _write_csv(paths[1], ('method', 'param', 'chosen') + METRICS + ('wall_time',),
               [[r['method'], r['param'], int(r['param'] == chosen[r['method']])] +
                [r[k] for k in METRICS + ('wall_time',)] for r in tuning_rows])
    rows = [[m, metric, mean, low, high, n, '', '']
            for (m, metric), (mean, low, high, n) in sorted(means.items())]
    rows += [['mlp_art2-' + m, metric, c['mean'], c['low'], c['high'], c['n'], c['wilcoxon_p'],
              verdict(c)] for (m, metric), c in sorted(diffs.items())]
    _write_csv(paths[2], ('what', 'metric', 'mean', 'low', 'high', 'n', 'wilcoxon_p',
                          'verdict'), rows)
    if plot:
        paths.append(plot_tuning(tuning_rows, chosen, os.path.join(out, 'tuning.png')))
    return paths


def plot_tuning(rows, chosen, path):
    """ARI and stability against the number of clusters over each method's tuning grid."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(10, 4))
    FigureCanvasAgg(fig)
    for i, metric in enumerate(('ari', 'stability')):
        ax = fig.add_subplot(1, 2, i + 1)
        for method in METHODS:
            pts = sorted((r['clusters'], r[metric], r['param']) for r in rows
                         if r['method'] == method)
            if not pts:
                continue
            line, = ax.plot([p[0] for p in pts], [p[1] for p in pts], marker='.',
                            label=LABELS[method])
            best = [p for p in pts if p[2] == chosen[method]]
            ax.plot([p[0] for p in best], [p[1] for p in best], marker='o', ms=9,
                    mfc='none', color=line.get_color())
        ax.set_xscale('log')
        ax.set_xlabel('clusters (tuning split, mean over seeds)')
        ax.set_ylabel(LABELS[metric])
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle('Tuning grid; circles: the chosen parameter')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


# -- command line ------------------------------------------------------------------------------
def _mlp_option(text):
    import yaml
    name, sep, raw = text.partition('=')
    if not sep or name not in MLP_PARAMS:
        raise argparse.ArgumentTypeError('--mlp needs NAME=VALUE with NAME one of %s, got %r'
                                         % (', '.join(MLP_PARAMS), text))
    return name, yaml.safe_load(raw)


def build_parser():
    p = argparse.ArgumentParser(
        prog='python -m uhlm_ros.experiments.invariance',
        description='MLP-ART2, ART-2 and online k-means on a stream of transformed digits: '
                    'tune each on a tuning split, compare them paired on held-out seeds.')
    p.add_argument('--seeds', type=int, default=len(HELD_OUT_SEEDS),
                   help='held-out seeds 0..N-1 (default %(default)s)')
    p.add_argument('--tuning-seeds', type=int, default=len(TUNING_SEEDS),
                   help='tuning seeds 100..100+N-1 (default %(default)s)')
    p.add_argument('--images', type=int, default=300,
                   help='images per run, drawn from its split (default %(default)s)')
    p.add_argument('--copies', type=int, default=3,
                   help='transformed copies of each image in the stream (default %(default)s)')
    p.add_argument('--max-shift', type=int, default=1, help='pixels (default %(default)s)')
    p.add_argument('--max-rotation', type=float, default=15.0,
                   help='degrees (default %(default)s)')
    p.add_argument('--noise', type=float, default=0.05,
                   help='standard deviation of the additive noise on [0, 1] pixels '
                        '(default %(default)s)')
    p.add_argument('--mlp', type=_mlp_option, action='append', default=[],
                   metavar='NAME=VALUE',
                   help="an MLP-ART2 parameter other than R (%s), e.g. --mlp jitter=10; "
                        "repeatable" % ', '.join('%s=%s' % kv for kv in MLP_PARAMS.items()))
    p.add_argument('--match-clusters', action='store_true',
                   help="give ART-2 and k-means the tuning candidate whose number of clusters "
                        "is nearest MLP-ART2's (instead of their best ARI)")
    p.add_argument('--tune-only', action='store_true',
                   help='print the tuning grid and the chosen parameters, then stop')
    p.add_argument('--no-plot', action='store_true', help='no tuning.png')
    p.add_argument('--out', default=os.path.join('results', 'invariance'),
                   help='folder for the CSV files and the plot (default %(default)s)')
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    saved = dict(MLP_PARAMS)
    MLP_PARAMS.update(dict(args.mlp))
    try:
        return _main(args, t0)
    except SklearnMissing as exc:
        print('invariance: %s' % exc, file=sys.stderr)
        return 2
    finally:
        MLP_PARAMS.clear()
        MLP_PARAMS.update(saved)


def _main(args, t0):
    images, labels = load_digits()
    split = split_indices(len(images))
    transform_args = dict(max_shift=args.max_shift, max_rotation=args.max_rotation,
                          noise=args.noise)
    tuning_seeds = tuple(TUNING_SEEDS[0] + i for i in range(args.tuning_seeds))
    tuning_runs = runs_of(images, labels, split['tuning'], tuning_seeds, args.images,
                          args.copies, transform_args)
    chosen, tuning_rows = tune(tuning_runs)
    print('tuning split: %d images, seeds %s; MLP-ART2 %s' % (
        len(split['tuning']), ', '.join(map(str, tuning_seeds)),
        ', '.join('%s=%s' % kv for kv in MLP_PARAMS.items())))
    for method in METHODS:
        grid = usable_grid(method, GRIDS[method], tuning_runs)
        edge = ' (an end of the grid)' if chosen[method] in (grid[0], grid[-1]) else ''
        best = [r for r in tuning_rows if r['method'] == method and r['param'] == chosen[method]]
        print('  %s: chose %g%s, tuning ARI %.3f with %.1f clusters'
              % (LABELS[method], chosen[method], edge, best[0]['ari'], best[0]['clusters']))
    basis = 'tuned'
    if args.match_clusters:
        chosen = matched(chosen, tuning_rows)
        basis = "tuned; ART-2 and k-means at MLP-ART2's clusters"
        print('  matched to MLP-ART2\'s clusters: ART-2 %g, k-means %g'
              % (chosen['art2'], chosen['kmeans']))
    if args.tune_only:
        return 0
    held_runs = runs_of(images, labels, split['held-out'], tuple(range(args.seeds)),
                        args.images, args.copies, transform_args)
    results = study(held_runs, chosen)
    means, diffs = summarise(results)
    print()
    print('held-out split: %d images, seeds 0..%d, %d images x %d copies per stream'
          % (len(split['held-out']), args.seeds - 1, args.images, args.copies))
    print()
    print(markdown_table(means, diffs, chosen, basis=basis))
    print()
    print(claim_verdict(diffs))
    paths = write_outputs(args.out, results, chosen, tuning_rows, means, diffs,
                          plot=not args.no_plot)
    print()
    print('wrote %s; wall time %.0f s' % (', '.join(paths), time.perf_counter() - t0))
    return 0


if __name__ == '__main__':
    sys.exit(main())
