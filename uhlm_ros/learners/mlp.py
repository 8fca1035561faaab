"""``mlp``: the paper's comparison, an MLP without ART, memory and punishment.

EBP toward the awarded output on +1, nothing otherwise. The paper never gives the target; the
output itself gives a zero update, so this learner learns nothing by construction (kept to
reproduce that finding).
"""
from uhlm_ros.learners import register
from uhlm_ros.learners.paper import MLP_DOCS, ModelLearner
from uhlm_ros.models import PlainMLPLearner


@register('mlp', 'the paper\'s comparison: an MLP without ART, memory and punishment')
class PlainMLP(ModelLearner):
    """Plain MLP (EBP toward the produced output on +1)."""

    MODEL = PlainMLPLearner
    PARAMS = {k: MLP_DOCS[k] for k in (
        'hidden', 'rate', 'iterations', 'init', 'jitter', 'presynaptic', 'bias')}

    def __init__(self, hidden=(10,), rate=0.5, iterations=1, init='jitter', jitter=0.5,
                 presynaptic='output', bias=True, seed=None):
        self._store_params(locals())
        self._init_state()
