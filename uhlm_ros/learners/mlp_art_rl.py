"""``mlp_art_rl``: the paper's literal MLP-ART-RL (section III.B), unchanged.

See :mod:`uhlm_ros.models.mlp_art_rl` for the procedure. It does not learn to navigate (the
README and docs/results.md say why); it stays selectable so that finding stays reproducible.
"""
from uhlm_ros.learners import register
from uhlm_ros.learners.paper import MLP_DOCS, ModelLearner
from uhlm_ros.models import MLPARTRL


@register('mlp_art_rl', 'MLP-ART-RL (section III.B pseudo-code), the paper\'s model')
class MLPARTRLLearner(ModelLearner):
    """The literal MLP-ART-RL."""

    MODEL = MLPARTRL
    PARAMS = {k: MLP_DOCS[k] for k in (
        'hidden', 'vigilance', 'rate', 'iterations', 'ebpp', 'k', 'sigma', 'clip', 'init',
        'jitter', 'presynaptic', 'bias', 'max_clusters')}

    def __init__(self, hidden=(10,), vigilance=0.01, rate=0.5, iterations=1,
                 ebpp='gaussian-signed', k=1.0, sigma=0.2, clip=0.05, init='jitter',
                 jitter=0.5, presynaptic='output', bias=True, max_clusters=None, seed=None):
        self._store_params(locals())
        self._init_state()
