"""The learner registry: what acts (and learns) in the model zone, one class per module.

A learner is a subclass of :class:`~uhlm_ros.learners.base.Learner` registered once under a
name with :func:`register` (a class decorator). Its constructor's keyword arguments are its
parameters (scikit-learn style); ``PARAMS`` describes them, and the fields of its parts'
configs (``PARTS``) are parameters too, under flat names. The controller node, the headless
runner, the sweep's conditions, ``uhlm-graph --learner`` and msg_docs all read this registry:
adding a learner is one module (plus its tests), even one defined in a test file.

=====================  =================================================================
name                   what it is
=====================  =================================================================
``uhlm``               MLP-ART-RL as an actor-critic (see learners/uhlm.py)
``mlp_art_rl``         the paper's literal MLP-ART-RL (section III.B pseudo-code)
``mlp_rl``             MLP-RL: EBP/EBPP with the memory of the last awarded output
``mlp``                the paper's comparison: MLP without ART, memory and punishment
``rnn_rl``             the paper's RNN-RL: an Elman network, EBPP through truncated time
                       (the controller's default learner)
``td_falcon``          TD-FALCON (Tan, Lu & Xiao 2008): fusion ART with TD(Q) values
``qlearning``          tabular Q-learning on a discretised 15-vector
``rules``              no learning: the goal-seeking rule acts in the model zone too
``random``             no learning: a seeded random action in the model zone (a floor)
=====================  =================================================================
"""
import importlib

from uhlm_ros.learners.base import (Learner, LearnerFileError, ParamDoc, read_arrays,
                                    sign_award, StepInfo)

_REGISTRY = {}
# Modules holding the built-in learners, imported on first use of the registry.
BUILTIN_MODULES = ('uhlm', 'mlp_art_rl', 'mlp_rl', 'mlp', 'rnn_rl', 'td_falcon', 'qlearning',
                   'rules', 'random_action')
_LOADED = []


def register(name, label=''):
    """Class decorator: register a Learner subclass under ``name`` (once)."""
    def decorate(cls):
        if not (isinstance(cls, type) and issubclass(cls, Learner)):
            raise TypeError('%r is not a Learner subclass' % (cls,))
        old = _REGISTRY.get(name)
        if old is not None and (old.__module__, old.__qualname__) != \
                (cls.__module__, cls.__qualname__):
            raise ValueError('learner %r is already registered (%s.%s)'
                             % (name, old.__module__, old.__qualname__))
        cls.name = name
        cls.label = label or cls.label
        _REGISTRY[name] = cls
        return cls
    return decorate


def unregister(name):
    """Remove a learner (tests that define one clean up with this)."""
    _REGISTRY.pop(name, None)


def _load_builtins():
    if not _LOADED:
        _LOADED.append(True)
        for module in BUILTIN_MODULES:
            importlib.import_module('uhlm_ros.learners.' + module)


def names():
    """Every registered learner name, built-ins first in table order."""
    _load_builtins()
    return tuple(_REGISTRY)


def get(name):
    """The class registered as ``name``; ValueError listing the known ones."""
    _load_builtins()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError('learner must be one of %s, got %r'
                         % (', '.join(_REGISTRY), name)) from None


def parameters(name):
    """{parameter: (default, ParamDoc)} of learner ``name``."""
    cls = get(name)
    defaults = cls.param_defaults()
    docs = cls._param_docs()
    out = {}
    for p, default in defaults.items():
        if p == 'seed':
            continue
        doc = docs.get(p)
        if doc is None:
            raise ValueError('learner %s: parameter %s has no ParamDoc' % (name, p))
        out[p] = (default, doc)
    return out


def make(name, seed=None, ignore_unknown=False, **params):
    """A fresh learner ``name`` with ``params`` (unknown ones refused unless ignored)."""
    cls = get(name)
    known = set(cls.param_defaults())
    unknown = set(params) - known
    if unknown and not ignore_unknown:
        raise ValueError('%s takes no parameter %s' % (name, ', '.join(sorted(unknown))))
    kwargs = {k: v for k, v in params.items() if k in known}
    if 'seed' in known:
        kwargs['seed'] = seed
    return cls(**cls._arguments_of(kwargs))


def load(path, name=None):
    """Restore a learner from a file its ``save`` wrote; LearnerFileError naming the file.

    ``name`` picks among learners that share one saved state (a model file of the paper's
    models); otherwise the file says which learner it holds.
    """
    from uhlm_ros.learners.base import LEARNER_FORMAT, LEARNER_FORMAT_VERSION
    _load_builtins()
    arrays = read_arrays(path)
    fmt = arrays.get('__format__')
    fmt = str(fmt) if fmt is not None and fmt.dtype.kind == 'U' else None
    if fmt == 'uhlm_ros.models':
        from uhlm_ros.learners.paper import load_model_learner
        return load_model_learner(path, name)
    if fmt != LEARNER_FORMAT:
        raise LearnerFileError(path, 'not a uhlm_ros learner file')
    version = arrays.get('__version__')
    if version is None or version.shape != () or version.dtype.kind not in 'iu' or \
            int(version) != LEARNER_FORMAT_VERSION:
        raise LearnerFileError(path, 'missing or unknown format version')
    stored = str(arrays.get('__learner__', ''))
    if stored not in _REGISTRY:
        raise LearnerFileError(path, 'holds an unknown learner %r' % stored)
    return _REGISTRY[stored].from_arrays(arrays, path)


__all__ = ['Learner', 'LearnerFileError', 'ParamDoc', 'StepInfo', 'get', 'load', 'make',
           'names', 'parameters', 'register', 'sign_award', 'unregister']
