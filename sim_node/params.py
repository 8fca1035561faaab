"""Parameter tables, free of rclpy: one row type, rows declared beside the code that reads them.

A :class:`Param` is one ROS parameter: name, default (its type is the ROS type), description,
range or choices. Config dataclasses declare their fields with :func:`spec`, so a field's
default, range and description live next to the code that reads it; :func:`table` turns such a
dataclass into rows (under a ``prefix`` for a group, Nav2 style: ``boundary.follow_distance``).
The nodes declare the rows, the headless runner and the Gymnasium environment check values
against the same rows: a parameter means the same everywhere.

:data:`SIM_PARAMS` is the simulator's table (the sim node, the Gymnasium environment and the
headless runner read it).
"""
import array
from dataclasses import dataclass, field, fields, MISSING
import math

from sim_node.timing import CONTROL_PERIOD

INT_MAX = 2 ** 31 - 1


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
    choices_from: object = None     # a callable giving the choices when asked (a registry)
    constraint: str = ''       # a constraint in words where no range or choice says it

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
        elif self.constraint:
            d.additional_constraints = self.constraint
        return d

    def check(self, value):
        """A reason why ``value`` is refused, or '' when it is fine (lists: every item)."""
        if not _same_type(self.default, value):       # a wrong type is refused, not used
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


def spec(default, description, min=None, max=None, choices=None, **extra):
    """A dataclass field that is a parameter: its default, description and range."""
    meta = dict(description=description, min=min, max=max,
                choices=tuple(choices) if choices else None, **extra)
    return field(default=default, metadata={'param': meta})


def table(cls, prefix='', **overrides):
    """The rows of the :func:`spec` fields of dataclass ``cls``, named ``prefix + field``;
    ``overrides`` ({field: {attribute: value}}) adjusts a row where one node reads it
    differently (a description)."""
    rows = []
    for f in fields(cls):
        meta = f.metadata.get('param')
        if meta is None:
            continue
        if f.default is MISSING:
            raise TypeError('%s.%s: a parameter needs a default' % (cls.__name__, f.name))
        row = dict(meta, **overrides.get(f.name, {}))
        rows.append(Param(prefix + f.name, f.default, **row))
    return tuple(rows)


def values_of(cls, values, prefix=''):
    """``cls(**fields)`` from parameter ``values`` named ``prefix + field`` (the :func:`spec`
    fields; the others keep their defaults)."""
    kwargs = {f.name: values[prefix + f.name] for f in fields(cls)
              if 'param' in f.metadata and prefix + f.name in values}
    return cls(**kwargs)


def defaults(rows):
    """{name: default} of a table."""
    return {p.name: p.default for p in rows}


def check_values(rows, values):
    """Values of ``rows`` overridden by ``values``; ValueError names an unknown or bad one."""
    by_name = {p.name: p for p in rows}
    merged = defaults(rows)
    for name, value in values.items():
        if name not in by_name:
            raise ValueError('unknown parameter %r' % (name,))
        row = by_name[name]
        if isinstance(row.default, float) and isinstance(value, int) and \
                not isinstance(value, bool):
            value = float(value)
        reason = row.check(value)
        if reason:
            raise ValueError(reason)
        merged[name] = value
    return merged


@dataclass(frozen=True)
class SimConfig:
    """What the world is built with besides the world file (World's keyword arguments)."""

    n_beams: int = spec(12, 'Range beams evenly around the body, beam i at -pi + i 2 pi / n.',
                        min=1, max=4096)
    range_max: float = spec(6.0, 'Maximum range (m); no return within it reads +inf.',
                            min=1e-3, max=1e4)
    range_min: float = spec(0.0, 'Minimum range (m); a true range below it reads -inf.',
                            min=0.0, max=1e4)
    noise_std: float = spec(0.0, 'Std dev (m) of seeded Gaussian range noise.', min=0.0,
                            max=10.0)
    control_period: float = spec(CONTROL_PERIOD, 'Sim seconds per control step (one command).',
                                 min=1e-3, max=60.0)
    substeps: int = spec(10, 'Collision-checked sub-steps per control period.', min=1,
                         max=1000)
    max_linear: float = spec(1.0, 'Linear velocity limit (m/s); commands are clamped.',
                             min=1e-3, max=1000.0)
    max_angular: float = spec(2.0 * math.pi, 'Angular velocity limit (rad/s); commands are '
                              'clamped, slower turns span several control periods.',
                              min=1e-3, max=1000.0)
    episode_timeout: float = spec(0.0, 'Sim seconds before an episode ends with timeout; 0: '
                                  "the world file's episode_timeout, else 120 s.",
                                  min=0.0, max=1e9, constraint='0 or >= control_period')
    stop_on_collision: bool = spec(False, 'End the episode (outcome collision) at the first '
                                   'contact.')


MODES = ('lockstep', 'realtime')
# The world keyword arguments (named as the sim node's parameters).
WORLD_KEYS = tuple(p.name for p in table(SimConfig))
SIM_PARAMS = (
    Param('world', 'one_obstacle', 'Shipped world name (sim_node/worlds) or path to a world '
          'YAML.', constraint='a shipped name or a readable .yaml path'),
    Param('seed', 0, 'Seed of start jitter and sensor noise.', min=0, max=INT_MAX),
    Param('robots', 0, 'Robots of the world to simulate: 0 every robot it lists, N its first '
          'N (a one-robot world has 1).', min=0, max=256),
) + table(SimConfig) + (
    Param('mode', 'lockstep', 'lockstep (wait for each command) or realtime (steady timer).',
          choices=MODES),
    Param('real_time_factor', 1.0, 'Realtime mode: sim seconds per wall second.', min=1e-2,
          max=1000.0),
    Param('cmd_timeout', 1.0, 'Realtime mode: a command older than this (sim s) stops the '
          'robot.', min=0.0, max=1e6),
    Param('lockstep_timeout', 2.0, 'Lockstep mode: wall s to wait for a command before '
          'holding still.', min=1e-3, max=3600.0),
    Param('lockstep_resend', 0.25, 'Lockstep mode: wall s after which an observation still '
          'without its command is published again (the same stamp: a reader that matched too '
          'late for it, or lost it, gets it; the controller and the critic drop repeats), '
          'until lockstep_timeout. 0: off.', min=0.0, max=3600.0),
    Param('startup_readers', 1, 'Lockstep start-up: matched readers each of scan and odom '
          'must have before the first observation (at most lockstep_timeout).', min=1,
          max=1000),
    Param('paused', False, 'Stop stepping (services and parameters still work).'),
    Param('max_episodes', 0, 'After this many episodes end, publish finished and pause (0: no '
          'limit).', min=0, max=INT_MAX),
)
