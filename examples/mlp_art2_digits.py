"""MLP-ART2 on real images: scikit-learn's digits under shifts, rotations and noise.

Runs ``uhlm_ros.experiments.invariance`` (docs/results.md, "MLP-ART2 on real images"): MLP-ART2,
ART-2 alone and online k-means, each tuned on a tuning split, compared paired over held-out
seeds. scikit-learn is an optional extra (``pip install .[images]``): without it the script
prints one line and exits 0.

    .venv/bin/python examples/mlp_art2_digits.py [--seeds 10] [--images 300] [--copies 3]
        [--mlp NAME=VALUE ...] [--tune-only] [--out results/invariance]
"""
import importlib.util
import sys

from uhlm_ros.experiments import invariance


def main(argv=None):
    if importlib.util.find_spec('sklearn') is None:
        print('mlp_art2_digits: %s; nothing to do' % invariance.SKLEARN_MISSING)
        return 0
    return invariance.main(argv)


if __name__ == '__main__':
    sys.exit(main())
