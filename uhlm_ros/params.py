"""Every tunable of the learning side in one table per node, free of rclpy.

The nodes declare these as ROS parameters (types from the defaults, descriptions, ranges,
validation); the headless runner builds the very same objects from the same names, so a
parameter means the same in both.
"""
import array
from dataclasses import dataclass
import math

from sim_node.world import CONTROL_PERIOD
from uhlm_ros import learners
from uhlm_ros.navigation.actions import TwistLimits
from uhlm_ros.navigation.agent import AgentConfig, RULE_BASES
from uhlm_ros.navigation.award import AwardConfig
from uhlm_ros.navigation.boundary import BoundaryConfig, FOLLOW_SEARCHES, HIT_SIDE_RULES
from uhlm_ros.navigation.episode_map import MapConfig
from uhlm_ros.navigation.features import FeatureConfig
from uhlm_ros.navigation.policy import PolicyConfig


@dataclass(frozen=True)
class Param:
    """One parameter: its type is the type of ``default``."""

    name: str
    default: object
    description: str
    min: float = None
    max: float = None
    choices: tuple = None
    read_only: bool = False
    max_items: int = None       # lists: at most this many items
    choices_from: object = None     # a callable giving the choices when asked (the registry)

    def all_choices(self):
        return tuple(self.choices_from()) if self.choices_from is not None else self.choices

    def descriptor(self):
        """The rcl_interfaces ParameterDescriptor (imported here: this module is pure)."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if isinstance(self.default, bool):
            pass
        elif isinstance(self.default, int) and (self.min is not None or self.max is not None):
            d.integer_range = [IntegerRange(
                from_value=int(self.min if self.min is not None else -2**62),
                to_value=int(self.max if self.max is not None else 2**62), step=0)]
        elif isinstance(self.default, float) and (self.min is not None or self.max is not None):
            d.floating_point_range = [FloatingPointRange(
                from_value=float(self.min if self.min is not None else -1e300),
                to_value=float(self.max if self.max is not None else 1e300), step=0.0)]
        if self.all_choices():
            d.additional_constraints = 'one of: ' + ', '.join(self.all_choices())
        return d

    def check(self, value):
        """A reason why ``value`` is refused, or '' when it is fine (lists: every item)."""
        if not _same_type(self.default, value):   # issue 12: a wrong type is refused, not used
            return '%s must be %s, got %s' % (self.name, _type_label(self.default),
                                              type(value).__name__)
        if isinstance(self.default, (list, tuple)):
            value = list(value)                   # also an array.array of a ROS parameter
            if not value:
                return '%s must not be empty' % self.name
            if self.max_items is not None and len(value) > self.max_items:
                return '%s takes at most %d items, got %d' % (self.name, self.max_items,
                                                              len(value))
            for item in value:
                reason = self._check_one(item)
                if reason:
                    return '%s (item %r of %r)' % (reason, item, value)
            return ''
        return self._check_one(value)

    def _check_one(self, value):
        if isinstance(value, float) and not math.isfinite(value):
            return '%s must be finite' % self.name
        if self.min is not None and isinstance(value, (int, float)) and value < self.min:
            return '%s must be >= %s, got %s' % (self.name, self.min, value)
        if self.max is not None and isinstance(value, (int, float)) and value > self.max:
            return '%s must be <= %s, got %s' % (self.name, self.max, value)
        choices = self.all_choices()
        if choices and value not in choices:
            return '%s must be one of %s, got %r' % (self.name, ', '.join(choices), value)
        return ''


def _same_type(default, value):
    """True when ``value`` has the type of ``default`` (an int is a float; a bool is no int; a
    list default takes a list, tuple or array.array of the same element type)."""
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, (int, float)):
        return isinstance(value, (int, float) if isinstance(default, float) else int) and \
            not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple, array.array)):
            return False
        kinds = {type(v) for v in default} or {int}
        return all(any(_same_type(k(), v) for k in kinds) for v in value)
    return True


def _type_label(default):
    if isinstance(default, (list, tuple)):
        return 'a list of %s' % ', '.join(sorted({type(v).__name__ for v in default} or {'int'}))
    name = type(default).__name__
    return ('an %s' if name == 'int' else 'a %s') % name


# The controller's default learner: the best learner on the tuning worlds and tuning seeds on
# the boundary rule base (docs/results.md, "Default learner"): the paper's RNN-RL with its
# tuned gamma. The paper's literal model stays one flag away: `learner:=mlp_art_rl`.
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
          'answered, for a matched award writer (the critic) and startup_step_readers matched '
          'readers of uhlm/steps (0: do not wait; uhlm-graph sets 2).', min=0.0, max=60.0),
    Param('startup_step_readers', 1, 'Matched readers of uhlm/steps the start-up waits for '
          '(uhlm-graph\'s monitor).', min=0, max=1000),
    Param('input_timeout', 0.4, 'Wall seconds after the next observation was due (at once '
          'in lockstep) after which inputs count as stale and the robot is stopped.',
          min=0.01, max=600.0),
    Param('epsilon', 0.0, 'Probability of a seeded random action in the model zone.',
          min=0.0, max=1.0),
    Param('target_distance_scale', 10.0, 'Target distance (m) that maps to feature 1.0.',
          min=1e-3, max=1e4),
    Param('target_direction', 'relative', 'Direction-to-target feature: relative to the '
          'heading or in the odom frame.', choices=('relative', 'absolute')),
    Param('obstacle_near', 0.7, 'Rules act when an obstacle in the front half is nearer (m).',
          min=0.0, max=100.0),
    Param('obstacle_far', 1.8, 'Goal seeking needs the front half clear to this distance (m).',
          min=0.0, max=100.0),
    Param('target_far', 2.0, 'Goal seeking needs the target farther than this (m).',
          min=0.0, max=1000.0),
    Param('heading_tolerance', math.radians(15.0), 'Goal seeking keeps its direction within '
          'this bearing (rad).', min=0.0, max=math.pi),
    Param('back_bearing', math.radians(120.0), 'Goal seeking turns 180 degrees beyond this '
          'bearing (rad).', min=0.0, max=math.pi),
    Param('rules', 'map', 'Rule base: simple (the paper-literal rules: turn away from a '
          'blocked front), boundary (boundary following with a leave rule) or map (the '
          'boundary rules steering along the shortest path on a map of the episode, unknown '
          'cells free; the default since issue 8e).', choices=RULE_BASES),
    Param('diagonal_block', 0.5, 'Boundary rules: a front diagonal (+-30 deg) nearer than this '
          'blocks the front (m).', min=0.0, max=100.0),
    Param('follow_distance', 0.6, 'Boundary rules: side distance kept while following (m).',
          min=0.01, max=100.0),
    Param('follow_band', 0.2, 'Boundary rules: tolerance around follow_distance (m).',
          min=0.0, max=100.0),
    Param('leave_margin', 0.3, 'Boundary rules: leave only nearer the goal than at the hit '
          'point by this (m).', min=0.0, max=100.0),
    Param('leave_clear', 1.5, 'Boundary rules: the goal direction is free when its sector '
          'reads at least min(goal distance, this) (m).', min=0.0, max=100.0),
    Param('loop_radius', 0.5, 'Boundary rules: back within this of the hit point is a loop '
          '(m).', min=0.0, max=100.0),
    Param('loop_departure', 2.5, 'Boundary rules: a loop needs this far from the hit point '
          'first (m).', min=0.0, max=1000.0),
    Param('stuck_distance', 0.02, 'Boundary rules: a forward step moving less than this is '
          'blocked (m).', min=0.0, max=10.0),
    Param('side_open_margin', 1.0, 'Boundary rules: at a hit, a side whose beams at 60, 90 and '
          '120 deg sum this much more is the freer side (m).', min=0.0, max=1000.0),
    Param('revisit_radius', 1.0, 'Boundary rules: a hit within this of an earlier hit point '
          'follows the other side than there (m; 0: off).', min=0.0, max=100.0),
    Param('follow_search', 'loop', 'Boundary rules: how a follow searches the boundary: loop '
          '(one side until a loop, then the other; the first two rounds) or doubling (the '
          'cow-path search: turn back after search_budget m, then 2x, 4x, ...).',
          choices=FOLLOW_SEARCHES),
    Param('search_budget', 4.0, 'Boundary rules, follow_search doubling: metres followed '
          'on the first side before turning back (then doubled at every turn).',
          min=0.1, max=1000.0),
    Param('leave_tabu_radius', 0.0, 'Boundary rules: the DistBug range leave is not taken '
          'within this of an earlier leave point of the episode (m; 0: off).',
          min=0.0, max=100.0),
    Param('trail_cell', 0.0, 'Boundary rules: cell side of the loop test on the follow\'s '
          'trail (m; 0: loop_radius, as in the second round).', min=0.0, max=100.0),
    Param('trail_sector', math.pi / 4.0, 'Boundary rules: heading bin of the loop test on the '
          'follow\'s trail (rad; pi/4: octants, as in the second round).', min=1e-3,
          max=2.0 * math.pi),
    Param('hit_side_rule', 'free', 'Boundary rules: the side at a new hit point: free (the '
          'freer side, else toward the goal) or keep (the side of the last follow).',
          choices=HIT_SIDE_RULES),
    Param('map_cell', 0.25, 'Map rules: grid cell side (m).', min=0.02, max=2.0),
    Param('map_inflation', 0.3, 'Map rules: cells within this of a mark are blocked (robot '
          'radius plus a margin, m).', min=0.0, max=10.0),
    Param('map_clearance', 0.6, 'Map rules: cells within this of a mark cost more (m; >= '
          'map_inflation).', min=0.0, max=10.0),
    Param('map_clearance_cost', 2.0, 'Map rules: extra cost per metre in the clearance zone '
          '(0: none).', min=0.0, max=100.0),
    Param('map_join', 1.0, 'Map rules: neighbouring beam end points nearer than this are '
          'joined by a soft wall, cleared by a later beam through it (m; 0: off).', min=0.0,
          max=10.0),
    Param('map_lookahead', 1.0, 'Map rules: the planned bearing is that of the path point '
          'this far ahead (m).', min=0.01, max=10.0),
    Param('map_margin', 3.0, 'Map rules: the grid spans the first pose and the goal plus this '
          'on every side, doubled when no path is found (m).', min=0.1, max=1000.0),
    Param('map_max_extent', 100.0, 'Map rules: the grid never grows beyond this side (m; no '
          'path then: the boundary rules).', min=0.2, max=10000.0),
    Param('map_memory', False, 'Map rules: remember, across episodes, the obstacle points the '
          'episode map marked (ART-2 over their positions, radius memory_radius) and start '
          'every episode\'s map from them (a learned model of the world, Dyna-style; a '
          'departure from the paper); saved with the learned state. False: every episode\'s '
          'map starts empty (the rule base).', read_only=True),
    Param('memory_radius', 0.1, 'map_memory: ART-2 radius (m) of one remembered obstacle point '
          '(points nearer than this to a centre are averaged into it).', min=0.01, max=1.0,
          read_only=True),
    Param('memory_max', 20000, 'map_memory: cap on remembered obstacle points (the nearest '
          'captures when full).', min=1, max=1000000, read_only=True),
    Param('model_max_bearing', math.radians(75.0), 'Boundary rules: a model step in the band '
          'must keep the goal within this bearing (rad).', min=1e-3, max=math.pi / 2),
    Param('linear_speed', 0.5, 'Forward speed while keeping or turning 30 degrees (m/s).',
          min=1e-3, max=10.0),
    Param('max_angular', 2.0 * math.pi, 'Angular speed limit (rad/s); slower turns span several '
          'control periods.', min=1e-3, max=100.0),
    Param('control_period', CONTROL_PERIOD, 'Duration of one command (s); must match the sim.',
          min=1e-3, max=10.0),
)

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


def agent_config(v):
    """AgentConfig from parameter values (raises ValueError when inconsistent)."""
    return AgentConfig(
        features=FeatureConfig(v['target_distance_scale'], v['target_direction']),
        policy=PolicyConfig(v['obstacle_near'], v['obstacle_far'], v['target_far'],
                            v['heading_tolerance'], v['back_bearing']),
        limits=TwistLimits(v['linear_speed'], v['max_angular'], v['control_period']),
        epsilon=v['epsilon'], rules=v['rules'],
        boundary=BoundaryConfig(*(v[name] for name in BOUNDARY_PARAMS)),
        model_max_bearing=v['model_max_bearing'],
        map=MapConfig(*(v[name] for name in MAP_PARAMS)),
        map_memory=v['map_memory'], memory_radius=v['memory_radius'],
        memory_max=v['memory_max'])


BOUNDARY_PARAMS = ('diagonal_block', 'follow_distance', 'follow_band', 'leave_margin',
                   'leave_clear', 'loop_radius', 'loop_departure', 'stuck_distance',
                   'side_open_margin', 'revisit_radius', 'follow_search', 'search_budget',
                   'leave_tabu_radius', 'trail_cell', 'trail_sector', 'hit_side_rule')
MAP_PARAMS = ('map_cell', 'map_inflation', 'map_clearance', 'map_clearance_cost', 'map_join',
              'map_lookahead', 'map_margin', 'map_max_extent')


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


CRITIC_PARAMS = (
    Param('visibility', 'tiebreak', 'How target visibility enters the award (see msg_docs).',
          choices=('tiebreak', 'or', 'off')),
    Param('progress_epsilon', 1e-3, 'Distance change (m) below which a step counts as no move.',
          min=0.0, max=1.0),
    Param('visible_margin', 0.5, 'A beam reaching within this of the target sees it (m).',
          min=0.0, max=10.0),
    Param('max_step_distance', 2.0, 'A jump longer than this (m) is a reset, not judged.',
          min=0.0, max=100.0),
    Param('no_progress_award', 0.0, 'Added to the award of a step with no measurable move '
          '(e.g. a turn in place); 0: the paper.', min=-100.0, max=100.0),
    Param('step_cost', 0.0, 'Subtracted from the award of every judged step; 0: the paper.',
          min=-100.0, max=100.0),
    Param('goal_award', 0.0, 'Added to the award of the step that reached the goal (/episode '
          'goal event); 0: the paper.', min=-1000.0, max=1000.0),
    Param('collision_award', 0.0, 'Added to the award of a step with a contact (/collision '
          'event); 0: the paper.', min=-1000.0, max=1000.0),
)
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
    return AwardConfig(visibility=values['visibility'],
                       progress_epsilon=values['progress_epsilon'],
                       visible_margin=values['visible_margin'],
                       max_step_distance=values['max_step_distance'],
                       no_progress_award=values['no_progress_award'],
                       step_cost=values['step_cost'], goal_award=values['goal_award'],
                       collision_award=values['collision_award'])


def controller_params(learner=None):
    """The whole controller table: run-time parameters and the parameters of ``learner``."""
    return RUNTIME_PARAMS + learner_params(learner)


def defaults(table):
    """{name: default} of a parameter table."""
    return {p.name: p.default for p in table}


def check_values(table, values):
    """Values of ``table`` overridden by ``values``; ValueError names an unknown or bad one."""
    by_name = {p.name: p for p in table}
    merged = defaults(table)
    for name, value in values.items():
        if name not in by_name:
            raise ValueError('unknown parameter %r' % (name,))
        spec = by_name[name]
        if isinstance(spec.default, float) and isinstance(value, int) and \
                not isinstance(value, bool):
            value = float(value)
        reason = spec.check(value)
        if reason:
            raise ValueError(reason)
        merged[name] = value
    return merged
