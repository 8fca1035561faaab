"""``mlp_rl``: the paper's MLP-RL (EBP/EBPP with the memory of the last awarded output)."""
from uhlm_ros.learners import register
from uhlm_ros.learners.paper import MLP_DOCS, ModelLearner
from uhlm_ros.models import MLPRL


@register('mlp_rl', 'MLP-RL: MLP with EBP/EBPP and the memory of the last awarded output')
class MLPRLLearner(ModelLearner):
    """MLP-RL, no ART."""

    MODEL = MLPRL
    PARAMS = {k: MLP_DOCS[k] for k in (
        'hidden', 'rate', 'iterations', 'memory_steps', 'ebpp', 'k', 'sigma', 'clip', 'init',
        'jitter', 'presynaptic', 'bias')}

    def __init__(self, hidden=(10,), rate=0.5, iterations=1, memory_steps=5,
                 ebpp='gaussian-signed', k=1.0, sigma=0.2, clip=0.05, init='jitter',
                 jitter=0.5, presynaptic='output', bias=True, seed=None):
        self._store_params(locals())
        self._init_state()
