"""The learner choices behind one interface: what acts (and learns) in the model zone.

=============  ===========================================================================
name           what it is
=============  ===========================================================================
mlp_art_rl     MLP-ART-RL (section III.B pseudo-code), the paper's model; the default
mlp_rl         MLP-RL: MLP with EBP/EBPP and the memory of the last awarded output, no ART
mlp            the paper's comparison: an MLP without ART, memory and punishment (EBP toward
               the awarded output on +1, nothing otherwise)
rules          no learning: the goal-seeking rule acts in the model zone too
random         no learning: a seeded uniformly random action in the model zone (a floor)
=============  ===========================================================================

Every learner has ``predict(x)`` (4 outputs or None), ``learn(x, award, y)``, ``learns``,
``n_clusters``, ``vigilance`` and ``save(path)``; ``load_learner(path)`` restores one.
"""
import inspect
import math

import numpy as np

from uhlm_ros.navigation.actions import N_ACTIONS
from uhlm_ros.navigation.features import N_FEATURES

LEARNERS = ('mlp_art_rl', 'mlp_rl', 'mlp', 'rules', 'random')
MODEL_LEARNERS = ('mlp_art_rl', 'mlp_rl', 'mlp')


class ModelLearner:
    """Adapter over a model of :mod:`uhlm_ros.models` with ``predict``/``learn``/``save``."""

    learns = True

    def __init__(self, name, model):
        self.name = name
        self.model = model

    def predict(self, x):
        return self.model.predict(x)

    def learn(self, x, award, y=None):
        return self.model.learn(x, award, y=y)

    @property
    def n_clusters(self):
        return int(getattr(self.model, 'n_clusters_', 0))

    @property
    def vigilance(self):
        return float(getattr(self.model, 'vigilance_', math.nan))

    def save(self, path):
        self.model.save(path)


class RulesLearner:
    """No model: the hybrid policy's goal-seeking rule also acts in the model zone."""

    name = 'rules'
    learns = False
    n_clusters = 0
    vigilance = math.nan

    def predict(self, x):
        return None

    def learn(self, x, award, y=None):
        return None

    def save(self, path):
        """Nothing is learned, so nothing is saved."""


class RandomLearner(RulesLearner):
    """A uniformly random action in the model zone, from a seeded Generator (a floor)."""

    name = 'random'

    def __init__(self, seed=None):
        self.rng = np.random.default_rng(seed)

    def predict(self, x):
        return self.rng.random(N_ACTIONS)


def make_learner(name, seed=None, ignore_unknown=False, **hyper):
    """Build the learner ``name`` with model hyper-parameters ``hyper`` (see uhlm_ros.models).

    With ``ignore_unknown`` the hyper-parameters another learner would take are dropped.
    """
    if name not in LEARNERS:
        raise ValueError('learner must be one of %s, got %r' % (LEARNERS, name))
    if name == 'rules':
        return RulesLearner()
    if name == 'random':
        return RandomLearner(seed)
    from uhlm_ros import models
    cls = {'mlp_art_rl': models.MLPARTRL, 'mlp_rl': models.MLPRL,
           'mlp': models.PlainMLPLearner}[name]
    if not ignore_unknown:
        unknown = set(hyper) - set(model_parameters(name))
        if unknown:
            raise ValueError('%s takes no parameter %s' % (name, ', '.join(sorted(unknown))))
    hyper = {k: v for k, v in hyper.items() if k in model_parameters(name)}
    return ModelLearner(name, cls(n_inputs=N_FEATURES, n_outputs=N_ACTIONS, seed=seed, **hyper))


def model_parameters(name):
    """Names of the hyper-parameters the model behind learner ``name`` takes."""
    if name not in MODEL_LEARNERS:
        return ()
    from uhlm_ros import models
    cls = {'mlp_art_rl': models.MLPARTRL, 'mlp_rl': models.MLPRL,
           'mlp': models.PlainMLPLearner}[name]
    skip = {'self', 'n_inputs', 'n_outputs', 'seed'}
    return tuple(p for p in inspect.signature(cls).parameters if p not in skip)


def load_learner(path):
    """Restore a learner saved with ``save``; raises the model library's file error."""
    from uhlm_ros.models.state import load_model
    model = load_model(path)
    for name, cls_name in (('mlp_art_rl', 'MLPARTRL'), ('mlp_rl', 'MLPRL'),
                           ('mlp', 'PlainMLPLearner')):
        if type(model).__name__ == cls_name:
            return ModelLearner(name, model)
    raise ValueError('%s: holds a %s, not a navigation learner' % (path, type(model).__name__))
