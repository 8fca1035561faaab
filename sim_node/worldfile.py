"""World files: the YAML schema of DESIGN.md section 3, loaded safely and validated.

Pure Python (PyYAML only): no pymunk, no rclpy. Every validation error is a `WorldError` whose
message names the file and the field, e.g. ``one_obstacle.yaml: obstacles[1].radius: must be > 0``.

Hardened against hostile files (limits below, rules in docs/hardening.md): the reader
reads at most MAX_FILE_BYTES + 1 bytes for real (devices and pipes too) within READ_TIMEOUT; the
YAML layer composes values from libyaml's events itself, without recursion, refusing anchors and
aliases (no alias is ever expanded), non-core tags, several documents, duplicate or collection
keys, and more than MAX_DEPTH / MAX_NODES / MAX_ITEMS / MAX_SCALAR_CHARS; every message is one
line of at most MAX_MESSAGE_CHARS characters. ``load_world`` raises nothing but WorldError.

Schema (metres, radians; walls around [0, w] x [0, h])::

    name: one_obstacle                 # optional, defaults to the file stem
    size: [20.0, 20.0]
    robot:
      radius: 0.2
      start: [2.0, 2.0, 0.0]           # x, y, yaw
      start_jitter: [1.0, 1.0, 3.1416] # optional, uniform +- per episode, seeded
    goal: {position: [18.0, 18.0], radius: 0.5}
    obstacles:                         # optional
      - {type: circle, center: [10.0, 10.0], radius: 2.5}
      - {type: box, center: [5.0, 14.0], size: [1.0, 3.0], angle: 0.3}   # angle optional
      - {type: polygon, points: [[12, 3], [15, 3], [13.5, 6]]}           # convex
      - {type: circle, center: [4.0, 1.0], radius: 0.4,                  # moving (an extension)
         motion: {waypoints: [[4.0, 7.0]], speed: 0.4, loop: false}}     # loop optional
    doors:                             # optional: boxes closed, then open (an extension)
      - {name: door1, center: [6.0, 4.0], size: [0.3, 1.2], angle: 0.0, closed_until_episode: 5}
    episode_timeout: 120.0             # optional, sim s (0 < t <= 1e6); World's default

Several robots (an extension: the paper has one) replace ``robot:`` and ``goal:`` with a list,
each entry the one-robot form plus a name and its own goal::

    robots:
      - {name: robot1, radius: 0.2, start: [2.0, 5.0, 0.0], start_jitter: [0.2, 0.2, 0.3],
         goal: {position: [18.0, 5.0], radius: 0.5}}
      - {name: robot2, radius: 0.2, start: [10.0, 1.5, 1.5708],
         goal: {position: [10.0, 9.0], radius: 0.5}}

Names are ROS name tokens (they prefix the robot's topics and frames: ``robot1/scan``,
``robot1/base_link``), unique, at most MAX_ROBOTS robots. Each robot's start and goal are
checked as the one robot's are, and the start areas (start +- jitter, widened by the radius)
of two robots must not overlap, so every robot's draw is independent of the others'. A
``robot:`` world is one robot named '' (no prefix: the topics of a one-robot sim).

A door is a box inside the walls, closed (an obstacle) in episodes 0 .. closed_until_episode - 1
and open (no shape) from then on; without closed_until_episode it is closed unless toggled
(World.set_door). name defaults to door<i>, angle to 0. The start disc and the goal must be
clear of every door.

An obstacle with a `motion` moves (an extension): the shape as given is its pose at the start of
every episode; its reference point (circle or box centre, polygon centroid) goes from there
through `waypoints` in order at `speed` m/s (>= 0; 0 = still, a static obstacle), back to the
start and round again with `loop: true`, or back and forth along the path (start -> last
waypoint -> start ...) with `loop: false` (the default). It only translates. The start point and
every waypoint lie inside the walls (so does the whole path), at most MAX_WAYPOINTS of them, and
the path is not of zero length. The robot's start must be clear of its start pose; the goal may
lie on its way (a still one must not hold the goal).
"""
import dataclasses
from dataclasses import dataclass
import datetime
import math
import os
import re
import select
import stat
import time
from typing import Optional, Tuple, Union

import yaml

from sim_node import geometry

WORLDS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'worlds')

# Limits that reject absurd worlds (typos such as 2000 instead of 20.0, or a million obstacles).
MIN_SIZE = 1.0
MAX_SIZE = 1000.0
MAX_OBSTACLES = 10000
MAX_POLYGON_POINTS = 64
# Obstacles may stick out of the arena, but not absurdly far (coordinates within this margin).
COORD_MARGIN = 100.0
# The robot disc at the nominal start must be at least this far (m) from every obstacle and wall.
START_CLEARANCE = 1e-3
# A world's own episode_timeout (sim s): above this it is a typo (a million seconds is 11 days).
MAX_EPISODE_TIMEOUT = 1e6
# Doors: each gets a ROS service in the sim node, so a few hundred at most, named as a ROS name
# token (letters, digits, _; a letter first) of at most MAX_DOOR_NAME characters (robots too).
MAX_DOORS = 256
MAX_DOOR_NAME = 64
_DOOR_NAME = re.compile(r'[A-Za-z][A-Za-z0-9_]*\Z')
MAX_EPISODE = 2 ** 31 - 1
# Robots of one world: each is a set of topics of the sim node and a controller and a critic.
MAX_ROBOTS = 256
# Moving obstacles: waypoints of one path, and a speed (m/s) above which it is a typo (the robot
# does at most 1 m/s by default).
MAX_WAYPOINTS = 64
MAX_OBSTACLE_SPEED = 1000.0

# Limits of the reader and the YAML layer (hostile files). Each refusal is a one-line
# WorldError within a fraction of a second and a few MB (benchmarks/bench_worldfile.py).
# Bytes read at most: the reader reads limit + 1 bytes for real (devices and pipes report no
# size), never trusting st_size.
MAX_FILE_BYTES = 1 << 20
# Wall seconds the reader waits for a pipe or a device to deliver the file (a FIFO with a slow
# or silent writer, a terminal).
READ_TIMEOUT = 1.0
# Nesting of YAML collections (the schema needs 5: world > obstacles > obstacle > motion >
# waypoints > point).
MAX_DEPTH = 16
# YAML nodes (scalars and collections) in the document: 10,000 circles need 70,000.
MAX_NODES = 200_000
# Entries of one sequence or mapping: twice the longest legitimate list (the obstacles), so a
# list just over MAX_OBSTACLES still gets the schema's message naming the field.
MAX_ITEMS = 2 * MAX_OBSTACLES
# Characters of one scalar (names, keys, numbers).
MAX_SCALAR_CHARS = 256
# Characters of an error message (longer ones are cut, and every message is one line).
MAX_MESSAGE_CHARS = 300


def _one_line(message, limit=MAX_MESSAGE_CHARS):
    """``message`` on one line (whitespace runs collapsed), cut to ``limit`` characters."""
    text = ' '.join(str(message).split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


class WorldError(ValueError):
    """A world file that cannot be read or does not follow the schema.

    The message is always one line of at most MAX_MESSAGE_CHARS characters.
    """

    def __init__(self, message=''):
        super().__init__(_one_line(message))


@dataclass(frozen=True)
class Motion:
    """The path of a moving obstacle's reference point: from where the file puts it through
    `waypoints` at `speed` m/s, closed back to the start (`loop`) or back and forth."""

    waypoints: Tuple[Tuple[float, float], ...]
    speed: float
    loop: bool = False


@dataclass(frozen=True)
class Circle:
    """A disc obstacle (moving along `motion` if it has one)."""

    center: Tuple[float, float]
    radius: float
    motion: Optional[Motion] = None


class _Rectangle:
    """A rectangle's corners, for a dataclass with the fields `center`, `size` (full side
    lengths) and `angle` (a box obstacle, a door)."""

    def vertices(self) -> Tuple[Tuple[float, float], ...]:
        """Corners in world coordinates, counter-clockwise."""
        return geometry.box_vertices(self.center, self.size, self.angle)


@dataclass(frozen=True)
class Box(_Rectangle):
    """A rectangle of full side lengths `size` centred at `center`, rotated by `angle`."""

    center: Tuple[float, float]
    size: Tuple[float, float]
    angle: float = 0.0
    motion: Optional[Motion] = None


@dataclass(frozen=True)
class Polygon:
    """A convex polygon (vertices in world coordinates, counter-clockwise)."""

    points: Tuple[Tuple[float, float], ...]
    motion: Optional[Motion] = None

    def vertices(self) -> Tuple[Tuple[float, float], ...]:
        return self.points


Obstacle = Union[Circle, Box, Polygon]


def reference_point(obstacle):
    """The point a moving obstacle's path moves: a circle's or box's centre, a polygon's
    centroid."""
    if isinstance(obstacle, Polygon):
        return geometry.polygon_centroid(obstacle.points)
    return (float(obstacle.center[0]), float(obstacle.center[1]))


def is_moving(obstacle):
    """True for an obstacle with a motion of speed > 0 (speed 0 makes it a static one)."""
    return obstacle.motion is not None and obstacle.motion.speed > 0.0


@dataclass(frozen=True)
class Door(_Rectangle):
    """A box that is closed (an obstacle) before episode `closed_until_episode` and open from
    it on; None: closed unless toggled at run time."""

    name: str
    center: Tuple[float, float]
    size: Tuple[float, float]
    angle: float = 0.0
    closed_until_episode: Optional[int] = None

    def closed_in(self, episode):
        """True when the schedule keeps the door closed in `episode`."""
        return self.closed_until_episode is None or episode < self.closed_until_episode


@dataclass(frozen=True)
class RobotSpec:
    """One robot of a world: its name ('' for the one robot of a ``robot:`` file), disc radius,
    start distribution and goal."""

    name: str
    radius: float
    start: Tuple[float, float, float]
    start_jitter: Tuple[float, float, float]
    goal: Tuple[float, float]
    goal_radius: float


@dataclass(frozen=True)
class WorldSpec:
    """A validated world: arena, robots, start distributions, goals and obstacles.

    ``robot_radius``, ``start``, ``start_jitter``, ``goal`` and ``goal_radius`` are those of
    the first robot (the one robot of a ``robot:`` file); ``robots`` lists every robot.
    """

    name: str
    size: Tuple[float, float]
    robot_radius: float
    start: Tuple[float, float, float]
    start_jitter: Tuple[float, float, float]
    goal: Tuple[float, float]
    goal_radius: float
    obstacles: Tuple[Obstacle, ...] = ()
    source: Optional[str] = None
    episode_timeout: Optional[float] = None     # sim s; None: the World's default (120 s)
    doors: Tuple[Door, ...] = ()
    robots: Tuple[RobotSpec, ...] = ()

    def __post_init__(self):
        if not self.robots:     # built by hand with the one-robot fields: that one robot
            object.__setattr__(self, 'robots', (RobotSpec(
                '', self.robot_radius, tuple(self.start), tuple(self.start_jitter),
                tuple(self.goal), self.goal_radius),))

    @property
    def robot_names(self):
        """The robots' names in file order ('' for a one-robot file)."""
        return tuple(r.name for r in self.robots)

    def first_robots(self, n):
        """This world with its first ``n`` robots only (ValueError when it lists fewer)."""
        if not 1 <= n <= len(self.robots):
            raise ValueError('world %s lists %d robot%s; %d asked for'
                             % (self.name, len(self.robots), '' if len(self.robots) == 1
                                else 's', n))
        if n == len(self.robots):
            return self
        return dataclasses.replace(self, robots=self.robots[:n])

    def for_robot(self, index):
        """This world as robot ``index`` alone sees its task: its start and goal in the
        one-robot fields (the obstacles and doors unchanged, the other robots left out)."""
        r = self.robots[index]
        return dataclasses.replace(self, robot_radius=r.radius, start=r.start,
                                   start_jitter=r.start_jitter, goal=r.goal,
                                   goal_radius=r.goal_radius, robots=(r,))


class _Checker:
    """Type and range checks that raise WorldError('<file>: <field>: <reason>')."""

    def __init__(self, label):
        self.label = label

    def fail(self, field, reason):
        raise WorldError('%s: %s: %s' % (self.label, field, reason) if field
                         else '%s: %s' % (self.label, reason))

    def mapping(self, value, field, required, optional=()):
        if not isinstance(value, dict):
            self.fail(field, 'must be a mapping, got %s' % _type_name(value))
        for key in value:
            if not isinstance(key, str):
                self.fail(field, 'keys must be strings, got %s' % _brief(key))
        unknown = sorted(set(value) - set(required) - set(optional))
        if unknown:
            allowed = ', '.join(sorted(set(required) | set(optional)))
            self.fail(_join(field, unknown[0]), 'unknown key (allowed: %s)' % allowed)
        for key in required:
            if key not in value:
                self.fail(_join(field, key), 'missing required key')
        return value

    def number(self, value, field, low=None, high=None, low_open=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            hint = ''
            if isinstance(value, str):
                try:
                    float(value)
                    hint = ' (YAML 1.1 reads numbers like 1e-3 as strings: write 1.0e-3)'
                except ValueError:
                    pass
            self.fail(field, 'must be a number, got %s%s' % (_type_name(value), hint))
        try:
            value = float(value)
        except OverflowError:                  # an int beyond the float range
            value = math.inf if value > 0 else -math.inf
        if not math.isfinite(value):
            self.fail(field, 'must be finite, got %r' % value)
        if low is not None and (value <= low if low_open else value < low):
            self.fail(field, 'must be %s %g, got %g' % ('>' if low_open else '>=', low, value))
        if high is not None and value > high:
            self.fail(field, 'must be <= %g, got %g' % (high, value))
        return value

    def entries(self, value, field, noun, most, kind=None):
        """`value` if it is a list of at most `most` `noun`; with `kind` (what they are) it
        must not be empty either."""
        if kind is None:
            if not isinstance(value, list):
                self.fail(field, 'must be a list, got %s' % _type_name(value))
        elif not isinstance(value, list) or not value:
            self.fail(field, 'must be a non-empty list of %s, got %s' % (kind, _brief(value)))
        if len(value) > most:
            self.fail(field, 'at most %d %s, got %d' % (most, noun, len(value)))
        return value

    def vector(self, value, field, length, **limits):
        if not isinstance(value, (list, tuple)):
            self.fail(field, 'must be a list of %d numbers, got %s' % (length, _type_name(value)))
        if len(value) != length:
            self.fail(field, 'must have %d numbers, got %d' % (length, len(value)))
        return tuple(self.number(v, '%s[%d]' % (field, i), **limits) for i, v in enumerate(value))


def _join(field, key):
    return '%s.%s' % (field, key) if field else key


def _type_name(value):
    return 'null' if value is None else type(value).__name__


def list_worlds():
    """Names of the worlds shipped in sim_node/worlds, sorted."""
    try:
        names = os.listdir(WORLDS_DIR)
    except OSError:
        return []
    return sorted(n[:-5] for n in names if n.endswith('.yaml'))


def resolve_world_path(name_or_path):
    """A bare name ('one_obstacle') -> the shipped file; anything with a slash or .yaml -> path."""
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise WorldError('world must be a name or a path, got %s' % _type_name(name_or_path))
    text = os.fspath(name_or_path)
    if not text:
        raise WorldError('world name is empty (shipped: %s)' % ', '.join(list_worlds()))
    if os.sep in text or '/' in text or text.endswith(('.yaml', '.yml')):
        return text
    if text not in list_worlds():
        raise WorldError('%s: no such shipped world (shipped: %s; or give a path to a .yaml)'
                         % (text, ', '.join(list_worlds())))
    return os.path.join(WORLDS_DIR, text + '.yaml')


def load_world(name_or_path):
    """Load and validate a world file; a bare name resolves to a shipped world.

    Raises only WorldError (one line), also for hostile files: see read_world_text and
    parse_yaml for the limits.
    """
    path = resolve_world_path(name_or_path)
    label = os.path.basename(path)
    text = read_world_text(path)
    try:
        data = parse_yaml(text, label)
        return parse_world(data, source=os.path.abspath(path))
    except (RecursionError, MemoryError, OverflowError) as exc:   # last resort, never expected
        raise WorldError('%s: world file too complex (%s)' % (label, type(exc).__name__)) from None


def read_world_text(path, limit=MAX_FILE_BYTES, timeout=READ_TIMEOUT):
    """The text of ``path``: at most ``limit`` bytes of UTF-8, read within ``timeout`` seconds.

    Reads for real (``limit + 1`` bytes at most) instead of trusting ``st_size``, which is 0
    for devices (``/dev/zero``) and pipes. The file is opened non-blocking, so a FIFO without a
    writer reads as empty instead of hanging, and a silent writer runs into the timeout.
    """
    label = os.path.basename(os.fspath(path))
    flags = os.O_RDONLY | getattr(os, 'O_NONBLOCK', 0) | getattr(os, 'O_CLOEXEC', 0)
    try:
        fd = os.open(path, flags)
    except (OSError, ValueError) as exc:       # ValueError: a NUL byte in the path
        raise WorldError('%s: cannot read world file: %s' % (path, exc)) from None
    chunks, total = [], 0
    deadline = time.monotonic() + timeout
    try:
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            raise WorldError('%s: cannot read world file: is a directory' % (path,))
        while total <= limit:
            try:
                chunk = os.read(fd, limit + 1 - total)
            except BlockingIOError:
                chunk = None
            if chunk == b'':
                break                            # end of file
            if chunk:
                chunks.append(chunk)
                total += len(chunk)
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise WorldError('%s: cannot read world file: no end of file within %g s '
                                 '(a pipe or a device?)' % (label, timeout))
            if chunk is None:
                select.select([fd], [], [], min(remaining, 0.05))
    except OSError as exc:
        raise WorldError('%s: cannot read world file: %s' % (path, exc)) from None
    finally:
        os.close(fd)
    if total > limit:
        raise WorldError('%s: file is larger than the %d bytes allowed' % (label, limit))
    try:
        return b''.join(chunks).decode('utf-8')
    except UnicodeDecodeError as exc:
        raise WorldError('%s: cannot read world file: not UTF-8 (%s)' % (label, exc)) from None


# Explicit tags a world file may use (the YAML core schema); any other is refused.
_CORE = 'tag:yaml.org,2002:'
_SCALAR_TAGS = tuple(_CORE + t for t in ('str', 'int', 'float', 'bool', 'null'))
_COLLECTION_TAGS = {yaml.SequenceStartEvent: _CORE + 'seq', yaml.MappingStartEvent: _CORE + 'map'}
# Implicitly resolved tags that become values; every other resolution (timestamp, merge key
# '<<', value key '=') stays a plain string.
_IMPLICIT = {_CORE + t for t in ('int', 'float', 'bool', 'null')}
_EventParser = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)  # libyaml: 20x faster events
_NO_KEY = object()
# Fast paths for plain numbers, read exactly as PyYAML's YAML 1.1 resolver and constructor
# read them (decimal ints without a leading 0, which would be octal; floats with a dot and an
# optional signed exponent; a leading dot takes no sign). Everything else goes through the
# resolver (a test compares both on random strings).
_PLAIN_INT = re.compile(r'[-+]?(?:0|[1-9][0-9]*)\Z')
_PLAIN_FLOAT = re.compile(r'(?:[-+]?[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+][0-9]+)?\Z')


class _Composer:
    """Builds Python values from YAML parser events, iteratively and within the limits.

    Differences from yaml.safe_load, all refusals: anchors and aliases (so no alias expansion,
    ever: billion laughs), explicit tags outside the core schema, more than one document,
    duplicate keys, collections as mapping keys, nesting deeper than MAX_DEPTH, more than
    MAX_NODES nodes, collections of more than MAX_ITEMS entries, scalars longer than
    MAX_SCALAR_CHARS. No recursion, so no depth can exhaust the stack.
    """

    def __init__(self, label):
        self.label = label
        self.resolver = yaml.resolver.Resolver()
        self.constructor = yaml.constructor.SafeConstructor()

    def fail(self, event, reason):
        line = '' if event is None or event.start_mark is None else \
            'line %d: ' % (event.start_mark.line + 1)
        raise WorldError('%s: invalid YAML: %s%s' % (self.label, line, reason))

    def compose(self, text):
        parser = _EventParser(text)
        try:
            return self._run(parser)
        except yaml.YAMLError as exc:
            raise WorldError('%s: invalid YAML: %s' % (self.label, exc)) from None
        finally:
            parser.dispose()

    def _run(self, parser):
        root, documents, nodes = None, 0, 0
        stack = []                   # [container, pending key] per open collection
        get_event = parser.get_event
        while True:
            event = get_event()
            kind = type(event)
            if kind is yaml.ScalarEvent:
                if event.anchor is not None:
                    self.fail(event, 'anchors (&%s) are not allowed' % _brief_text(event.anchor))
                nodes += 1
                if nodes > MAX_NODES:
                    self.fail(event, 'more than %d nodes' % MAX_NODES)
                value = self._scalar(event)
            elif kind is yaml.SequenceEndEvent or kind is yaml.MappingEndEvent:
                value = stack.pop()[0]
            elif kind is yaml.SequenceStartEvent or kind is yaml.MappingStartEvent:
                if event.anchor is not None:
                    self.fail(event, 'anchors (&%s) are not allowed' % _brief_text(event.anchor))
                nodes += 1
                if nodes > MAX_NODES:
                    self.fail(event, 'more than %d nodes' % MAX_NODES)
                self._check_collection(event, stack)
                stack.append([{} if kind is yaml.MappingStartEvent else [], _NO_KEY])
                continue
            elif kind is yaml.AliasEvent:
                self.fail(event, 'aliases (*%s) are not allowed' % _brief_text(event.anchor))
            elif kind is yaml.DocumentStartEvent:
                documents += 1
                if documents > 1:
                    self.fail(event, 'more than one YAML document')
                continue
            elif kind is yaml.StreamEndEvent:
                return root
            else:                    # stream start, document end
                continue
            if not stack:
                root = value
                continue
            top = stack[-1]
            container = top[0]
            if type(container) is list:
                container.append(value)
                if len(container) > MAX_ITEMS:
                    self.fail(event, 'a sequence of more than %d entries' % MAX_ITEMS)
            elif top[1] is _NO_KEY:
                if value in container:
                    self.fail(event, 'duplicate key %s' % _brief(value))
                top[1] = value
            else:
                container[top[1]] = value
                top[1] = _NO_KEY
                if len(container) > MAX_ITEMS:
                    self.fail(event, 'a mapping of more than %d entries' % MAX_ITEMS)

    def _check_collection(self, event, stack):
        tag = event.tag
        if tag is not None and tag not in ('!', _COLLECTION_TAGS[type(event)]):
            self.fail(event, 'tag %s is not allowed' % _tag_text(tag))
        if len(stack) >= MAX_DEPTH:
            self.fail(event, 'nested deeper than %d levels' % MAX_DEPTH)
        if stack and isinstance(stack[-1][0], dict) and stack[-1][1] is _NO_KEY:
            self.fail(event, 'mapping keys must be scalars')

    def _scalar(self, event):
        value = event.value
        if len(value) > MAX_SCALAR_CHARS:
            self.fail(event, 'a scalar of %d characters (at most %d)'
                      % (len(value), MAX_SCALAR_CHARS))
        tag = event.tag
        if tag is None and event.implicit[0]:     # a plain scalar: the common numbers first
            if _PLAIN_INT.match(value):
                return int(value)
            if _PLAIN_FLOAT.match(value):
                return float(value)
        if tag is None or tag == '!':
            tag = self.resolver.resolve(yaml.ScalarNode, value, event.implicit)
            if tag not in _IMPLICIT:
                return value
        elif tag not in _SCALAR_TAGS:
            self.fail(event, 'tag %s is not allowed' % _tag_text(tag))
        if tag == _CORE + 'str':
            return value
        node = yaml.ScalarNode(tag, value, event.start_mark, event.end_mark)
        try:
            return self.constructor.construct_object(node)
        except (yaml.YAMLError, ValueError, OverflowError) as exc:   # e.g. int('9' * 5000)
            self.fail(event, 'cannot read %s as %s (%s)'
                      % (_brief_text(value), tag[len(_CORE):], type(exc).__name__))


def parse_yaml(text, label='<world>'):
    """The YAML document ``text`` as plain Python values (see _Composer for what is refused)."""
    return _Composer(label).compose(text)


def _brief_text(text, limit=40):
    text = str(text)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _tag_text(tag):
    return _brief_text('!!' + tag[len(_CORE):] if tag.startswith(_CORE) else tag)


def _brief(value):
    """A short description of a value for an error message (never a full repr of a list)."""
    if isinstance(value, (list, tuple, dict)):
        return '%s of %d' % (_type_name(value), len(value))
    if isinstance(value, (str, bool, int, float, datetime.date)) or value is None:
        return _brief_text(repr(value))
    return _type_name(value)


def parse_world(data, source=None):
    """Validate the parsed YAML document `data` (a dict) and return a WorldSpec."""
    label = os.path.basename(source) if source else '<world>'
    c = _Checker(label)
    if data is None:
        c.fail('', 'empty world file')
    c.mapping(data, '', required=('size',),
              optional=('name', 'obstacles', 'doors', 'episode_timeout', 'robot', 'goal',
                        'robots'))
    if 'robots' in data:
        for key in ('robot', 'goal'):
            if key in data:
                c.fail(key, 'give either robots (a list, each robot with its goal) or robot '
                       'and goal, not both')
    else:
        for key in ('robot', 'goal'):
            if key not in data:
                c.fail(key, 'missing required key (or a robots list)')

    default_name = os.path.splitext(label)[0] if source else 'world'
    name = data.get('name', default_name)
    if not isinstance(name, str) or not name.strip():
        c.fail('name', 'must be a non-empty string, got %s' % _brief(name))

    w, h = c.vector(data['size'], 'size', 2, low=MIN_SIZE, high=MAX_SIZE)
    episode_timeout = None
    if data.get('episode_timeout') is not None:
        episode_timeout = c.number(data['episode_timeout'], 'episode_timeout', low=0.0,
                                   low_open=True, high=MAX_EPISODE_TIMEOUT)

    raw_obstacles = data.get('obstacles', [])
    if raw_obstacles is None:
        raw_obstacles = []
    c.entries(raw_obstacles, 'obstacles', 'obstacles', MAX_OBSTACLES)
    lo = (-COORD_MARGIN, -COORD_MARGIN)
    hi = (w + COORD_MARGIN, h + COORD_MARGIN)
    # The robots are checked after the obstacles and doors they must stay clear of.
    obstacles = tuple(_parse_obstacle(c, o, 'obstacles[%d]' % i, lo, hi, (w, h))
                      for i, o in enumerate(raw_obstacles))
    doors = _parse_doors(c, data.get('doors'), w, h)
    if 'robots' in data:
        robots = _parse_robots(c, data['robots'], w, h, obstacles, doors)
    else:
        robots = (_parse_robot(c, data['robot'], data['goal'], '', '', w, h, obstacles, doors),)
    first = robots[0]
    return WorldSpec(name=name.strip(), size=(w, h), robot_radius=first.radius,
                     start=first.start, start_jitter=first.start_jitter, goal=first.goal,
                     goal_radius=first.goal_radius, obstacles=obstacles, source=source,
                     episode_timeout=episode_timeout, doors=doors, robots=robots)


def _parse_robots(c, raw, w, h, obstacles, doors):
    """The `robots` list: one-robot entries with unique names and start areas apart."""
    c.entries(raw, 'robots', 'robots', MAX_ROBOTS, kind='robots')
    robots, names = [], {}
    for i, entry in enumerate(raw):
        field = 'robots[%d]' % i
        c.mapping(entry, field, required=('name', 'radius', 'start', 'goal'),
                  optional=('start_jitter',))
        # It prefixes the robot's topics and frames (robot1/scan, robot1/base_link).
        name = _unique_token(c, field, entry['name'], names, i, 'robot',
                             'it prefixes ROS topics and frames')
        robot = {k: entry[k] for k in ('radius', 'start', 'start_jitter') if k in entry}
        spec = _parse_robot(c, robot, entry['goal'], field + '.', field + '.', w, h, obstacles,
                            doors, name)
        for j, other in enumerate(robots):
            if _start_areas_overlap(spec, other):
                c.fail(field + '.start', 'the start area of %s (start +- jitter, widened by '
                       'its radius) overlaps that of robots[%d] (%s): robots must start apart'
                       % (name, j, other.name))
        robots.append(spec)
    return tuple(robots)


def _unique_token(c, field, name, names, index, what, why):
    """``name`` of entry ``index`` of a list of doors or robots: a ROS name token (letters,
    digits, _; a letter first; at most MAX_DOOR_NAME characters), not yet in ``names`` ({name:
    index}, updated)."""
    if not isinstance(name, str) or len(name) > MAX_DOOR_NAME or not _DOOR_NAME.match(name):
        c.fail(field + '.name', 'must be letters, digits and _ starting with a letter, at most '
               '%d characters (%s), got %s' % (MAX_DOOR_NAME, why, _brief(name)))
    if name in names:
        c.fail(field + '.name', 'duplicate %s name %r (also %ss[%d])'
               % (what, name, what, names[name]))
    names[name] = index
    return name


def _start_areas_overlap(a, b):
    """True when two robots' start boxes (start +- jitter in x and y, widened by the radius
    and START_CLEARANCE) intersect: then a draw of one could touch a draw of the other."""
    for k in range(2):
        reach = a.start_jitter[k] + b.start_jitter[k] + a.radius + b.radius + START_CLEARANCE
        if abs(a.start[k] - b.start[k]) >= reach:
            return False
    return True


def _parse_robot(c, robot, goal, robot_field, goal_field, w, h, obstacles, doors, name=''):
    """One robot and its goal, placed: the start disc and the goal point inside the walls
    and clear of obstacles and doors. Fields are named ``robot.start``, ``goal.position`` in a
    one-robot file and ``robots[i].start``, ``robots[i].goal.position`` in a list."""
    rf = robot_field or 'robot.'
    gf = goal_field + 'goal'
    robot = c.mapping(robot, rf[:-1], required=('radius', 'start'), optional=('start_jitter',))
    radius = c.number(robot['radius'], rf + 'radius', low=0.0, low_open=True,
                      high=min(w, h) / 4.0)
    start = c.vector(robot['start'], rf + 'start', 3)
    jitter = (0.0, 0.0, 0.0)
    if 'start_jitter' in robot:
        jx, jy, jyaw = c.vector(robot['start_jitter'], rf + 'start_jitter', 3, low=0.0)
        if jyaw > 2.0 * math.pi + 1e-6:
            c.fail(rf + 'start_jitter[2]', 'yaw jitter must be <= 2*pi, got %g' % jyaw)
        jitter = (jx, jy, jyaw)

    goal = c.mapping(goal, gf, required=('position', 'radius'))
    goal_pos = c.vector(goal['position'], gf + '.position', 2)
    goal_radius = c.number(goal['radius'], gf + '.radius', low=0.0, low_open=True,
                           high=min(w, h) / 2.0)

    # Placement: the robot disc at the start and the goal point lie inside the walls and free.
    x, y, _ = start
    rc = radius + START_CLEARANCE
    if not (rc <= x <= w - rc and rc <= y <= h - rc):
        c.fail(rf + 'start', 'robot disc at (%g, %g) with radius %g is outside the walls '
               '[0, %g] x [0, %g]' % (x, y, radius, w, h))
    jx, jy, _ = jitter
    if not (x - jx >= radius and x + jx <= w - radius
            and y - jy >= radius and y + jy <= h - radius):
        c.fail(rf + 'start_jitter', 'start +- jitter reaches outside the walls '
               '(x in [%g, %g], y in [%g, %g] with robot radius %g)'
               % (x - jx, x + jx, y - jy, y + jy, radius))
    gx, gy = goal_pos
    if not (0.0 < gx < w and 0.0 < gy < h):
        c.fail(gf + '.position', '(%g, %g) is outside the walls [0, %g] x [0, %g]'
               % (gx, gy, w, h))
    for i, obs in enumerate(obstacles):
        d = geometry.distance_to_obstacle((x, y), obs)
        if d < rc:
            c.fail(rf + 'start', 'robot disc at (%g, %g) overlaps or touches obstacles[%d] '
                   '(centre clearance %.3g < radius %g + %g)'
                   % (x, y, i, d, radius, START_CLEARANCE))
        # A moving obstacle may hold the goal at its start pose: it moves on.
        if not is_moving(obs) and geometry.distance_to_obstacle((gx, gy), obs) <= 0.0:
            c.fail(gf + '.position', '(%g, %g) is inside obstacles[%d]' % (gx, gy, i))
    for i, door in enumerate(doors):
        d = geometry.distance_to_polygon((x, y), door.vertices())
        if d < rc:
            c.fail(rf + 'start', 'robot disc at (%g, %g) overlaps or touches doors[%d] (%s) '
                   '(centre clearance %.3g < radius %g + %g)'
                   % (x, y, i, door.name, d, radius, START_CLEARANCE))
        if geometry.distance_to_polygon((gx, gy), door.vertices()) <= 0.0:
            c.fail(gf + '.position', '(%g, %g) is inside doors[%d] (%s)'
                   % (gx, gy, i, door.name))
    if math.hypot(x - gx, y - gy) <= goal_radius:
        c.fail(rf + 'start', 'start (%g, %g) is already inside the goal radius' % (x, y))
    return RobotSpec(name=name, radius=radius, start=(float(x), float(y), float(start[2])),
                     start_jitter=jitter, goal=(gx, gy), goal_radius=goal_radius)


def _parse_obstacle(c, obs, field, lo, hi, size):
    obstacle = _parse_shape(c, obs, field, lo, hi, max(size))
    if 'motion' not in obs:
        return obstacle
    what = 'centroid' if isinstance(obstacle, Polygon) else 'centre'
    motion = _parse_motion(c, obs['motion'], field, reference_point(obstacle), what, size)
    return dataclasses.replace(obstacle, motion=motion)


def _parse_shape(c, obs, field, lo, hi, max_extent):
    if not isinstance(obs, dict):
        c.fail(field, 'must be a mapping, got %s' % _type_name(obs))
    kind = obs.get('type')
    if 'type' not in obs:
        c.fail(field + '.type', 'missing required key (circle, box or polygon)')
    if kind == 'circle':
        c.mapping(obs, field, required=('type', 'center', 'radius'), optional=('motion',))
        center = _point(c, obs['center'], field + '.center', lo, hi)
        r = c.number(obs['radius'], field + '.radius', low=0.0, low_open=True, high=max_extent)
        return Circle(center=center, radius=r)
    if kind == 'box':
        c.mapping(obs, field, required=('type', 'center', 'size'), optional=('angle', 'motion'))
        center = _point(c, obs['center'], field + '.center', lo, hi)
        size = c.vector(obs['size'], field + '.size', 2, low=0.0, low_open=True,
                        high=2.0 * max_extent)
        angle = c.number(obs.get('angle', 0.0), field + '.angle', low=-100.0, high=100.0)
        return Box(center=center, size=size, angle=angle)
    if kind == 'polygon':
        c.mapping(obs, field, required=('type', 'points'), optional=('motion',))
        pts = obs['points']
        if not isinstance(pts, list):
            c.fail(field + '.points', 'must be a list of [x, y], got %s' % _type_name(pts))
        if not 3 <= len(pts) <= MAX_POLYGON_POINTS:
            c.fail(field + '.points', 'must have 3 to %d points, got %d'
                   % (MAX_POLYGON_POINTS, len(pts)))
        points = tuple(_point(c, p, '%s.points[%d]' % (field, i), lo, hi)
                       for i, p in enumerate(pts))
        area = geometry.signed_area(points)
        if abs(area) < 1e-9:
            c.fail(field + '.points', 'polygon has zero area')
        if area < 0:
            points = points[::-1]  # store counter-clockwise
        if not geometry.is_convex(points):
            c.fail(field + '.points', 'polygon must be convex (split a concave one into '
                   'several convex polygons or boxes)')
        return Polygon(points=points)
    c.fail(field + '.type', 'must be circle, box or polygon, got %s' % _brief(kind))


def _parse_motion(c, raw, field, start, what, size):
    """An obstacle's `motion`: waypoints inside the walls, a speed >= 0, loop a bool."""
    field += '.motion'
    c.mapping(raw, field, required=('waypoints', 'speed'), optional=('loop',))
    w, h = size
    if not (0.0 <= start[0] <= w and 0.0 <= start[1] <= h):
        # The path starts at the obstacle's reference point, which must be inside too.
        c.fail(field, 'the path starts at (%g, %g) (the obstacle\'s %s), outside the walls '
               '[0, %g] x [0, %g]' % (start[0], start[1], what, w, h))
    raw_points = raw['waypoints']
    c.entries(raw_points, field + '.waypoints', 'waypoints', MAX_WAYPOINTS, kind='[x, y]')
    waypoints = []
    for i, value in enumerate(raw_points):
        x, y = c.vector(value, '%s.waypoints[%d]' % (field, i), 2)
        if not (0.0 <= x <= w and 0.0 <= y <= h):
            c.fail('%s.waypoints[%d]' % (field, i), '(%g, %g) is outside the walls [0, %g] x '
                   '[0, %g]' % (x, y, w, h))
        waypoints.append((x, y))
    if all(p == start for p in waypoints):
        c.fail(field + '.waypoints', 'the path has zero length (every waypoint is the start '
               'point; speed 0 keeps an obstacle still)')
    speed = c.number(raw['speed'], field + '.speed', high=MAX_OBSTACLE_SPEED)
    if speed < 0.0:
        c.fail(field + '.speed', 'a negative speed (%g m/s): must be >= 0' % speed)
    loop = raw.get('loop', False)
    if not isinstance(loop, bool):
        c.fail(field + '.loop', 'must be true or false, got %s' % _brief(loop))
    return Motion(waypoints=tuple(waypoints), speed=speed, loop=loop)


def _parse_doors(c, raw, w, h):
    """The `doors` list: boxes inside the walls with unique names and optional schedules."""
    if raw is None:
        return ()
    c.entries(raw, 'doors', 'doors', MAX_DOORS)
    doors, names = [], {}
    for i, entry in enumerate(raw):
        field = 'doors[%d]' % i
        c.mapping(entry, field, required=('center', 'size'),
                  optional=('name', 'angle', 'closed_until_episode'))
        name = entry.get('name', 'door%d' % i)
        if not isinstance(name, str) or not name:
            c.fail(field + '.name', 'must be a non-empty string, got %s' % _brief(name))
        # It names the sim node's service ~/doors/<name>/set_open.
        _unique_token(c, field, name, names, i, 'door', 'it names a ROS service')
        center = c.vector(entry['center'], field + '.center', 2)
        size = c.vector(entry['size'], field + '.size', 2, low=0.0, low_open=True,
                        high=2.0 * max(w, h))
        angle = c.number(entry.get('angle', 0.0), field + '.angle', low=-100.0, high=100.0)
        until = entry.get('closed_until_episode')
        if until is not None and (isinstance(until, bool) or not isinstance(until, int)
                                  or not 0 <= until <= MAX_EPISODE):
            c.fail(field + '.closed_until_episode', 'must be an integer in [0, %d], got %s'
                   % (MAX_EPISODE, _brief(until)))
        door = Door(name=name, center=center, size=size, angle=angle,
                    closed_until_episode=until)
        for vx, vy in door.vertices():
            if not (-1e-9 <= vx <= w + 1e-9 and -1e-9 <= vy <= h + 1e-9):   # rounding
                c.fail(field, 'a door outside the arena: corner (%.3g, %.3g) is outside the '
                       'walls [0, %g] x [0, %g]' % (vx, vy, w, h))
        doors.append(door)
    return tuple(doors)


def _point(c, value, field, lo, hi):
    p = c.vector(value, field, 2)
    for i in range(2):
        if not lo[i] <= p[i] <= hi[i]:
            c.fail('%s[%d]' % (field, i), '%g is absurdly far outside the arena' % p[i])
    return p
