"""``random``: no learning; a seeded uniformly random action in the model zone (a floor)."""
import numpy as np

from uhlm_ros.learners import register
from uhlm_ros.learners.base import Learner, N_OUTPUTS


@register('random', 'no learning: a seeded uniformly random action in the model zone (a floor)')
class RandomLearner(Learner):
    """Uniform random outputs from a seeded Generator."""

    learns = False

    def __init__(self, seed=None):
        self._store_params(locals())
        self._init_state()

    def _init_state(self):
        self.rng_ = np.random.default_rng(self.seed)

    def predict(self, x):
        return self.rng_.random(N_OUTPUTS)
