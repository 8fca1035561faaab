"""What the registered wrappers of the paper's models (:mod:`uhlm_ros.models`) share.

A wrapper's parameters are its model's constructor arguments (less the fixed widths 15 and 4);
its fitted state is the model (``model_``), saved in the models' own file format, so files
written before the registry still load. The paper's models see ``sign(award)``.
"""
import math

from uhlm_ros.learners.base import (check_extra, Learner, N_INPUTS, N_OUTPUTS, ParamDoc,
                                    sign_award)
from uhlm_ros.models.state import save_model

MLP_DOCS = {
    'hidden': ParamDoc('Hidden layer sizes of the MLP.', min=1),
    'rate': ParamDoc('EBP learning rate r.', min=0.0),
    'iterations': ParamDoc('EBP/EBPP iterations per learning call.', min=1),
    'vigilance': ParamDoc('Initial ART-2 vigilance r (adapted online, section III.B).',
                          min=0.0),
    'ebpp': ParamDoc('EBPP variant for punishment (see README).',
                     choices=('gaussian-signed', 'gaussian', 'reciprocal',
                              'reciprocal-clipped')),
    'k': ParamDoc('EBPP timidity k.', min=0.0),
    'sigma': ParamDoc('EBPP sensitivity sigma (Gaussian variants).', min=0.0),
    'clip': ParamDoc('Clip of |d - y| in the clipped reciprocal EBPP variant.', min=0.0),
    'init': ParamDoc('Initial weights: jitter (1/n plus seeded jitter) or literal (exactly '
                     '1/n).', choices=('jitter', 'literal')),
    'jitter': ParamDoc('Size of the seeded jitter added to 1/n.', min=0.0),
    'presynaptic': ParamDoc('x_i in delta_w = a r phi_j x_i: output (standard) or literal '
                            '(derivative).', choices=('output', 'literal')),
    'bias': ParamDoc('Neurons have a bias input.'),
    'max_clusters': ParamDoc('Cap on ART-2 clusters (0: no cap).', min=0, none_as=0),
    'memory_steps': ParamDoc('MLP-RL: steps the last awarded output stays the target.', min=0),
}


class ModelLearner(Learner):
    """A registered learner around one model of :mod:`uhlm_ros.models` (``model_``)."""

    MODEL = None           # the model class

    def __init__(self):
        raise NotImplementedError

    def _check_params(self):
        self._build()

    def _build(self):
        params = {k: v for k, v in self.get_params().items()}
        if 'hidden' in params:
            params['hidden'] = tuple(params['hidden'])
        return self.MODEL(n_inputs=N_INPUTS, n_outputs=N_OUTPUTS, **params)

    def _init_state(self):
        self.model_ = self._build()

    @property
    def model(self):
        """The wrapped model (kept under its earlier name)."""
        return self.model_

    def predict(self, x):
        return self.model_.predict(x)

    def learn(self, x, award, y=None):
        return self.model_.learn(x, sign_award(award), y=y)

    def needs_new_cluster(self, x, award, y):
        """MLP-ART-RL: an awarded step whose output no ART-2 cluster recognises (distance to
        the nearest centre above the vigilance r). The other paper models have no clusters."""
        art = getattr(self.model_, 'art_', None)       # only MLP-ART-RL's model has one
        if art is None or award == 0 or y is None:
            return False
        _, dist = art._nearest(y)
        return bool(dist > self.model_.vigilance_)

    @property
    def n_clusters(self):
        return int(getattr(self.model_, 'n_clusters_', 0))

    @property
    def vigilance_(self):
        return float(getattr(self.model_, 'vigilance_', math.nan))

    def save(self, path, extra=None):
        """The model's own file (:mod:`uhlm_ros.models.state`), ``extra`` entries beside it."""
        save_model(self.model_, path, check_extra(extra))


def load_model_learner(path, name=None):
    """The learner for a file in the models' format (``name`` picks a variant of its model)."""
    from uhlm_ros import learners
    from uhlm_ros.models.state import load_model
    model = load_model(path)
    kind = model._kind
    candidates = [n for n in learners.names()
                  if issubclass(learners.get(n), ModelLearner)
                  and learners.get(n).MODEL._kind == kind]
    if not candidates:
        raise learners.LearnerFileError(path, 'holds a %s, not a navigation learner' % kind)
    chosen = name if name in candidates else candidates[0]
    cls = learners.get(chosen)
    learner = cls.__new__(cls)
    params = model.get_params()
    if 'ebpp_variant' in params:
        params['ebpp'] = params.pop('ebpp_variant')
    for p in cls._param_names():
        value = params.get(p, cls.param_defaults()[p])
        setattr(learner, p, tuple(value) if p == 'hidden' else value)
    if cls.MODEL is not type(model):
        model.__class__ = cls.MODEL
    learner.model_ = model
    return learner
