"""The learner choices behind one interface (kept for earlier imports).

The registry now lives in :mod:`uhlm_ros.learners` (one class per module, registered once);
this module re-exports its entry points under their earlier names.
"""
from uhlm_ros import learners as _registry
from uhlm_ros.learners.qlearning import QLearner
from uhlm_ros.learners.random_action import RandomLearner
from uhlm_ros.learners.rules import RulesLearner

LEARNERS = _registry.names()


def make_learner(name, seed=None, ignore_unknown=False, **params):
    """Build the learner ``name`` (see :func:`uhlm_ros.learners.make`)."""
    return _registry.make(name, seed=seed, ignore_unknown=ignore_unknown, **params)


def load_learner(path, name=None):
    """Restore a learner (see :func:`uhlm_ros.learners.load`)."""
    return _registry.load(path, name)


def model_parameters(name):
    """Names of the parameters learner ``name`` takes."""
    return tuple(_registry.parameters(name))


__all__ = ['LEARNERS', 'QLearner', 'RandomLearner', 'RulesLearner', 'load_learner',
           'make_learner', 'model_parameters']
