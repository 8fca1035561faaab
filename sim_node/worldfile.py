"""World files: the YAML schema of DESIGN.md section 3, loaded safely and validated.

Pure Python (PyYAML only): no pymunk, no rclpy. Every validation error is a `WorldError` whose
message names the file and the field, e.g. ``one_obstacle.yaml: obstacles[1].radius: must be > 0``.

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
"""
from dataclasses import dataclass
import math
import os
from typing import Optional, Tuple, Union

import yaml

from sim_node import geometry

WORLDS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'worlds')

# Limits that reject absurd worlds (typos such as 2000 instead of 20.0, or a million obstacles).
MIN_SIZE = 1.0
MAX_SIZE = 1000.0
MAX_OBSTACLES = 10000
MAX_POLYGON_POINTS = 64
MAX_FILE_BYTES = 1 << 20
# Obstacles may stick out of the arena, but not absurdly far (coordinates within this margin).
COORD_MARGIN = 100.0
# The robot disc at the nominal start must be at least this far (m) from every obstacle and wall.
START_CLEARANCE = 1e-3


class WorldError(ValueError):
    """A world file that cannot be read or does not follow the schema."""


@dataclass(frozen=True)
class Circle:
    """A static disc obstacle."""

    center: Tuple[float, float]
    radius: float


@dataclass(frozen=True)
class Box:
    """A static rectangle of full side lengths `size` centred at `center`, rotated by `angle`."""

    center: Tuple[float, float]
    size: Tuple[float, float]
    angle: float = 0.0

    def vertices(self) -> Tuple[Tuple[float, float], ...]:
        """Corners in world coordinates, counter-clockwise."""
        return geometry.box_vertices(self.center, self.size, self.angle)


@dataclass(frozen=True)
class Polygon:
    """A static convex polygon (vertices in world coordinates, counter-clockwise)."""

    points: Tuple[Tuple[float, float], ...]

    def vertices(self) -> Tuple[Tuple[float, float], ...]:
        return self.points


Obstacle = Union[Circle, Box, Polygon]


@dataclass(frozen=True)
class WorldSpec:
    """A validated world: arena, robot, start distribution, goal and static obstacles."""

    name: str
    size: Tuple[float, float]
    robot_radius: float
    start: Tuple[float, float, float]
    start_jitter: Tuple[float, float, float]
    goal: Tuple[float, float]
    goal_radius: float
    obstacles: Tuple[Obstacle, ...] = ()
    source: Optional[str] = None


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate mapping keys (PyYAML keeps the last silently)."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # unhashable key; let the default constructor report it
            duplicate = False
        if duplicate:
            raise yaml.constructor.ConstructorError(
                None, None, 'duplicate key %r' % (key,), key_node.start_mark)
        try:
            seen.add(key)
        except TypeError:
            pass
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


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
                self.fail(field, 'keys must be strings, got %r' % (key,))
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
        value = float(value)
        if not math.isfinite(value):
            self.fail(field, 'must be finite, got %r' % value)
        if low is not None and (value <= low if low_open else value < low):
            self.fail(field, 'must be %s %g, got %g' % ('>' if low_open else '>=', low, value))
        if high is not None and value > high:
            self.fail(field, 'must be <= %g, got %g' % (high, value))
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
    """Load and validate a world file; a bare name resolves to a shipped world."""
    path = resolve_world_path(name_or_path)
    label = os.path.basename(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise WorldError('%s: file is %d bytes, more than the %d allowed'
                             % (label, size, MAX_FILE_BYTES))
        with open(path, 'r', encoding='utf-8') as stream:
            text = stream.read()
    except WorldError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise WorldError('%s: cannot read world file: %s' % (path, exc)) from exc
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: no Python objects
    except yaml.YAMLError as exc:
        raise WorldError('%s: invalid YAML: %s' % (label, ' '.join(str(exc).split()))) from exc
    return parse_world(data, source=os.path.abspath(path))


def parse_world(data, source=None):
    """Validate the parsed YAML document `data` (a dict) and return a WorldSpec."""
    label = os.path.basename(source) if source else '<world>'
    c = _Checker(label)
    if data is None:
        c.fail('', 'empty world file')
    c.mapping(data, '', required=('size', 'robot', 'goal'), optional=('name', 'obstacles'))

    default_name = os.path.splitext(label)[0] if source else 'world'
    name = data.get('name', default_name)
    if not isinstance(name, str) or not name.strip():
        c.fail('name', 'must be a non-empty string, got %r' % (name,))

    w, h = c.vector(data['size'], 'size', 2, low=MIN_SIZE, high=MAX_SIZE)

    robot = c.mapping(data['robot'], 'robot', required=('radius', 'start'),
                      optional=('start_jitter',))
    radius = c.number(robot['radius'], 'robot.radius', low=0.0, low_open=True,
                      high=min(w, h) / 4.0)
    start = c.vector(robot['start'], 'robot.start', 3)
    jitter = (0.0, 0.0, 0.0)
    if 'start_jitter' in robot:
        jx, jy, jyaw = c.vector(robot['start_jitter'], 'robot.start_jitter', 3, low=0.0)
        if jyaw > 2.0 * math.pi + 1e-6:
            c.fail('robot.start_jitter[2]', 'yaw jitter must be <= 2*pi, got %g' % jyaw)
        jitter = (jx, jy, jyaw)

    goal = c.mapping(data['goal'], 'goal', required=('position', 'radius'))
    goal_pos = c.vector(goal['position'], 'goal.position', 2)
    goal_radius = c.number(goal['radius'], 'goal.radius', low=0.0, low_open=True,
                           high=min(w, h) / 2.0)

    raw_obstacles = data.get('obstacles', [])
    if raw_obstacles is None:
        raw_obstacles = []
    if not isinstance(raw_obstacles, list):
        c.fail('obstacles', 'must be a list, got %s' % _type_name(raw_obstacles))
    if len(raw_obstacles) > MAX_OBSTACLES:
        c.fail('obstacles', 'at most %d obstacles, got %d' % (MAX_OBSTACLES, len(raw_obstacles)))
    lo = (-COORD_MARGIN, -COORD_MARGIN)
    hi = (w + COORD_MARGIN, h + COORD_MARGIN)
    obstacles = tuple(_parse_obstacle(c, o, 'obstacles[%d]' % i, lo, hi, max(w, h))
                      for i, o in enumerate(raw_obstacles))

    # Placement: the robot disc at the start and the goal point lie inside the walls and free.
    x, y, _ = start
    rc = radius + START_CLEARANCE
    if not (rc <= x <= w - rc and rc <= y <= h - rc):
        c.fail('robot.start', 'robot disc at (%g, %g) with radius %g is outside the walls '
               '[0, %g] x [0, %g]' % (x, y, radius, w, h))
    jx, jy, _ = jitter
    if not (x - jx >= radius and x + jx <= w - radius
            and y - jy >= radius and y + jy <= h - radius):
        c.fail('robot.start_jitter', 'start +- jitter reaches outside the walls '
               '(x in [%g, %g], y in [%g, %g] with robot radius %g)'
               % (x - jx, x + jx, y - jy, y + jy, radius))
    gx, gy = goal_pos
    if not (0.0 < gx < w and 0.0 < gy < h):
        c.fail('goal.position', '(%g, %g) is outside the walls [0, %g] x [0, %g]'
               % (gx, gy, w, h))
    for i, obs in enumerate(obstacles):
        d = geometry.distance_to_obstacle((x, y), obs)
        if d < rc:
            c.fail('robot.start', 'robot disc at (%g, %g) overlaps or touches obstacles[%d] '
                   '(centre clearance %.3g < radius %g + %g)'
                   % (x, y, i, d, radius, START_CLEARANCE))
        if geometry.distance_to_obstacle((gx, gy), obs) <= 0.0:
            c.fail('goal.position', '(%g, %g) is inside obstacles[%d]' % (gx, gy, i))
    if math.hypot(x - gx, y - gy) <= goal_radius:
        c.fail('robot.start', 'start (%g, %g) is already inside the goal radius' % (x, y))

    return WorldSpec(name=name.strip(), size=(w, h), robot_radius=radius,
                     start=(float(x), float(y), float(start[2])), start_jitter=jitter,
                     goal=(gx, gy), goal_radius=goal_radius, obstacles=obstacles,
                     source=source)


def _parse_obstacle(c, obs, field, lo, hi, max_extent):
    if not isinstance(obs, dict):
        c.fail(field, 'must be a mapping, got %s' % _type_name(obs))
    kind = obs.get('type')
    if 'type' not in obs:
        c.fail(field + '.type', 'missing required key (circle, box or polygon)')
    if kind == 'circle':
        c.mapping(obs, field, required=('type', 'center', 'radius'))
        center = _point(c, obs['center'], field + '.center', lo, hi)
        r = c.number(obs['radius'], field + '.radius', low=0.0, low_open=True, high=max_extent)
        return Circle(center=center, radius=r)
    if kind == 'box':
        c.mapping(obs, field, required=('type', 'center', 'size'), optional=('angle',))
        center = _point(c, obs['center'], field + '.center', lo, hi)
        size = c.vector(obs['size'], field + '.size', 2, low=0.0, low_open=True,
                        high=2.0 * max_extent)
        angle = c.number(obs.get('angle', 0.0), field + '.angle', low=-100.0, high=100.0)
        return Box(center=center, size=size, angle=angle)
    if kind == 'polygon':
        c.mapping(obs, field, required=('type', 'points'))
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
    c.fail(field + '.type', 'must be circle, box or polygon, got %r' % (kind,))


def _point(c, value, field, lo, hi):
    p = c.vector(value, field, 2)
    for i in range(2):
        if not lo[i] <= p[i] <= hi[i]:
            c.fail('%s[%d]' % (field, i), '%g is absurdly far outside the arena' % p[i])
    return p
