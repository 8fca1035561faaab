"""Every tunable of the learning side in one table per node, free of rclpy.

Each row comes from the code that reads it: the config dataclasses of :mod:`uhlm_ros.navigation`
declare their fields with :func:`sim_node.params.spec` (default, range, description), and the
tables here are :func:`~sim_node.params.table` of them; the learners' rows come from the
registry (constructor defaults, ``PARAMS`` descriptions). The nodes declare these as ROS
parameters; the headless runner and the Gymnasium environment check values against the very
same rows, so a parameter means the same everywhere.

The rule base's and the map's parameters are grouped under prefixes, as Nav2's plugins are:
``boundary.follow_distance``, ``map.cell``. Their earlier flat names (``follow_distance``,
``map_cell``) are read as aliases for one release (:data:`ALIASES`, :func:`resolve_aliases`).
"""
from dataclasses import replace
import warnings

from sim_node.params import (check_values as _check_values, defaults, Param, SimConfig, table,
                             values_of)
from uhlm_ros import learners
from uhlm_ros.navigation.actions import TwistLimits
from uhlm_ros.navigation.agent import AgentConfig
from uhlm_ros.navigation.award import AwardConfig
from uhlm_ros.navigation.boundary import BoundaryConfig
from uhlm_ros.navigation.bug2 import Bug2Config
from uhlm_ros.navigation.episode_map import MapConfig
from uhlm_ros.navigation.features import FeatureConfig
from uhlm_ros.navigation.policy import PolicyConfig

BOUNDARY = 'boundary.'
MAP = 'map.'
BUG2 = 'bug2.'
_SIM_ROWS = {p.name: p for p in table(SimConfig)}


def _agent_rows(*names):
    """The rows of AgentConfig's own fields ``names``, in that order."""
    rows = {p.name: p for p in table(AgentConfig)}
    return tuple(rows[n] for n in names)


# The controller's default learner: the best learner on the tuning worlds and tuning seeds
# (docs/results.md, "Shipped defaults"): the paper's RNN-RL with its tuned gamma. The paper's
# literal model stays one flag away: `learner:=mlp_art_rl`.
DEFAULT_LEARNER = 'rnn_rl'

RUNTIME_PARAMS = (
    Param('learner', DEFAULT_LEARNER, 'What acts in the model zone (a registered learner, '
          'uhlm_ros.learners).', choices_from=learners.names, read_only=True),
    Param('seed', 0, 'Seed of the model initialisation and of exploration.', min=0,
          read_only=True),
    Param('model_file', '', 'Learned state (.npz): loaded at start if it exists, saved on a '
          'period, on ~/save_model and on shutdown. Empty: nothing is saved.', read_only=True),
    Param('save_period', 5.0, 'Wall seconds between automatic saves (0: only on request and '
          'at shutdown).', min=0.0, max=86400.0),
    Param('award_timeout', 1.0, 'Wall seconds to wait for the award of the previous step '
          'before deciding without it (0: never wait).', min=0.0, max=60.0),
    Param('startup_wait', 0.0, 'Wall seconds the first observation may wait, before it is '
          'answered, for a matched award writer (the critic), a matched cmd_vel reader (the '
          'sim), startup_step_readers matched readers of uhlm/steps and a goal (0: do not '
          'wait; uhlm-graph sets 2).', min=0.0, max=60.0),
    Param('startup_step_readers', 1, 'Matched readers of uhlm/steps the start-up waits for '
          '(uhlm-graph\'s monitor).', min=0, max=1000),
    Param('input_timeout', 0.4, 'Wall seconds after the next observation was due (at once '
          'in lockstep) after which inputs count as stale and the robot is stopped. 0: off '
          '(uhlm-graph sets 0 in lockstep: the sim moves only on a command, and a stop sent '
          'while a slow sim steps would be taken for its next step\'s command).',
          min=0.0, max=600.0),
) + _agent_rows('epsilon') + table(FeatureConfig) + table(PolicyConfig) + _agent_rows('rules') \
    + table(BoundaryConfig, BOUNDARY) + table(MapConfig, MAP) + table(Bug2Config, BUG2) \
    + _agent_rows('model_max_bearing') + table(TwistLimits) + (
    # the sim's rows (one default and range): a turn is carried out as the sim limits it
    replace(_SIM_ROWS['max_angular'], description='Angular speed limit (rad/s); slower turns '
            'span several control periods. Must match the sim.'),
    replace(_SIM_ROWS['control_period'], description='Duration of one command (s); must '
            'match the sim.'),
)
# The flat names of the grouped parameters, read for one release.
ALIASES = dict({p.name[len(BOUNDARY):]: p.name for p in table(BoundaryConfig, BOUNDARY)},
               **{'map_' + p.name[len(MAP):]: p.name for p in table(MapConfig, MAP)
                  if not p.name.startswith(MAP + 'memory_')},
               memory_radius=MAP + 'memory_radius', memory_max=MAP + 'memory_max')

MAX_LAYER = 1024     # neurons per hidden layer (the paper uses tens)
MAX_LAYERS = 8       # hidden layers


def _ros_value(default, doc):
    """A ROS-typed default: tuples become lists, None the documented stand-in."""
    if default is None:
        return doc.none_as
    if isinstance(default, tuple):
        return [type(default[0])(v) for v in default] if default else []
    return default


def learner_params(name=None):
    """ROS parameters of learner ``name`` (default: the default learner), from the registry:
    names and defaults from its constructor, descriptions and ranges from its PARAMS."""
    name = DEFAULT_LEARNER if name is None else name
    table = []
    runtime = {p.name for p in RUNTIME_PARAMS}
    for pname, (default, doc) in learners.parameters(name).items():
        if pname in runtime:
            raise ValueError('learner %s: parameter %s clashes with a controller parameter'
                             % (name, pname))
        value = _ros_value(default, doc)
        numeric = isinstance(value, (int, float, list)) and not isinstance(value, bool)
        low, high = (doc.min, doc.max) if numeric else (None, None)
        items = None
        if isinstance(value, list):
            items = MAX_LAYERS
            if pname == 'hidden':   # layer sizes: capped, so a typo cannot allocate gigabytes
                low, high = 1, MAX_LAYER
        table.append(Param(pname, value, doc.description, min=low, max=high,
                           choices=doc.choices, read_only=True, max_items=items))
    return tuple(table)


def model_params(name=None):
    """The learner parameters of ``name`` (kept under its earlier name)."""
    return learner_params(name)


def resolve_aliases(values, warn=None):
    """``values`` with the flat names of grouped parameters (:data:`ALIASES`) renamed; ``warn``
    (default: a DeprecationWarning) hears one line per alias used. Both names given: refused."""
    out = dict(values)
    for old, new in ALIASES.items():
        if old in out:
            if new in out:
                raise ValueError('parameter %s is given twice (as %s and %s)' % (new, old, new))
            out[new] = out.pop(old)
            line = 'parameter %s is now %s (the old name is read for one release)' % (old, new)
            if warn is None:
                warnings.warn(line, DeprecationWarning, stacklevel=3)
            else:
                warn(line)
    return out


def check_values(rows, values):
    """Values of ``rows`` overridden by ``values`` (aliases resolved); ValueError names an
    unknown or bad one."""
    return _check_values(rows, resolve_aliases(values))


def agent_config(v):
    """AgentConfig from parameter values (raises ValueError when inconsistent)."""
    return AgentConfig(
        features=values_of(FeatureConfig, v), policy=values_of(PolicyConfig, v),
        limits=TwistLimits(v['linear_speed'], v['max_angular'], v['control_period']),
        epsilon=v['epsilon'], rules=v['rules'], boundary=values_of(BoundaryConfig, v, BOUNDARY),
        model_max_bearing=v['model_max_bearing'], map=values_of(MapConfig, v, MAP),
        bug2=values_of(Bug2Config, v, BUG2))


def hyper_parameters(v, table=None):
    """Learner constructor arguments from parameter values (of ``v['learner']`` by default)."""
    name = v.get('learner', DEFAULT_LEARNER)
    table = learner_params(name) if table is None else table
    specs = learners.parameters(name)
    hyper = {}
    for p in table:
        if p.name not in v:
            continue
        value = v[p.name]
        default, doc = specs.get(p.name, (None, None))
        if doc is not None and doc.none_as is not None and value == doc.none_as \
                and default is None:
            value = None
        elif isinstance(default, tuple) and isinstance(value, (list, tuple)):
            value = tuple(type(default[0])(e) for e in value) if default else tuple(value)
        hyper[p.name] = value
    return hyper


def make_learner(values, table=None):
    """The learner the controller builds from its parameter values: ``values['learner']``
    seeded with ``values['seed']``, its constructor arguments from :func:`hyper_parameters`
    (values of other learners' parameters are ignored). The controller node, the headless
    runner and the Gymnasium adapter all build learners here."""
    return learners.make(values['learner'], seed=values['seed'], ignore_unknown=True,
                         **hyper_parameters(values, table))


CRITIC_PARAMS = table(AwardConfig)
# critic_node's own parameters besides the award's (CRITIC_PARAMS, recorded with every run).
CRITIC_NODE_PARAMS = CRITIC_PARAMS + (
    Param('startup_wait', 0.0, 'Wall seconds the first awards may be held until award has '
          'startup_award_readers matched readers (0: do not wait; uhlm-graph sets 2).',
          min=0.0, max=60.0),
    Param('startup_award_readers', 2, 'Matched readers of award the start-up waits for (the '
          'controller and uhlm-graph\'s monitor).', min=1, max=1000),
)


def award_config(values):
    """AwardConfig from critic parameter values."""
    return values_of(AwardConfig, values)


def controller_params(learner=None):
    """The whole controller table: run-time parameters and the parameters of ``learner``."""
    return RUNTIME_PARAMS + learner_params(learner)


__all__ = ['agent_config', 'ALIASES', 'award_config', 'check_values', 'controller_params',
           'CRITIC_NODE_PARAMS', 'CRITIC_PARAMS', 'DEFAULT_LEARNER', 'defaults',
           'hyper_parameters', 'learner_params', 'make_learner', 'Param', 'resolve_aliases',
           'RUNTIME_PARAMS']
