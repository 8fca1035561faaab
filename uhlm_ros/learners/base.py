"""What every learner shares: parameters from the constructor, one step-info type, atomic files.

scikit-learn conventions: the constructor's keyword arguments are the parameters, stored as
given (and checked by ``_check_params``); ``get_params``/``set_params`` read and write them;
fitted (learned) state has a trailing underscore; randomness comes from ``seed``.

A learner built from parts (``uhlm``, ``rnn_rl``) names them in ``PARTS`` ({constructor
argument: config dataclass}): each such argument takes a frozen config whose fields are declared
with :func:`sim_node.params.spec`. Its parameters stay *flat*: every part's fields are
parameters under their own names (``gamma``, not ``critic.gamma``), with the default of the
constructor's default config and the description and range of the field's spec.
``get_params`` flattens, ``set_params``, :func:`uhlm_ros.learners.make` and
:meth:`Learner.from_arrays` split flat names back into the parts, and the saved ``__params__``
are flat, so a file written before the parts existed loads unchanged. A flat name belongs to
exactly one part or constructor argument (checked when the class is defined).

File format of :meth:`Learner.save` (np.savez, no pickle, every entry a plain array):
  __format__   'uhlm_ros.learner'
  __version__  LEARNER_FORMAT_VERSION
  __learner__  registered name, e.g. 'uhlm'
  __params__   the parameters as JSON
  __rng__      JSON of the bit-generator state ('' if none)
  <name>       learned arrays (``_get_state``), each under ``learned.``
  <other>      optional: further parts of the run's state saved beside the learner (``extra``;
               the agent's map memory, ``map_memory.*``); the learner reads none of them
The file is written to a temporary file in the target's folder and ``os.replace``d, so a failed
save leaves the previous file intact. A file that is not one of ours, truncated, of another
version or inconsistent with its parameters raises :class:`LearnerFileError` (a ValueError)
naming the file.
"""
import dataclasses
import inspect
import json
import math
import os

import numpy as np

from uhlm_ros.models.common import StepInfo
from uhlm_ros.models.state import (atomic_write, decode_json, encode_json, ModelFileError,
                                   read_npz)

LEARNER_FORMAT = 'uhlm_ros.learner'
LEARNER_FORMAT_VERSION = 1
N_INPUTS = 15      # the 15-vector of uhlm_ros.navigation.features
N_OUTPUTS = 4      # KEEP, LEFT, RIGHT, BACK


class LearnerFileError(ModelFileError):
    """A learner file is missing, unreadable, foreign, of another version or inconsistent."""


class ParamDoc:
    """Description and range of one learner parameter (the default is the constructor's)."""

    def __init__(self, description, min=None, max=None, choices=None, none_as=None):
        self.description = description
        self.min = min
        self.max = max
        self.choices = tuple(choices) if choices else None
        self.none_as = none_as        # the ROS value that stands for None (e.g. 0 clusters)


def check_finite_award(award):
    """The award as a float; ValueError for NaN, inf or a non-number."""
    try:
        value = float(award)
    except (TypeError, ValueError):
        raise ValueError('award must be a finite real number, got %r' % (award,)) from None
    if not math.isfinite(value):
        raise ValueError('award must be a finite real number, got %r' % (award,))
    return value


def epsilon_greedy_outputs(q, explore, rng):
    """Outputs whose unique maximum is the chosen action over action values ``q``: a random
    action with probability ``explore``, else the greedy one (ties broken at random, seeded).
    The agent takes the argmax, so the value tables of Q-learning and TD-FALCON act through it."""
    if explore > 0.0 and rng.random() < explore:
        a = int(rng.integers(len(q)))
    else:
        best = np.flatnonzero(q == q.max())
        a = int(best[0] if best.size == 1 else rng.choice(best))
    out = q - q.max() - 1.0
    out[a] = q.max()
    return out


def exploration_probability(initial, decay, floor, episodes):
    """A decaying exploration schedule: ``initial * decay ** episodes``, never below ``floor``."""
    return max(float(floor), float(initial) * float(decay) ** episodes)


def check_one_of(name, value, choices):
    """ValueError unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ValueError('%s must be one of %s' % (name, ', '.join(choices)))


def check_unit_interval(name, value):
    """ValueError unless ``value`` is in [0, 1]."""
    v = float(value)
    if not 0.0 <= v <= 1.0:
        raise ValueError('%s must be in [0, 1], got %r' % (name, v))


def check_finite(name, value, low=-math.inf):
    """ValueError unless ``value`` is finite (and at least ``low``)."""
    v = float(value)
    if not (math.isfinite(v) and v >= low):
        raise ValueError('%s must be finite%s, got %r'
                         % (name, '' if low == -math.inf else ' and >= %g' % low, v))


def sign_award(award):
    """The paper's models see sign(award) in {-1, 0, +1} (the critic may give real values)."""
    value = check_finite_award(award)
    return 1 if value > 0 else (-1 if value < 0 else 0)


class Learner:
    """Base of every registered learner, and the whole interface its callers use.

    The agent (:class:`~uhlm_ros.navigation.agent.Agent`), the Gymnasium adapter, the controller
    node and the headless runner call these methods and read these properties on any learner,
    and never probe for them: each default below is a documented no-op, so a subclass defines
    only what it does. A learner that chooses actions in the model zone implements ``predict``
    and (if it learns) ``learn``; ``PARAMS`` ({parameter: ParamDoc}) describes its constructor's
    parameters (``PARTS``: the configs whose fields are parameters too, module docstring), and
    ``_get_state``/``_set_state`` (dict of arrays) its saved state. A wrapper
    (:mod:`uhlm_ros.learners.wrappers`) gets the interface by inheritance.

    One model-zone decision, as the agent calls it: ``note_decision`` and ``note_place`` (what
    and where), ``predict`` (the outputs), later ``learn`` with the award of that step (only
    when the learner ``learns`` and its choice was carried out); the awards of the rule steps
    in between go to ``award_only``; ``end_episode`` once after each episode.
    """

    name = None          # set by uhlm_ros.learners.register
    label = ''
    learns = True        # False: nothing is learned, so the agent keeps no records for learn()
    PARAMS = {}
    # {constructor argument: config dataclass}: the parts whose fields are flat parameters.
    PARTS = {}
    # Parameters an older file of this learner may hold that now belong elsewhere: ignored on load.
    _MOVED_PARAMS = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.PARTS and '__init__' in vars(cls):
            cls._owners()            # a flat name of two parts (or arguments) fails here

    # -- parameters ----------------------------------------------------------------------------
    @classmethod
    def _arguments(cls):
        """The constructor's keyword arguments (a part's config is one of them)."""
        return tuple(p for p in inspect.signature(cls.__init__).parameters if p != 'self')

    @classmethod
    def _owners(cls):
        """{flat parameter: the part (constructor argument) holding it, None for an argument
        of the constructor's own}, in constructor order; TypeError for a name given twice."""
        arguments = cls._arguments()
        missing = sorted(set(cls.PARTS) - set(arguments))
        if missing:
            raise TypeError('%s: part %s is not a constructor argument'
                            % (cls.__name__, ', '.join(missing)))
        owners = {}
        for arg in arguments:
            part = arg if arg in cls.PARTS else None
            for name in (spec_names(cls.PARTS[arg]) if part else (arg,)):
                if name in owners or (name in cls.PARTS and name != part):
                    raise TypeError('%s: parameter %s is declared twice (its flat name must '
                                    'be unique)' % (cls.__name__, name))
                owners[name] = part
        return owners

    @classmethod
    def _param_names(cls):
        """The flat parameter names, in constructor order (a part's fields in its place)."""
        return tuple(cls._owners())

    @classmethod
    def _part_default(cls, part):
        """The constructor's default config of ``part`` (the config class's own when none)."""
        default = inspect.signature(cls.__init__).parameters[part].default
        if default is None or default is inspect.Parameter.empty:
            return cls.PARTS[part]()
        return default

    @classmethod
    def param_defaults(cls):
        """{parameter: default} from the constructor signature (flat: a part's fields with
        the values of the constructor's default config)."""
        sig = inspect.signature(cls.__init__).parameters
        out = {}
        for arg in cls._arguments():
            if arg in cls.PARTS:
                out.update(spec_values(cls._part_default(arg)))
            else:
                out[arg] = sig[arg].default
        return out

    @classmethod
    def _param_docs(cls):
        """{parameter: ParamDoc}: ``PARAMS`` and the spec of every part's fields."""
        docs = dict(cls.PARAMS)
        for config in cls.PARTS.values():
            for f in dataclasses.fields(config):
                meta = f.metadata.get('param')
                if meta is not None:
                    docs[f.name] = ParamDoc(**{k: meta[k] for k in _PARAMDOC_KEYS if k in meta})
        return docs

    @classmethod
    def _arguments_of(cls, params, configs=None):
        """Constructor keyword arguments from flat ``params``: a part's fields become its
        config (``configs[part]``, by default the constructor's default config, with them
        replaced, checked there); other names pass as they are (the constructor refuses an
        unknown one)."""
        owners = cls._owners()
        kwargs, parts = {}, {}
        for k, v in params.items():
            part = owners.get(k)
            if part is None:
                kwargs[k] = v
            else:
                parts.setdefault(part, {})[k] = v
        for part, values in parts.items():
            base = cls._part_default(part) if configs is None else configs[part]
            kwargs[part] = dataclasses.replace(base, **values)
        return kwargs

    def _store_params(self, given):
        """Keep every constructor argument as given (``given``: the constructor's ``locals()``),
        scikit-learn style: checks happen where the fitted state is built."""
        for p in self._arguments():
            setattr(self, p, given[p])

    def get_params(self, deep=False):
        """The parameters as given to the constructor (or to ``set_params``), flat."""
        out = {}
        for arg in self._arguments():
            if arg in self.PARTS:
                out.update(spec_values(getattr(self, arg)))
            else:
                out[arg] = getattr(self, arg)
        return out

    def _param(self, name, default=None):
        """The value of flat parameter ``name`` (``default`` for a learner without it)."""
        for part in self.PARTS:
            config = getattr(self, part, None)
            if name in spec_names(type(config)):
                return getattr(config, name)
        return getattr(self, name, default)

    def set_params(self, **params):
        """Change parameters (checked); learned state is kept (``reset`` rebuilds it)."""
        owners = self._owners()
        unknown = set(params) - set(owners)
        if unknown:
            raise ValueError('%s takes no parameter %s' % (self.name, ', '.join(sorted(unknown))))
        # a part's config (the current one, changed) checks its fields here
        new = self._arguments_of(params, {p: getattr(self, p) for p in self.PARTS})
        old = {p: getattr(self, p) for p in new}
        for k, v in new.items():
            setattr(self, k, v)
        try:
            self._check_params()
        except ValueError:
            for k, v in old.items():
                setattr(self, k, v)
            raise
        return self

    def _check_params(self):
        """Raise ValueError naming a bad parameter (subclasses extend)."""

    def reset(self):
        """Forget everything learned (a fresh learner with the same parameters)."""
        self._init_state()

    def _init_state(self):
        """Build the fitted state (subclasses)."""

    # -- a model-zone decision -----------------------------------------------------------------
    def note_decision(self, kind, default):
        """Before ``predict``: which decision this is (``'hit'``: the side at a hit point,
        ``'band'``: early steering in the band of the boundary rule bases) and the rule base's
        own action for it. Default: ignored."""

    def note_place(self, pose, goal):
        """Before ``predict``: the pose (x, y, yaw) the decision is taken at and the
        observation's true goal (x, y), also where the rules steer for a map's plan. Default:
        ignored."""

    def predict(self, x):
        """Outputs (4 values whose argmax is the action: KEEP, LEFT, RIGHT, BACK) for the
        15-vector ``x``, or None to leave the step to the rules. Default: None (no model)."""
        return None

    def learn(self, x, award, y=None):
        """The award of the decision at ``x`` whose outputs were ``y`` (only for a learner that
        ``learns``, and only when its choice was carried out); a :class:`StepInfo` or None.
        Default: nothing learned (None)."""
        return None

    def award_only(self, award):
        """The award of a step the learner did not decide (a rule step between two model steps);
        a learner with semi-MDP credit (``uhlm``) sums it into the running transition. Called
        only for a learner that ``learns``. Default: ignored."""

    @property
    def wants_rule_awards(self):
        """True when ``award_only`` does something (a learner that overrides it, with semi-MDP
        credit on when it has a ``semi_mdp`` parameter): the controller must then wait for a
        rule step's award too."""
        return (type(self).award_only is not Learner.award_only
                and bool(self._param('semi_mdp', True)))

    def end_episode(self):
        """The episode ended: complete any waiting transition as terminal (Q-learning), decay
        exploration, forget episode state. Default: nothing."""

    # -- wrapping ------------------------------------------------------------------------------
    @property
    def frozen(self):
        """True for a learner that must leave every learned state of the run as it is, the
        agent's map memory included (:class:`~uhlm_ros.learners.wrappers.FrozenLearner`; a
        learner that merely ``learns`` nothing is not frozen). Default: False."""
        return False

    @property
    def unwrapped(self):
        """The learner at the bottom of any wrappers (this one for a learner that wraps none):
        what a run's other state, such as the map memory, is kept with."""
        return self

    # -- a frozen run ---------------------------------------------------------------------------
    #: True while the learner may explore; a sweep's frozen phase sets it False, so a learner
    #: that explores (a random schedule, epsilon-greedy values) acts greedily. Default: True
    #: (a learner that does not explore ignores it).
    explore = True

    def needs_new_cluster(self, x, award, y):
        """True when learning from this judged step (features ``x``, outputs ``y``, ``award``)
        would create a cluster (no learned one recognises it): a frozen run counts these
        steps, the clusters it would have needed. Default: False (no clusters)."""
        return False

    # -- what the controller shows ---------------------------------------------------------------
    @property
    def n_clusters(self):
        """Situation clusters learned so far (0 for learners without clusters)."""
        return 0

    @property
    def vigilance_(self):
        """The current (adapted) vigilance, nan for learners without one."""
        return math.nan

    # -- persistence ---------------------------------------------------------------------------
    def _get_state(self):
        return {}

    def _set_state(self, state):
        pass

    def _rng(self):
        return getattr(self, 'rng_', None)

    def save(self, path, extra=None):
        """Write parameters and learned state to ``path`` (.npz) atomically. ``extra``
        ({entry: array}) is stored beside them: another part of the run's state (the agent's
        map memory), under names that are not the learner's (no ``__`` or ``learned.``)."""
        path = os.fspath(path)
        arrays = {'learned.' + k: np.asarray(v) for k, v in self._get_state().items()}
        arrays.update(check_extra(extra))
        rng = self._rng()
        arrays['__rng__'] = np.array(json.dumps(rng.bit_generator.state, default=encode_json)
                                     if rng is not None else '')
        arrays['__format__'] = np.array(LEARNER_FORMAT)
        arrays['__version__'] = np.array(LEARNER_FORMAT_VERSION)
        arrays['__learner__'] = np.array(self.name)
        arrays['__params__'] = np.array(json.dumps(_jsonable(self.get_params())))
        atomic_write(path, lambda handle: np.savez(handle, **arrays))

    @classmethod
    def from_arrays(cls, arrays, path):
        """A learner of this class from the arrays of a file written by ``save``."""
        try:
            params = json.loads(str(arrays['__params__']))
            for moved in cls._MOVED_PARAMS:
                params.pop(moved, None)
            sig = cls.param_defaults()
            for k, v in params.items():
                if isinstance(sig.get(k), tuple) and isinstance(v, list):
                    params[k] = tuple(v)
            learner = cls(**cls._arguments_of(params))
            learner._set_state({k[len('learned.'):]: v for k, v in arrays.items()
                                if k.startswith('learned.')})
            rng_json = str(arrays['__rng__'])
            rng = learner._rng()
            if rng_json and rng is not None:
                rng.bit_generator.state = json.loads(rng_json, object_hook=decode_json)
        except LearnerFileError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise LearnerFileError(path, 'inconsistent %s learner: %s' % (cls.name, exc)) \
                from None
        return learner


_PARAMDOC_KEYS = ('description', 'min', 'max', 'choices', 'none_as')


def spec_names(config):
    """The names of the :func:`~sim_node.params.spec` fields of config class ``config`` (none
    for anything that is not a dataclass)."""
    if not dataclasses.is_dataclass(config):
        return ()
    return tuple(f.name for f in dataclasses.fields(config) if 'param' in f.metadata)


def spec_values(config):
    """{field: value} of the :func:`~sim_node.params.spec` fields of a config instance."""
    return {name: getattr(config, name) for name in spec_names(type(config))}


def check_extra(extra):
    """The ``extra`` entries of a save as arrays; ValueError for a name of the file's own."""
    out = {}
    for k, v in (extra or {}).items():
        if not isinstance(k, str) or not k or k.startswith('__') or k.startswith('learned.'):
            raise ValueError('extra entry %r would clash with the learner\'s own' % (k,))
        out[k] = np.asarray(v)
    return out


def read_arrays(path):
    """{entry: array} of an .npz file; LearnerFileError naming the file when unreadable."""
    return read_npz(path, LearnerFileError, 'learner')


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.random.Generator):
        return None
    return value


__all__ = ['Learner', 'LearnerFileError', 'ParamDoc', 'StepInfo', 'check_extra',
           'check_finite', 'check_finite_award', 'check_one_of', 'check_unit_interval',
           'epsilon_greedy_outputs', 'exploration_probability', 'sign_award', 'spec_names',
           'spec_values', 'read_arrays', 'N_INPUTS', 'N_OUTPUTS']
