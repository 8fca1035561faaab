"""The simulated robot world: a pymunk space with walls, static obstacles and a disc robot.

Pure core (pymunk + numpy, no rclpy): the ROS node, the critic and the headless experiment runner
all drive this class directly.

Conventions (REP 103): metres, radians, seconds of *sim* time; yaw counter-clockwise from +x,
wrapped to [-pi, pi]. The robot is a disc of the world's `robot_radius` driven as a unicycle by
(linear, angular) velocity.

Motion and collisions. The robot body is a pymunk KINEMATIC circle; pymunk's solver is not used
for it. Each control period is split into `substeps` sub-periods; in each the robot follows the
exact unicycle arc, and the chord of that arc is swept with a pymunk capsule query
(`Space.segment_query_first` with the robot radius). A hit stops the translation at the contact
(minus a 0.1 mm skin) for that sub-period, rotation is never blocked (a disc turning in place
cannot collide). Because the whole displacement is swept, the robot never passes through an
obstacle or a wall at any speed, whatever `substeps` is; `substeps` only sets how closely the
swept path follows the arc when turning while driving. A command with angular == 0 is swept as
one straight segment (identical result, faster). Every accepted position is also checked with a
point query, so the disc never overlaps anything.

Episodes. `World(...)` is built once; `reset()` starts the next episode (the first call starts
episode 0): the start pose is `start +- start_jitter` (uniform, from the world's seeded
Generator; a draw that touches an obstacle or lies in the goal is redrawn). An episode ends with
outcome 'goal' (robot centre within `goal_radius` of the goal, checked continuously along the
path), 'timeout' (`episode_timeout` sim seconds of steps: by default the world file's
`episode_timeout`, else 120 s) or, if `stop_on_collision`, 'collision'. Sim time (`time`)
never goes backwards: it advances by `control_period` per step and by one control period per
`reset()` after the first, so every observation has a distinct time.

Invalid commands. A NaN or infinite linear or angular velocity makes the whole command (0, 0)
for that step and sets `StepResult.invalid_command`; out-of-limit values are clamped (and set
`StepResult.clamped`). Nothing non-finite ever reaches the pose.

Range sensor. `scan()` casts `n_beams` rays from the robot centre at body angles
`angle_min + i * angle_increment`, angle_min = -pi, angle_increment = 2*pi/n (beam n/2 points
straight ahead for even n). The robot's own shape is excluded by a ShapeFilter. REP 117: +inf for
no return within range_max, -inf for a true range below range_min (never with the default
range_min = 0), never NaN. Optional Gaussian noise (seeded, its own stream) is added to finite
returns and clipped to [range_min, range_max].

Doors (an extension: the paper's worlds are static). A door of the world file is a static box
like an obstacle while closed (the beams see it, it blocks motion, a contact counts as a
collision) and no shape at all while open. `reset()` applies the schedule of the new episode
(closed before `closed_until_episode`, open from it on) before the start pose is drawn, so a
jittered start never lies in a closed door. `set_door(name, open)` overrides the schedule at
once and until `restart()`, which returns to the schedule of episode 0. A world without doors
builds exactly the space it always did.

Moving obstacles (an extension too). An obstacle with a `motion` of speed > 0 is a KINEMATIC
body the beams, the sweeps and the point queries see like any obstacle. Its shape as given is
its pose at the start of every episode (`reset()` and `restart()` put it back before the start
pose is drawn, so a jittered start never overlaps it); it then moves its reference point along
its path at its speed (worldfile docstring) in the same substeps as the robot: a World with
moving obstacles always takes `substeps` substeps per step (also for straight or zero
commands), and in each first moves every obstacle, then sweeps the robot against them where
they now are. Blocking rule: an obstacle whose move in a substep would touch the robot disc
(its translation swept against the disc) holds where it is for that substep, so the robot never
overlaps one and is never pushed; that contact counts as a collision of the step exactly as the
robot's own (StepResult.collided, `collisions`, `last_contact`, `stop_on_collision`). A step in
which the episode ends stops there for the obstacles too. A world without moving obstacles
steps exactly as it always did.

Several robots (an extension: the paper has one). A world file's `robots:` list puts several
discs in one space, each a `Robot` (`world.robots`) with its own start distribution (its own
seeded stream), goal, episode state and scan; each robot's queries see everything but its own
disc, so robots see each other on the lidar and collide. Episodes are shared: `reset()` starts
every robot, `step_all(commands)` steps the robots still running together (see its docstring
for the order inside a step), a robot that ends the episode (goal, collision with
stop_on_collision) stays where it stopped, seen and solid, and the episode ends when every
robot has ended it (they all time out together). The doors' schedule and the moving obstacles
are the world's, as with one robot. A World of one robot is the same World as before: the
one-robot properties and `step()` act on `robots[0]`.

Determinism: the same spec, seed, parameters and sequence of calls give bit-identical results.
"""
import bisect
from dataclasses import dataclass
import math
import operator
import os
from typing import Optional, Tuple

import numpy as np
import pymunk

from sim_node.timing import CONTROL_PERIOD  # noqa: F401  (one source of truth, re-exported)
from sim_node.worldfile import (  # noqa: F401  (re-exported: the public API lives here)
    Box, Circle, Door, is_moving, list_worlds, load_world, Motion, parse_world, Polygon,
    reference_point, RobotSpec, WorldError, WorldSpec)

__all__ = ['World', 'Robot', 'RobotSpec', 'StepResult', 'WorldSpec', 'WorldError', 'Circle',
           'Box', 'Polygon', 'Door',
           'Motion', 'load_world', 'parse_world', 'list_worlds', 'OUTCOMES',
           'DEFAULT_EPISODE_TIMEOUT', 'effective_episode_timeout']

OUTCOMES = ('goal', 'timeout', 'collision')
# Sim seconds of an episode when neither the caller nor the world file sets episode_timeout
# (the paper's runs; one figure for every world).
DEFAULT_EPISODE_TIMEOUT = 120.0

_CAT_ROBOT = 0b01
_CAT_STATIC = 0b10
_CAT_MOVING = 0b100  # seen by every query of _QUERY_FILTER; set_goal alone looks past them
_QUERY_FILTER = pymunk.ShapeFilter(mask=pymunk.ShapeFilter.ALL_MASKS() ^ _CAT_ROBOT)
_FIXED_FILTER = pymunk.ShapeFilter(mask=pymunk.ShapeFilter.ALL_MASKS() ^ _CAT_ROBOT ^ _CAT_MOVING)
_SKIN = 1e-4         # m: back-off from a contact, so the next sweep starts clear
_QUERY_EPS = 1e-6    # m: sweeps use radius + this; accepted positions keep this much clearance
_START_TRIES = 1000  # jittered-start redraws before falling back to the nominal start
_MAX_SPEED = 1e3     # m/s or rad/s: limits above this are absurd
_INF = math.inf


@dataclass(frozen=True, slots=True)
class StepResult:
    """Outcome of one control period.

    pose: (x, y, yaw) after the step; time: sim time (s) of that pose; collided: the robot hit
    an obstacle or wall during this step; done: the episode ended at this step; outcome: None,
    'goal', 'timeout' or 'collision'; steps: steps taken in this episode (this one included);
    episode: episode number; contact: (x, y) of the first contact point this step, or None;
    invalid_command: the command had NaN/inf and was replaced by (0, 0); clamped: the command
    exceeded a velocity limit and was clamped.
    """

    pose: Tuple[float, float, float]
    time: float
    collided: bool
    done: bool
    outcome: Optional[str]
    steps: int
    episode: int = 0
    contact: Optional[Tuple[float, float]] = None
    invalid_command: bool = False
    clamped: bool = False


def _check_number(name, value, low=None, high=None, low_open=True):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError('%s must be a number, got %r' % (name, value))
    value = float(value)
    if not math.isfinite(value):
        raise ValueError('%s must be finite, got %r' % (name, value))
    if low is not None and (value <= low if low_open else value < low):
        raise ValueError('%s must be %s %g, got %g'
                         % (name, '>' if low_open else '>=', low, value))
    if high is not None and value > high:
        raise ValueError('%s must be <= %g, got %g' % (name, high, value))
    return value


def _check_int(name, value, low, high):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError('%s must be an integer, got %r' % (name, value))
    value = int(value)
    if not low <= value <= high:
        raise ValueError('%s must be in [%d, %d], got %d' % (name, low, high, value))
    return value


def effective_episode_timeout(spec, value=None):
    """The episode timeout (sim s) a World of ``spec`` runs with: ``value`` when it is a
    number other than 0, else the world file's ``episode_timeout``, else
    DEFAULT_EPISODE_TIMEOUT (0 is the sim parameter's "unset"). Not validated here."""
    if value is None or (not isinstance(value, bool) and isinstance(value, (int, float))
                         and value == 0):
        return spec.episode_timeout if spec.episode_timeout is not None \
            else DEFAULT_EPISODE_TIMEOUT
    return value


def _wrap(angle):
    """Angle wrapped to [-pi, pi]."""
    return math.remainder(angle, 2.0 * math.pi)


def _reading(attr, doc=None):
    """A read-only property that returns the attribute ``attr``."""
    return property(operator.attrgetter(attr), doc=doc)


class _Mover:
    """One moving obstacle: its kinematic body and shape, and where it is along its path.

    The path is the polyline start -> waypoints (-> start with loop); `s` is the distance
    travelled along it modulo one period (the closed path's length with loop, else twice the
    path's: out and back), advanced by `ds` per unblocked substep.
    """

    __slots__ = ('body', 'shape', 'extent', 'points', 'cumulative', 'length', 'period', 'speed',
                 'ds', 's', 'x', 'y')

    def __init__(self, obstacle, filter_):
        motion = obstacle.motion
        x0, y0 = reference_point(obstacle)
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.body.position = (x0, y0)
        if isinstance(obstacle, Circle):
            self.shape = pymunk.Circle(self.body, obstacle.radius)
            self.extent = obstacle.radius
        else:       # vertices relative to the reference point: the body only translates
            local = [(vx - x0, vy - y0) for vx, vy in obstacle.vertices()]
            self.shape = pymunk.Poly(self.body, local, radius=0.0)
            self.extent = max(math.hypot(vx, vy) for vx, vy in local)
        self.shape.filter = filter_
        points = [(x0, y0)] + [tuple(p) for p in motion.waypoints]
        if motion.loop:
            points.append((x0, y0))
        # Consecutive repeats would be segments of zero length: dropped.
        self.points = [p for i, p in enumerate(points) if i == 0 or p != points[i - 1]]
        self.cumulative = [0.0]
        for (ax, ay), (bx, by) in zip(self.points, self.points[1:]):
            self.cumulative.append(self.cumulative[-1] + math.hypot(bx - ax, by - ay))
        self.length = self.cumulative[-1]
        self.period = self.length if motion.loop else 2.0 * self.length
        self.speed = motion.speed
        self.ds = 0.0
        self.s, self.x, self.y = 0.0, x0, y0

    def at(self, s):
        """(x, y) of the reference point after travelling s (0 <= s < period) along the path."""
        if s > self.length:          # back and forth: on the way back
            s = self.period - s
        k = bisect.bisect_right(self.cumulative, s) - 1
        if k >= len(self.points) - 1:
            return self.points[-1]
        (ax, ay), (bx, by) = self.points[k], self.points[k + 1]
        t = (s - self.cumulative[k]) / (self.cumulative[k + 1] - self.cumulative[k])
        return ax + t * (bx - ax), ay + t * (by - ay)


class Robot:
    """One robot of a World: its disc, its start distribution and goal, and its state in the
    current episode. A World of one robot (a ``robot:`` file) offers all of this on itself as
    well; with several, each is ``world.robots[i]`` and they step together (World.step_all).

    The read-only properties mirror the World's one-robot ones; ``scan()`` and ``set_goal()``
    act for this robot, and the scan's metadata and the control period are the World's, so a
    Robot can stand for the World in code that serves one robot (the ControlLoop) except for
    reset() and stepping, which are the World's.
    """

    __slots__ = ('world', 'spec', 'index', 'name', 'radius', '_sweep_radius', '_filter', 'body',
                 'shape', '_start_rng', '_noise_rng', '_x', '_y', '_yaw', '_steps',
                 '_collisions', '_path_length', '_done', '_outcome', '_velocity', '_command',
                 '_last_contact', '_goal', '_goal_radius')

    def __init__(self, world, spec, index):
        self.world = world
        self.spec = spec                    # a RobotSpec
        self.index = index
        self.name = spec.name
        self.radius = float(spec.radius)
        self._sweep_radius = self.radius + _QUERY_EPS
        # The robot's queries see everything but its own disc (other robots included).
        self._filter = pymunk.ShapeFilter(group=index + 1)
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.shape = pymunk.Circle(self.body, self.radius)
        self.shape.filter = pymunk.ShapeFilter(group=index + 1, categories=_CAT_ROBOT)
        self._goal = (float(spec.goal[0]), float(spec.goal[1]))
        self._goal_radius = float(spec.goal_radius)
        self._x = self._y = self._yaw = 0.0

    def _seed(self, start_seq, noise_seq):
        self._start_rng = np.random.Generator(np.random.PCG64(start_seq))
        self._noise_rng = np.random.Generator(np.random.PCG64(noise_seq))

    def _new_episode(self, running):
        self._steps = 0
        self._collisions = 0
        self._path_length = 0.0
        self._done = not running
        self._outcome = None
        self._velocity = (0.0, 0.0)
        self._command = (0.0, 0.0)
        self._last_contact = None

    def _set_pose(self, x, y, yaw):
        self._x, self._y, self._yaw = x, y, yaw
        self.body.position = (x, y)
        self.body.angle = yaw
        self.world.space.reindex_shapes_for_body(self.body)

    def _home(self):
        x, y, yaw = self.spec.start
        self._set_pose(float(x), float(y), _wrap(float(yaw)))

    def _finish_step(self, x, y, yaw, v, travelled, collided, contact, outcome):
        """Book one step that ended at (x, y, yaw); the outcome with the timeout applied."""
        self._set_pose(x, y, yaw)
        self._steps += 1
        self._path_length += travelled
        period = self.world.control_period
        self._velocity = (math.copysign(travelled / period, v) if travelled else 0.0,
                          self._command[1])
        self._last_contact = contact
        if collided:
            self._collisions += 1
        if outcome is None and self._steps >= self.world.max_steps:
            outcome = 'timeout'
        if outcome is not None:
            self._done = True
            self._outcome = outcome
        return outcome

    # ---------------------------------------------------------------- properties
    @property
    def pose(self):
        """(x, y, yaw) of the robot centre."""
        return (self._x, self._y, self._yaw)

    velocity = _reading('_velocity', '(linear, angular) actually achieved in the last step '
                        '(linear = signed path / period; 0 when blocked by an obstacle).')
    command = _reading('_command',
                       '(linear, angular) applied in the last step after sanitising and clamping.')
    steps = _reading('_steps', 'Steps taken in the current episode.')
    collisions = _reading('_collisions', 'Steps with a collision in the current episode.')
    path_length = _reading('_path_length',
                           'Distance (m) travelled by the robot centre in the current episode.')
    done = _reading('_done', 'True when this robot has ended the current episode (or none has '
                    'started).')
    outcome = _reading('_outcome', "None while running, else 'goal', 'timeout' or 'collision'.")
    last_contact = _reading('_last_contact',
                            '(x, y) of the first contact point of the last step, or None.')
    goal = _reading('_goal')
    goal_radius = _reading('_goal_radius')

    @property
    def episode_time(self):
        """Sim time (s) this robot has stepped in the current episode."""
        return self._steps * self.world.control_period

    # The World's, so a Robot can stand for a one-robot World (the class docstring).
    episode = property(lambda self: self.world.episode, doc='The World\'s episode number.')
    time = property(lambda self: self.world.time, doc='The World\'s sim time (s).')
    control_period = property(lambda self: self.world.control_period)
    angle_min = property(lambda self: self.world.angle_min)
    angle_max = property(lambda self: self.world.angle_max)
    angle_increment = property(lambda self: self.world.angle_increment)
    range_min = property(lambda self: self.world.range_min)
    range_max = property(lambda self: self.world.range_max)
    n_beams = property(lambda self: self.world.n_beams)
    max_linear = property(lambda self: self.world.max_linear)
    max_angular = property(lambda self: self.world.max_angular)

    # ---------------------------------------------------------------- goal, start
    def set_goal(self, x, y, radius=None):
        """Move this robot's goal (e.g. a new goal_pose); it must lie inside the walls and be
        free of static obstacles and doors (moving ones and robots may pass over it)."""
        world = self.world
        x = _check_number('goal x', x)
        y = _check_number('goal y', y)
        w, h = world.spec.size
        if not (0.0 < x < w and 0.0 < y < h):
            raise ValueError('goal (%g, %g) is outside the walls [0, %g] x [0, %g]'
                             % (x, y, w, h))
        if world.space.point_query_nearest((x, y), 0.0, _FIXED_FILTER) is not None:
            raise ValueError('goal (%g, %g) is inside an obstacle' % (x, y))
        for name, shape in world._door_shapes.items():     # open ones too: they may close
            if shape.point_query((x, y)).distance <= 0.0:
                raise ValueError('goal (%g, %g) is inside door %s' % (x, y, name))
        if radius is not None:
            self._goal_radius = _check_number('goal radius', radius, 0.0, max(w, h))
        self._goal = (x, y)

    def _draw_start(self):
        """A start pose from this robot's start distribution, clear of obstacles and doors,
        out of its goal (other robots are not looked at: the world file keeps their start
        areas apart)."""
        sx, sy, syaw = self.spec.start
        jx, jy, jyaw = self.spec.start_jitter
        is_free = self.world._is_free
        for _ in range(_START_TRIES):
            u = self._start_rng.uniform(-1.0, 1.0, size=3)
            x, y = sx + jx * float(u[0]), sy + jy * float(u[1])
            yaw = _wrap(syaw + jyaw * float(u[2]))
            if is_free(x, y, self._sweep_radius + _SKIN) and \
                    math.hypot(x - self._goal[0], y - self._goal[1]) > self._goal_radius:
                return x, y, yaw
        return float(sx), float(sy), _wrap(float(syaw))

    # ---------------------------------------------------------------- motion
    def _chord(self, x, y, dx, dy):
        """One chord of the robot's motion from (x, y): swept against everything and cut at
        the goal's edge. (new x, new y, fraction moved, contact point or None, goal reached,
        the robot hit or None)."""
        frac, hit_point, other = self._sweep(x, y, dx, dy)
        t_goal = self._goal_entry(x, y, dx * frac, dy * frac)
        if t_goal is not None:
            frac *= t_goal
        return x + dx * frac, y + dy * frac, frac, hit_point, t_goal is not None, other

    def _sweep(self, x, y, dx, dy):
        """Fraction of (dx, dy) the disc at (x, y) can move, the contact point if it hits, and
        the other Robot it hit (or None)."""
        space = self.world.space
        hit = space.segment_query_first((x, y), (x + dx, y + dy), self._sweep_radius,
                                        self._filter)
        other = None
        if hit is None:
            frac, point = 1.0, None
        else:
            length = math.hypot(dx, dy)
            frac = max(0.0, hit.alpha - _SKIN / length)
            point = (float(hit.point.x), float(hit.point.y))
            other = self.world._robot_of_shape.get(hit.shape)
        if frac > 0.0 and space.point_query_nearest((x + dx * frac, y + dy * frac),
                                                    self._sweep_radius, self._filter):
            # Numerically grazing: refuse the move rather than risk an overlap.
            frac = 0.0
            if point is None:
                near = space.point_query_nearest((x + dx, y + dy), self._sweep_radius,
                                                 self._filter)
                point = (float(near.point.x), float(near.point.y)) if near else (x, y)
        return frac, point, other

    def _in_goal(self, x, y):
        return math.hypot(x - self._goal[0], y - self._goal[1]) <= self._goal_radius

    def _goal_entry(self, x, y, dx, dy):
        """Smallest t in [0, 1] with (x, y) + t (dx, dy) within the goal radius, or None."""
        fx, fy = x - self._goal[0], y - self._goal[1]
        c = fx * fx + fy * fy - self._goal_radius * self._goal_radius
        if c <= 0.0:
            return 0.0
        a = dx * dx + dy * dy
        b = fx * dx + fy * dy
        if a == 0.0 or b >= 0.0:
            return None
        disc = b * b - a * c
        if disc < 0.0:
            return None
        t = (-b - math.sqrt(disc)) / a
        return t if t <= 1.0 else None

    # ---------------------------------------------------------------- sensing
    def scan(self):
        """Ranges (m) of the n_beams rays from this robot's centre (the other robots are seen);
        see the module docstring."""
        world = self.world
        x, y, yaw = self._x, self._y, self._yaw
        c, s = math.cos(yaw), math.sin(yaw)
        rmax = world.range_max
        query = world.space.segment_query_first
        flt = self._filter
        out = np.empty(world.n_beams)
        for i, (ux, uy) in enumerate(world._beam_dirs):
            ex, ey = c * ux - s * uy, s * ux + c * uy
            hit = query((x, y), (x + rmax * ex, y + rmax * ey), 0.0, flt)
            out[i] = hit.alpha * rmax if hit is not None else _INF
        if world.range_min > 0.0:
            out[out < world.range_min] = -_INF
        if world.noise_std > 0.0:
            finite = np.isfinite(out)
            noisy = out[finite] + self._noise_rng.normal(0.0, world.noise_std,
                                                         size=finite.sum())
            out[finite] = np.clip(noisy, world.range_min, rmax)
        return out


def _robot_reading(attr, doc=None):
    """A read-only property of the World: the first robot's ``attr``."""
    return property(lambda self: getattr(self._robot, attr), doc=doc)


class World:
    """A deterministic 2D world for one or several disc robots; see the module docstring."""

    def __init__(self, spec, seed=0, n_beams=12, range_max=6.0, range_min=0.0, noise_std=0.0,
                 control_period=None, substeps=10, max_linear=1.0, max_angular=2.0 * math.pi,
                 episode_timeout=None, stop_on_collision=False):
        if isinstance(spec, str):
            spec = load_world(spec)
        if not isinstance(spec, WorldSpec):
            raise ValueError('spec must be a WorldSpec or a world name/path, got %r' % (spec,))
        self.spec = spec
        self.seed = _check_int('seed', seed, 0, 2 ** 63 - 1)
        self.n_beams = _check_int('n_beams', n_beams, 1, 4096)
        self.range_max = _check_number('range_max', range_max, 0.0, 1e4)
        self.range_min = _check_number('range_min', range_min, 0.0, None, low_open=False)
        if self.range_min >= self.range_max:
            raise ValueError('range_min (%g) must be < range_max (%g)'
                             % (self.range_min, self.range_max))
        self.noise_std = _check_number('noise_std', noise_std, 0.0, 1e3, low_open=False)
        if control_period is None:
            control_period = CONTROL_PERIOD
        self.control_period = _check_number('control_period', control_period, 0.0, 60.0)
        self.substeps = _check_int('substeps', substeps, 1, 10000)
        self.max_linear = _check_number('max_linear', max_linear, 0.0, _MAX_SPEED)
        self.max_angular = _check_number('max_angular', max_angular, 0.0, _MAX_SPEED)
        # None or 0: the world file's episode_timeout, else 120 s; the effective value is kept.
        timeout = effective_episode_timeout(spec, episode_timeout)
        origin = '' if timeout is episode_timeout or spec.episode_timeout is None else \
            ', from %s' % (os.path.basename(spec.source) if spec.source else 'the world')
        self.episode_timeout = _check_number('episode_timeout', timeout, 0.0, 1e9)
        if self.episode_timeout < self.control_period:
            raise ValueError('episode_timeout (%g%s) must be >= control_period (%g)'
                             % (self.episode_timeout, origin, self.control_period))
        if not isinstance(stop_on_collision, (bool, np.bool_)):
            raise ValueError('stop_on_collision must be a bool, got %r' % (stop_on_collision,))
        self.stop_on_collision = bool(stop_on_collision)
        # Episode length in steps: the first step whose end time reaches episode_timeout.
        self.max_steps = max(1, int(math.ceil(self.episode_timeout / self.control_period - 1e-9)))

        self.angle_min = -math.pi
        self.angle_increment = 2.0 * math.pi / self.n_beams
        self.angle_max = self.angle_min + (self.n_beams - 1) * self.angle_increment
        offsets = [self.angle_min + i * self.angle_increment for i in range(self.n_beams)]
        self._beam_dirs = tuple((math.cos(a), math.sin(a)) for a in offsets)

        self.robots = tuple(Robot(self, r, i) for i, r in enumerate(spec.robots))
        self._robot = self.robots[0]
        self._robot_of_shape = {r.shape: r for r in self.robots}
        self._build_space()
        self._door_open = {door.name: False for door in spec.doors}   # every door shape added
        self._door_override = {}        # name -> open, from set_door until restart()
        self._apply_door_schedule(0)
        self._tick = 0
        self._init_episode_state(seed_rngs=True)
        for robot in self.robots:
            robot._home()

    # ---------------------------------------------------------------- construction
    def _build_space(self):
        spec = self.spec
        self.space = pymunk.Space()
        static = self.space.static_body
        w, h = spec.size
        corners = ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))
        shapes = [pymunk.Segment(static, corners[i], corners[(i + 1) % 4], 0.0) for i in range(4)]
        moving_filter = pymunk.ShapeFilter(categories=_CAT_MOVING)
        self._movers = []
        for obs in spec.obstacles:
            if is_moving(obs):
                self._movers.append(_Mover(obs, moving_filter))
            elif isinstance(obs, Circle):
                shapes.append(pymunk.Circle(static, obs.radius, tuple(obs.center)))
            else:
                shapes.append(pymunk.Poly(static, list(obs.vertices()), radius=0.0))
        for shape in shapes:
            shape.filter = pymunk.ShapeFilter(categories=_CAT_STATIC)
        self.space.add(*shapes)
        # Door shapes exist for the World's life; closing adds one to the space, opening
        # removes it (static shapes: the space indexes them as they come and go).
        self._door_shapes = {}
        for door in spec.doors:
            shape = pymunk.Poly(static, list(door.vertices()), radius=0.0)
            shape.filter = pymunk.ShapeFilter(categories=_CAT_STATIC)
            self._door_shapes[door.name] = shape
        if self._door_shapes:
            self.space.add(*self._door_shapes.values())
        for mover in self._movers:
            mover.ds = mover.speed * self.control_period / self.substeps
            self.space.add(mover.body, mover.shape)
        self._movers = tuple(self._movers)      # empty: step() takes the static path
        for robot in self.robots:
            self.space.add(robot.body, robot.shape)

    def _init_episode_state(self, seed_rngs):
        if seed_rngs:
            # Robot i draws from children 2i and 2i + 1 of the seed (the one robot's are the
            # first two, whatever the count).
            children = np.random.SeedSequence(self.seed).spawn(2 * len(self.robots))
            for i, robot in enumerate(self.robots):
                robot._seed(children[2 * i], children[2 * i + 1])
            self._episode = -1
        self._episode_steps = 0
        for robot in self.robots:
            robot._new_episode(running=False)

    def _set_pose(self, x, y, yaw):
        """Place the (first) robot; for tests and benchmarks that set up a scene."""
        self._robot._set_pose(x, y, yaw)

    # ---------------------------------------------------------------- properties
    @property
    def pose(self):
        """(x, y, yaw) of the (first) robot's centre."""
        return self._robot.pose

    velocity = _robot_reading('velocity', 'The (first) robot\'s achieved (linear, angular).')
    command = _robot_reading('command', 'The (first) robot\'s applied (linear, angular).')
    steps = _robot_reading('steps', 'Steps the (first) robot took in the current episode.')
    collisions = _robot_reading('collisions', 'Steps with a collision of the (first) robot in '
                                'the current episode.')
    path_length = _robot_reading('path_length', 'Distance (m) travelled by the (first) robot '
                                 'in the current episode.')
    outcome = _robot_reading('outcome', "The (first) robot's outcome: None while running, else "
                             "'goal', 'timeout' or 'collision'.")
    last_contact = _robot_reading('last_contact', '(x, y) of the (first) robot\'s first contact '
                                  'point of the last step, or None.')
    goal = _robot_reading('goal')
    goal_radius = _robot_reading('goal_radius')

    @property
    def done(self):
        """True when the current episode has ended for every robot (or none has started):
        call reset()."""
        return all(robot._done for robot in self.robots)

    @property
    def time(self):
        """Sim time (s) since the World was built; never decreases."""
        return self._tick * self.control_period

    @property
    def episode_time(self):
        """Sim time (s) since the current episode started."""
        return self._episode_steps * self.control_period

    episode = _reading('_episode', 'Current episode number (0 for the first; -1 before the first '
                       'reset()).')

    def moving_positions(self):
        """(x, y) of each moving obstacle's reference point now, in file order."""
        return tuple((m.x, m.y) for m in self._movers)

    @property
    def doors(self):
        """{name: open} of the world file's doors, in file order (a copy)."""
        return dict(self._door_open)

    def robot(self, name):
        """The Robot called ``name`` (ValueError names the robots there are)."""
        for robot in self.robots:
            if robot.name == name:
                return robot
        raise ValueError('no robot %r in world %s (robots: %s)'
                         % (name, self.spec.name, ', '.join(repr(r.name) for r in self.robots)))

    # ---------------------------------------------------------------- episodes
    def reset(self):
        """Start the next episode (episode 0 on the first call) for every robot; return the
        (first) robot's start pose."""
        if self._episode >= 0:
            self._tick += 1  # the reset takes one control period: observations stay distinct
        self._episode += 1
        self._init_episode_state(seed_rngs=False)
        self._apply_door_schedule(self._episode)   # before the draw: starts avoid closed doors
        self._home_movers()                        # likewise: starts avoid moving obstacles
        for robot in self.robots:
            robot._new_episode(running=True)
            robot._set_pose(*robot._draw_start())
        return self.pose

    def restart(self):
        """Back to the state of a fresh World (episode -1, re-seeded) except that sim time keeps
        running; call reset() to start episode 0 again."""
        if self._tick > 0 or self._episode >= 0:
            self._tick += 1
        self._init_episode_state(seed_rngs=True)
        self._door_override = {}
        self._apply_door_schedule(0)
        self._home_movers()
        for robot in self.robots:
            robot._home()

    # ---------------------------------------------------------------- doors
    def _apply_door_schedule(self, episode):
        """Each door as the schedule of `episode` has it, unless set_door overrode it."""
        for door in self.spec.doors:
            is_open = self._door_override.get(door.name, not door.closed_in(episode))
            self._put_door(door.name, is_open)

    def _put_door(self, name, is_open):
        if self._door_open[name] == is_open:
            return
        shape = self._door_shapes[name]
        if is_open:
            self.space.remove(shape)
        else:
            self.space.add(shape)
        self._door_open[name] = is_open

    def set_door(self, name, is_open):
        """Open (True) or close (False) door `name` now; it stays so until restart().

        ValueError for an unknown name, and for closing a door a robot disc overlaps (a robot
        stands in the doorway); then nothing changes.
        """
        if name not in self._door_shapes:
            raise ValueError('unknown door %r (doors: %s)'
                             % (name, ', '.join(self._door_shapes) or 'none'))
        if not isinstance(is_open, (bool, np.bool_)):
            raise ValueError('open must be a bool, got %r' % (is_open,))
        is_open = bool(is_open)
        if not is_open and self._door_open[name]:     # closing: the doorway must be clear
            for robot in self.robots:
                hit = self._door_shapes[name].point_query((robot._x, robot._y))
                if hit.distance < robot._sweep_radius:
                    who = 'the robot' if len(self.robots) == 1 else 'robot %s' % robot.name
                    raise ValueError('door %s not closed: %s at (%.3f, %.3f) is in the '
                                     'doorway' % (name, who, robot._x, robot._y))
        self._door_override[name] = is_open
        self._put_door(name, is_open)

    # ---------------------------------------------------------------- moving obstacles
    def _home_movers(self):
        """Every moving obstacle back at its start pose (as the world file gives it)."""
        for mover in self._movers:
            mover.s = 0.0
            mover.x, mover.y = mover.points[0]
            mover.body.position = mover.points[0]
            self.space.reindex_shapes_for_body(mover.body)

    def _move_obstacles(self, discs):
        """Advance every moving obstacle by one substep unless it would touch one of the robot
        discs ``discs`` ((x, y, sweep radius) each); return the first contact point with each
        disc (None where none)."""
        contacts = [None] * len(discs)
        for mover in self._movers:
            s = (mover.s + mover.ds) % mover.period
            nx, ny = mover.at(s)
            dx, dy = nx - mover.x, ny - mover.y
            blocked = False
            for k, (x, y, radius) in enumerate(discs):
                # The obstacle translating by (dx, dy) touches the disc exactly when the disc
                # translating by (-dx, -dy) touches the obstacle where it is; a disc farther
                # than the obstacle's extent plus the move cannot (the cheap test first).
                if math.hypot(x - mover.x, y - mover.y) > \
                        mover.extent + radius + mover.ds + _SKIN:
                    continue
                hit = mover.shape.segment_query((x, y), (x - dx, y - dy), radius)
                if hit is not None:
                    blocked = True
                    if contacts[k] is None:
                        contacts[k] = (float(hit.point.x) + hit.alpha * dx,
                                       float(hit.point.y) + hit.alpha * dy)
            if blocked:
                continue                      # blocked by a robot: holds for this substep
            mover.s, mover.x, mover.y = s, nx, ny
            mover.body.position = (nx, ny)
            self.space.reindex_shapes_for_body(mover.body)
        return contacts

    def _is_free(self, x, y, clearance):
        """No obstacle, wall or door within ``clearance`` of (x, y) (robots not looked at)."""
        return self.space.point_query_nearest((x, y), clearance, _QUERY_FILTER) is None

    def set_goal(self, x, y, radius=None):
        """Move the (first) robot's goal (e.g. a new /goal_pose); see Robot.set_goal."""
        self._robot.set_goal(x, y, radius)

    # ---------------------------------------------------------------- stepping
    def step(self, linear, angular):
        """Apply (linear m/s, angular rad/s) to the one robot for one control period; return a
        StepResult. A World of several robots steps them together with step_all."""
        if len(self.robots) > 1:
            raise RuntimeError('world %s has %d robots: step them together with step_all()'
                               % (self.spec.name, len(self.robots)))
        if self._robot._done:
            raise RuntimeError('no episode running (episode %d, outcome %r): call reset()'
                               % (self._episode, self._robot._outcome))
        robot = self._robot
        v, w, invalid, clamped = self._sanitise(linear, angular)
        robot._command = (v, w)
        period = self.control_period
        x, y, yaw = robot._x, robot._y, robot._yaw
        collided = False
        contact = None
        outcome = None
        travelled = 0.0
        if self._movers:
            x, y, yaw, collided, contact, outcome, travelled = self._advance_moving(v, w)
        elif v == 0.0:
            yaw += w * period
            if robot._in_goal(x, y):
                outcome = 'goal'
        else:
            n = 1 if w == 0.0 else self.substeps
            x, y, yaw, collided, contact, outcome, travelled = self._sweep_arc(v, w, n, False)
        yaw = _wrap(yaw)
        self._tick += 1
        self._episode_steps += 1
        outcome = robot._finish_step(x, y, yaw, v, travelled, collided, contact, outcome)
        return StepResult(pose=(x, y, yaw), time=self._tick * period, collided=collided,
                          done=outcome is not None, outcome=outcome, steps=robot._steps,
                          episode=self._episode, contact=contact, invalid_command=invalid,
                          clamped=clamped)

    def _advance_moving(self, v, w):
        """The motion of one step among moving obstacles: always `substeps` substeps, each
        moving the obstacles first, then sweeping the robot (module docstring)."""
        robot = self._robot
        x, y, yaw = robot._x, robot._y, robot._yaw
        if v == 0.0 and robot._in_goal(x, y):
            return x, y, yaw + w * self.control_period, False, None, 'goal', 0.0
        return self._sweep_arc(v, w, self.substeps, True)

    def _sweep_arc(self, v, w, n, moving):
        """Sweep the one robot along the exact unicycle arc of (v, w) over one control period
        in `n` chords, moving the obstacles before each chord when `moving`; stop at the goal
        or, with stop_on_collision, at a contact. Returns (x, y, yaw, collided, contact,
        outcome, travelled), yaw not wrapped."""
        robot = self._robot
        x, y, yaw = robot._x, robot._y, robot._yaw
        collided, contact, outcome, travelled = False, None, None, 0.0
        h = self.control_period / n
        # The chord has length v*h*sinc(w*h/2) and points along the mean heading yaw + w*h/2
        # (reduces to the straight line when w == 0).
        half = 0.5 * w * h
        chord = v * h * (math.sin(half) / half if half != 0.0 else 1.0)
        radius = robot._sweep_radius
        for _ in range(n):
            hits = [self._move_obstacles(((x, y, radius),))[0]] if moving else []
            if v != 0.0:
                heading = yaw + half
                dx, dy = chord * math.cos(heading), chord * math.sin(heading)
                x, y, frac, hit_point, reached, _ = robot._chord(x, y, dx, dy)
                hits.append(hit_point)
                if reached:
                    outcome = 'goal'
                travelled += abs(chord) * frac
            for hit_point in hits:
                if hit_point is not None:
                    collided = True
                    if contact is None:
                        contact = hit_point
            yaw += 2.0 * half
            if outcome is not None:
                break
            if collided and self.stop_on_collision:
                outcome = 'collision'
                break
        return x, y, yaw, collided, contact, outcome, travelled

    def step_all(self, commands):
        """Step every robot still in the episode together for one control period.

        ``commands``: one (linear, angular) per robot, in ``robots`` order (a robot that has
        ended the episode ignores its own). Returns one StepResult per robot, None for a robot
        that had already ended the episode. A World of one robot steps as step() does.

        Several robots: every step takes `substeps` substeps; in each, the moving obstacles
        move first (held where they would touch any robot), then each running robot in order
        sweeps its chord against everything, the other robots where they are now included. A
        robot that ends the episode stays where it stopped, seen and solid, until the
        episode's end. A contact between two robots is a collision of both.
        """
        if len(commands) != len(self.robots):
            raise ValueError('step_all needs %d commands (one per robot), got %d'
                             % (len(self.robots), len(commands)))
        if len(self.robots) == 1:
            return (self.step(*commands[0]),)
        if self.done:
            raise RuntimeError('no episode running (episode %d): call reset()' % self._episode)
        running = [r for r in self.robots if not r._done]
        state = {}      # robot -> [x, y, yaw, v, chord, half, collided, contact, outcome, path]
        flags = {}
        h = self.control_period / self.substeps
        for robot in running:
            v, w, invalid, clamped = self._sanitise(*commands[robot.index])
            robot._command = (v, w)
            flags[robot] = (invalid, clamped)
            half = 0.5 * w * h
            chord = v * h * (math.sin(half) / half if half != 0.0 else 1.0)
            yaw = robot._yaw
            outcome = None
            if v == 0.0 and robot._in_goal(robot._x, robot._y):   # as step(): turns, ends
                outcome, yaw = 'goal', yaw + w * self.control_period
            state[robot] = [robot._x, robot._y, yaw, v, chord, half, False, None, outcome, 0.0]
        moving = [r for r in running if state[r][8] is None]
        for _ in range(self.substeps):
            if not moving:
                break
            if self._movers:
                discs = [(r._x, r._y, r._sweep_radius) for r in self.robots]
                for robot, hit_point in zip(self.robots, self._move_obstacles(discs)):
                    if hit_point is not None and robot in moving:
                        self._touch(state[robot], hit_point)
            for robot in list(moving):
                st = state[robot]
                x, y, yaw, v, chord, half = st[:6]
                if v != 0.0:
                    heading = yaw + half
                    dx, dy = chord * math.cos(heading), chord * math.sin(heading)
                    x, y, frac, hit_point, reached, other = robot._chord(x, y, dx, dy)
                    if hit_point is not None:
                        self._touch(st, hit_point)
                        if other is not None and other in moving:
                            self._touch(state[other], hit_point)
                    if reached:
                        st[8] = 'goal'
                    st[9] += abs(chord) * frac
                    robot._set_pose(x, y, yaw)  # the others sweep against it where it is now
                st[0], st[1], st[2] = x, y, yaw + 2.0 * half
                if st[8] is None and st[6] and self.stop_on_collision:
                    st[8] = 'collision'
                if st[8] is not None:
                    moving.remove(robot)
            for robot in list(moving):          # touched by a later robot this substep
                if state[robot][6] and self.stop_on_collision:
                    state[robot][8] = 'collision'
                    moving.remove(robot)
        self._tick += 1
        self._episode_steps += 1
        results = [None] * len(self.robots)
        for robot in running:
            x, y, yaw, v, _, _, collided, contact, outcome, travelled = state[robot]
            yaw = _wrap(yaw)
            outcome = robot._finish_step(x, y, yaw, v, travelled, collided, contact, outcome)
            invalid, clamped = flags[robot]
            results[robot.index] = StepResult(
                pose=(x, y, yaw), time=self._tick * self.control_period, collided=collided,
                done=outcome is not None, outcome=outcome, steps=robot._steps,
                episode=self._episode, contact=contact, invalid_command=invalid,
                clamped=clamped)
        return tuple(results)

    @staticmethod
    def _touch(st, point):
        """A contact of one robot this step: collided, and the first contact point kept."""
        st[6] = True
        if st[7] is None:
            st[7] = point

    def _sanitise(self, linear, angular):
        try:
            v, w = float(linear), float(angular)
        except (TypeError, ValueError):
            return 0.0, 0.0, True, False
        if not (math.isfinite(v) and math.isfinite(w)):
            return 0.0, 0.0, True, False
        vmax, wmax = self.max_linear, self.max_angular
        clamped = False
        if v > vmax or v < -vmax:
            v, clamped = math.copysign(vmax, v), True
        if w > wmax or w < -wmax:
            w, clamped = math.copysign(wmax, w), True
        return v + 0.0, w + 0.0, False, clamped  # + 0.0 turns -0.0 into 0.0

    # ---------------------------------------------------------------- sensing
    def scan(self):
        """Ranges (m) of the (first) robot's beams; see the module docstring."""
        return self._robot.scan()

    def line_of_sight(self, p, q):
        """True when the segment p-q crosses no obstacle or wall and neither end is inside one
        (robots are not obstacles here)."""
        px, py = float(p[0]), float(p[1])
        qx, qy = float(q[0]), float(q[1])
        if not all(math.isfinite(v) for v in (px, py, qx, qy)):
            raise ValueError('line_of_sight needs finite points, got %r, %r' % (p, q))
        w, h = self.spec.size
        for vx, vy in ((px, py), (qx, qy)):
            if not (0.0 <= vx <= w and 0.0 <= vy <= h) or not self._is_free(vx, vy, 0.0):
                return False
        return self.space.segment_query_first((px, py), (qx, qy), 0.0, _QUERY_FILTER) is None

    def clearance(self, p, max_distance=None):
        """Distance (m) from point p to the nearest obstacle or wall surface (negative inside);
        +inf if nothing is within max_distance (default: the arena diagonal). Robots are not
        obstacles here."""
        if max_distance is None:
            max_distance = math.hypot(*self.spec.size)
        hit = self.space.point_query_nearest((float(p[0]), float(p[1])), float(max_distance),
                                             _QUERY_FILTER)
        return _INF if hit is None else float(hit.distance)
