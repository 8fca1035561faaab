"""A small, self-explaining demo of the model library (no ROS needed): `uhlm-demo`."""
import numpy as np

from uhlm_ros.models import MLPART2, MLPARTRL


def _families(rng, n_families=4, per_family=25, width=16):
    t = np.arange(width)
    protos = [0.5 + 0.5 * np.cos(2 * np.pi * (t / width + f / n_families))
              for f in range(n_families)]
    labels = rng.permutation(np.repeat(np.arange(n_families), per_family))
    xs = [np.roll(protos[f], rng.integers(-1, 2)) + rng.normal(0, 0.02, width) for f in labels]
    return np.clip(np.array(xs), 0.0, 1.0), labels


def demo_mlp_art2(seed=0):
    """MLP-ART2 clustering shifted, noisy variants of four cosine prototypes."""
    rng = np.random.default_rng(seed)
    xs, labels = _families(rng)
    print('MLP-ART2 (paper III.A): %d patterns, 4 families (cosines 90 degrees apart) under '
          'circular shifts of -1..+1 and noise' % len(xs))
    model = MLPART2(16, 4, hidden=(8,), vigilance=0.012, rate=0.5, jitter=4.0, seed=seed)
    for epoch in range(3):
        model.fit(xs)
        print('  epoch %d: %d ART-2 clusters' % (epoch + 1, model.n_clusters_))
    assign = model.predict(xs)
    for f in range(4):
        counts = np.bincount(assign[labels == f], minlength=model.n_clusters_)
        print('  family %d -> clusters %s' % (f, {int(c): int(n) for c, n in enumerate(counts)
                                                  if n}))


def demo_mlp_art_rl(seed=0):
    """MLP-ART-RL stepping with a toy critic that looks at the next input's first feature."""
    rng = np.random.default_rng(seed)
    print('\nMLP-ART-RL (paper III.B): 15 inputs, 4 outputs; toy critic: after each action the '
          'next input x decides, +1 if x[0] > 0.7 ("closer to target"), -1 if x[0] < 0.3, else 0')
    model = MLPARTRL(n_inputs=15, n_outputs=4, hidden=(10,), vigilance=0.01, rate=0.5,
                     iterations=1, seed=seed)
    previous = None
    for step in range(16):
        x = rng.uniform(0.0, 1.0, 15)
        y = model.predict(x)
        if previous is not None:
            # the award judges the PREVIOUS step's action (the paper's delay note)
            px, py = previous
            action = int(np.argmax(py))
            award = 1 if x[0] > 0.7 else (-1 if x[0] < 0.3 else 0)
            info = model.learn(px, award, y=py)
            print('  step %2d: action %d award %+d -> %-15s cluster %2d trained %-5s r=%.4f '
                  'clusters=%d' % (step, action, award, info.branch, info.cluster,
                                   info.trained, info.vigilance, model.n_clusters_))
        previous = (x, y)
    print('  cluster awards: %s' % model.cluster_awards_.tolist())


def main():
    """Run both demos."""
    demo_mlp_art2()
    demo_mlp_art_rl()


if __name__ == '__main__':
    main()
