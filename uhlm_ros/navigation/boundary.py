"""The boundary-following rule base (``rules:=boundary``): pure, stateful, four actions only.

The paper says "simple rules were used near the obstacles" and gives none. A rule zone that can
only turn away from a blocked front cannot leave a concave obstacle (a U open away from the
start), so this rule base follows boundaries, as the Bug family does. It uses only what the
agent already has: the 12 sector distances (sector j centred on body angle ``-pi + j pi / 6``;
6 ahead, 9 left, 3 right), the pose and the goal, and only the paper's four actions (keep, left
30 degrees, right 30 degrees, 180 degrees).

Modes
-----
``go`` (go to the goal)
    The goal-seeking rule (:func:`~uhlm_ros.navigation.policy.goal_seek_action`), never turning
    into a sector nearer than ``obstacle_near``. A *hit* happens when the front is blocked: the
    sector ahead nearer than ``obstacle_near``, a front diagonal (+-30 degrees) nearer than
    ``diagonal_block``, or a forward command that did not move the robot (``stuck_distance``:
    a thin obstacle between two beams). At a hit the follower remembers the hit point and the
    distance to the goal there (``d_hit``) and picks the side to follow.
``follow`` (follow the boundary with the obstacle on one ``side``)
    Per step, in this order: a blocked front (as above) or a side reading below
    ``follow_distance - follow_band`` turns away from the obstacle (180 degrees when the away
    side is blocked too: the escape when boxed in); a side reading above ``follow_distance +
    follow_band`` turns toward it (round an outside corner), unless the robot already heads
    toward the wall or that turn leads into a blocked sector; in the band it turns back to
    parallel when closing in or drifting off (:func:`follow_action`, :func:`wall_tilt`);
    otherwise keep.

    *Leave rule* (a distance-based Bug2 equivalent, as in DistBug): leave when the goal is
    nearer than ``d_hit - leave_margin`` and the sector nearest the goal's bearing reads at
    least ``min(distance to goal, leave_clear)``. Successive hit distances then decrease by at
    least ``leave_margin`` (go mode never moves away from the goal by more than a turn's
    chord), so the robot cannot cycle between hits. It also leaves by DistBug's range rule
    (Kamon and Rivlin): when ``distance - free_run`` (how near the goal the free run along the
    goal's sector ends; ``free_run`` is that sector's distance less ``obstacle_near``, the
    distance at which a hit happens) is below ``d_min - leave_margin``, ``d_min`` being the
    least goal distance seen since the hit, when that sector reads at least ``leave_clear`` (a
    real free run, not a wall a metre away) and once the robot is farther than ``loop_radius``
    from the hit point (a post between two beams reads free: leaving at once would hit it
    again and again). This is what passes a wall with an off-axis gap, where no point of the
    boundary is nearer than the hit point (found on the tuning scenes). No leave is taken on
    a step whose forward command did not move the robot.

    *Loop detection*: once the robot has been farther than ``loop_departure`` from the hit point
    and comes back within ``loop_radius`` of it, or comes back to a place of this follow's trail
    (the same ``loop_radius`` cell and 45-degree heading octant, more than ``2 loop_departure``
    of travel later: a loop that misses the hit point), it has gone round without a leave
    point. The first time it switches side (a 180-degree turn, new hit point); the second
    time it leaves anyway (go mode, the hit distance forgotten), so a missed leave point can not
    trap it forever.

Side at a hit point
-------------------
:meth:`BoundaryFollower.hit_side` is the rule base's own choice: the clearly freer side (front
diagonals, then the open space abeam), else the side that turns the robot toward the goal's
bearing (goal on the left: turn left, obstacle on the right). Every hit point of the episode
is kept (``hit_list``): a hit within ``revisit_radius`` of an earlier one follows the other
side than the latest there (Rev1's reversal on a return to a hit point, Horiuchi and Noborio).
Otherwise a hit within ``loop_departure`` of the last leave point keeps the side followed
before it (a leave that
ends at once on the same boundary must not reverse the robot). The agent may replace it by
the learner's decision (see :mod:`uhlm_ros.navigation.agent`).

Tuning: the thresholds and the rules above were settled on the tuning worlds
(``one_obstacle``, ``multi_obstacle``, ``corridor``) and on scenes that exist only in the tests
(``test/worlds``: a bay, a wall with an off-axis gap, a forest of posts, a serpentine, and
tuning mazes: a spiral, four rooms with one door each, a comb of dead-end bays, four zig-zag
corridors), never on the held-out worlds. Search options tried on generated tuning mazes (a
doubling search along the boundary, a tabu radius for leaves, other trail cells, keeping one
hand per episode) beat none of these rules and were removed (docs/history.md).

Every threshold is a controller parameter (``uhlm_ros/params.py``, ``msg_docs``).

The goal sense of ``rules: map``
--------------------------------
With ``rules: map`` the follower owns an :class:`~uhlm_ros.navigation.episode_map.EpisodeMap`
(``goal_map``): an occupancy grid of this episode built from the 12 sectors and the pose,
unknown cells free, and the shortest path to the goal on it (planning with the freespace
assumption). :meth:`BoundaryFollower.sense_goal` replaces the goal by the map's *virtual goal*:
the point at the planned path length along the planned bearing (the bearing of the path point
``map_lookahead`` ahead). Everything above then runs unchanged on that goal, so that

* go mode heads along the plan (go-to-goal with the planned bearing);
* the leave rule's "goal direction free" is "the planned direction free", and its distance to
  the goal is the planned path length; ``d_hit`` is the planned length at the hit point, read
  again from the new plan whenever the map replans during a follow (lengths of different
  plans do not compare; at a new hit it is not the minimum over the episode's hits, as the
  Bug-style argument needs, because the map, not the hit distances, makes this base complete);
* the side at a new hit point is the side the planned path goes round (:meth:`map_side`: the
  planned bearing more than 10 degrees to the left: turn left), before the carry-on rule and
  :meth:`hit_side`, which decide when the plan leads straight on; a revisited hit point still
  reverses the side (the fallback's completeness).

The follow step, the hit test, the escape and the loop detection stay as they are: the boundary
follower keeps the robot safe near obstacles, the map tells it which way is short. When the
map has no path (the goal cut off on the map, a pose off the grid, bad input) ``sense_goal``
returns the true goal: the step is exactly ``rules: boundary`` (``map_fallbacks`` counts such
steps). With ``rules: boundary`` and ``rules: simple`` there is no map and ``sense_goal`` is
the identity: their figures are unchanged bit for bit.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.navigation.actions import Action
from uhlm_ros.navigation.episode_map import EpisodeMap
from uhlm_ros.navigation.features import target_geometry
from uhlm_ros.navigation.policy import goal_seek_action, PolicyConfig

GO = 'go'
FOLLOW = 'follow'
# Sides: the obstacle is on the robot's LEFT_SIDE (+1) or RIGHT_SIDE (-1).
LEFT_SIDE = 1
RIGHT_SIDE = -1
AHEAD = 6
# The heading bin of the loop test on the follow's trail (octants).
TRAIL_SECTOR = math.pi / 4.0
_HEADING_SECTOR = {Action.KEEP: 6, Action.LEFT: 7, Action.RIGHT: 5, Action.BACK: 0}


@dataclass(frozen=True)
class BoundaryConfig:
    """Thresholds of the boundary follower (metres from the robot centre, steps)."""

    diagonal_block: float = spec(0.5, 'A front diagonal (+-30 deg) nearer than this blocks '
                                 'the front (m).', min=0.0, max=100.0)
    follow_distance: float = spec(0.6, 'Side distance kept while following (m).', min=0.01,
                                  max=100.0)
    follow_band: float = spec(0.2, 'Tolerance around follow_distance (m).', min=0.0,
                              max=100.0)
    leave_margin: float = spec(0.3, 'Leave only nearer the goal than at the hit point by this '
                               '(m).', min=0.0, max=100.0)
    leave_clear: float = spec(1.5, 'The goal direction is free when its sector reads at least '
                              'min(goal distance, this) (m).', min=0.0, max=100.0)
    loop_radius: float = spec(0.5, 'Back within this of the hit point is a loop (m).', min=0.0,
                              max=100.0)
    loop_departure: float = spec(2.5, 'A loop needs this far from the hit point first (m).',
                                 min=0.0, max=1000.0)
    stuck_distance: float = spec(0.02, 'A forward step moving less than this is blocked (m).',
                                 min=0.0, max=10.0)
    side_open_margin: float = spec(1.0, 'At a hit, a side whose beams at 60, 90 and 120 deg '
                                   'sum this much more is the freer side (m).', min=0.0,
                                   max=1000.0)
    revisit_radius: float = spec(1.0, 'A hit within this of an earlier hit point follows the '
                                 'other side than there (m; 0: off).', min=0.0, max=100.0)

    def __post_init__(self):
        for name in ('diagonal_block', 'follow_distance', 'follow_band', 'leave_margin',
                     'leave_clear', 'loop_radius', 'loop_departure', 'stuck_distance',
                     'side_open_margin', 'revisit_radius'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError('%s must be finite and >= 0, got %r' % (name, v))
        if self.follow_band >= self.follow_distance:
            raise ValueError('follow_band must be < follow_distance')
        if self.loop_departure <= self.loop_radius:
            raise ValueError('loop_departure must be > loop_radius')


def side_sectors(side):
    """(toward 30, 60, 90 degrees) sector indices on ``side`` and the (toward, away) turns."""
    if side == LEFT_SIDE:
        return (7, 8, 9), (5, 4, 3), Action.LEFT, Action.RIGHT
    return (5, 4, 3), (7, 8, 9), Action.RIGHT, Action.LEFT


# The beam 120 degrees toward the followed side (behind abeam), for the tilt estimate.
_BEHIND = {LEFT_SIDE: 10, RIGHT_SIDE: 2}
# A straight wall read by the beams at 60 and 120 degrees: equal when the robot runs parallel,
# the 60-degree one half the other at 30 degrees toward the wall, twice at 30 degrees away.
TILT_RATIO = 0.75
# ... and neither more than this times the beam abeam (1.73 at 30 degrees), else no one wall.
TILT_SPAN = 2.0
_SIN60 = math.sin(math.pi / 3.0)


def wall_tilt(d, side):
    """+1 heading toward the followed wall, -1 away from it, 0 parallel or unknown.

    From the beams at 60 and 120 degrees on ``side``, which read ``w / sin(60 + t)`` and
    ``w / sin(120 + t)`` for a straight wall at perpendicular distance ``w`` and a heading
    ``t`` toward it."""
    ahead, behind = d[side_sectors(side)[0][1]], d[_BEHIND[side]]
    if max(ahead, behind) > TILT_SPAN * d[side_sectors(side)[0][2]]:
        return 0        # not one straight wall (a corner or an opening beside the robot)
    if ahead < TILT_RATIO * behind:
        return 1
    if behind < TILT_RATIO * ahead:
        return -1
    return 0


def front_blocked(d, policy, config, stuck=False):
    """True when the robot cannot keep going: ahead, a front diagonal, or it did not move."""
    return bool(stuck or d[AHEAD] < policy.obstacle_near or
                min(d[5], d[7]) < config.diagonal_block)


def follow_action(d, side, policy=PolicyConfig(), config=BoundaryConfig(), stuck=False):
    """One step of boundary following with the obstacle on ``side`` (pure, no state).

    Too near (a blocked front, or the wall nearer than ``follow_distance - follow_band``):
    turn away (180 degrees when boxed in). Too far (beyond ``+ follow_band``): turn toward,
    unless already heading toward the wall (:func:`wall_tilt`) or into a blocked sector. In the
    band: turn back to parallel when heading toward the wall on its near half or away from it
    on its far half, else keep. The wall distance is the least of the beam at 90 degrees and
    the perpendicular component (``r sin 60``) of the beam at 60 degrees (not the one at 120:
    just past an outside corner it sees the corner behind and would turn the robot away from
    the boundary it is to go round). Without
    the tilt test (the first rule base) the robot zig-zags along a straight wall: it turned
    toward three times in a row while the perpendicular distance was still above the band.
    """
    wall, away_s, toward, away = side_sectors(side)
    near = policy.obstacle_near
    low = config.follow_distance - config.follow_band
    high = config.follow_distance + config.follow_band
    side_min = min(d[wall[2]], _SIN60 * d[wall[1]])
    if front_blocked(d, policy, config, stuck) or side_min < low or d[wall[0]] < low:
        if min(d[away_s[0]], d[away_s[1]]) < config.diagonal_block or \
                (d[AHEAD] < config.diagonal_block and d[away_s[0]] < near):
            if not stuck and side_min >= low and d[wall[0]] >= near:
                return toward         # the way on is round the wall's end (a narrow opening)
            return Action.BACK        # boxed in: the escape
        return away
    tilt = wall_tilt(d, side)
    if side_min > high:
        if tilt <= 0 and d[wall[0]] >= near:
            return toward             # round an outside corner / back to the wall
        return Action.KEEP
    if tilt > 0 and side_min < config.follow_distance:
        return away                   # in the band, closing in: parallel again
    if tilt < 0 and side_min > config.follow_distance and d[wall[0]] >= near:
        return toward                 # in the band, drifting off: parallel again
    return Action.KEEP


def safe_goal_action(d, bearing, policy=PolicyConfig()):
    """Goal seeking that never turns into a sector nearer than ``obstacle_near``."""
    wanted = goal_seek_action(bearing, policy)
    if d[_HEADING_SECTOR[wanted]] >= policy.obstacle_near:
        return wanted
    return Action.KEEP


def goal_sector(bearing):
    """Index of the sector nearest to ``bearing`` (rad, body frame)."""
    return int(round((bearing + math.pi) / (math.pi / 6.0))) % 12


class BoundaryFollower:
    """The state of the boundary-following rule base for one episode."""

    def __init__(self, policy=PolicyConfig(), config=BoundaryConfig()):
        self.policy = policy
        self.config = config
        self.reset()

    def reset(self):
        """A new episode: go mode, no hit point, no loop."""
        self.mode = GO
        self.side = 0
        self.hit_point = None
        self.d_hit = math.inf
        self.d_min = math.inf
        self.loops = 0
        self._departed = False
        self._last = None         # (pose, commanded forward motion)
        self.backed = False       # the last action was a 180-degree turn
        self.last_leave = None    # where the last leave happened, and on which side
        self.last_side = 0
        self.hits = 0
        self.hit_list = []        # every hit point of the episode: (x, y, side followed)
        self._trail = {}          # follow mode: (cell, heading octant) -> distance travelled
        self._travel = 0.0
        self.mapped = False       # rules: map: this step's goal is the map's plan
        self.map_fallbacks = 0    # ... steps on the true goal (no path on the map)
        if self.goal_map is not None:
            self.goal_map.reset()

    goal_map = None               # rules: map: the EpisodeMap whose plan is the goal sense

    # ------------------------------------------------------------------ the goal sense
    def use_map(self, config):
        """``rules: map``: sense the goal through an :class:`EpisodeMap` with ``config``
        (a :class:`~uhlm_ros.navigation.episode_map.MapConfig`); None: the true goal."""
        if config is None:
            self.goal_map = None
        elif self.goal_map is None or self.goal_map.config != config:
            self.goal_map = EpisodeMap(config)

    def sense_goal(self, d, range_max, pose, goal):
        """The goal the rules steer for at this step. ``rules: boundary``: ``goal`` itself.
        ``rules: map``: the episode map's *virtual goal* (the planned distance along the
        planned bearing, see :mod:`uhlm_ros.navigation.episode_map`), so that go-to-goal,
        the leave rule and the side at a hit point use the plan; the true goal when the map
        has no path (the boundary fallback)."""
        m = self.goal_map
        if m is None:
            return goal
        virtual = m.sense(d, range_max, pose, goal)
        if virtual is None:
            self.map_fallbacks += 1
            self.mapped = False
            return goal
        self.mapped = True
        if m.replanned and self.mode == FOLLOW and self.hit_point is not None:
            # The map changed: the hit point's planned distance is re-read from the new plan
            # (the leave rule compares planned distances of one plan).
            at_hit = m.planned_distance(self.hit_point)
            if at_hit is not None:
                self.d_hit = at_hit
                self.d_min = min(at_hit, target_geometry(pose, virtual)[0])
        return virtual

    # ------------------------------------------------------------------ sensing helpers
    def stuck(self, pose):
        """True when the last command drove forward and the robot did not move."""
        if self._last is None:
            return False
        prev, forward = self._last
        moved = math.hypot(pose[0] - prev[0], pose[1] - prev[1])
        return forward and moved < self.config.stuck_distance

    def note_command(self, pose, action):
        """Remember the pose and whether ``action`` drives forward (for :meth:`stuck`)."""
        self._last = (tuple(pose), Action(action) is not Action.BACK)
        self.backed = Action(action) is Action.BACK

    def escape(self, d):
        """After a 180-degree turn, never a second one: the freest forward heading."""
        options = ((d[6], Action.KEEP), (d[7], Action.LEFT), (d[5], Action.RIGHT))
        return max(options, key=lambda o: o[0])[1]

    def hit_side(self, d, bearing):
        """The rule base's own side at a hit: turn to the clearly freer side, else toward the
        goal's bearing. Freer: the front diagonals (+-30, +-60 degrees) differ by more than
        ``follow_band``, or else the open space abeam (+-60, +-90, +-120 degrees, summed)
        differs by more than ``side_open_margin``."""
        left, right = min(d[7], d[8]), min(d[5], d[4])
        if abs(left - right) > self.config.follow_band:
            return RIGHT_SIDE if left > right else LEFT_SIDE
        left, right = d[8] + d[9] + d[10], d[4] + d[3] + d[2]
        if abs(left - right) > self.config.side_open_margin:
            return RIGHT_SIDE if left > right else LEFT_SIDE
        if abs(bearing) > 1e-6 and abs(bearing) < math.pi - 1e-6:
            return RIGHT_SIDE if bearing > 0.0 else LEFT_SIDE
        return RIGHT_SIDE if left >= right else LEFT_SIDE

    @staticmethod
    def map_side(bearing, tolerance=math.radians(10.0)):
        """``rules: map``: the side the planned path at ``bearing`` goes round (planned way
        on the left: turn left, obstacle on the right), 0 when it leads straight on or back
        (the map does not tell: :meth:`hit_side` decides)."""
        if tolerance < abs(bearing) < math.pi - tolerance:
            return RIGHT_SIDE if bearing > 0.0 else LEFT_SIDE
        return 0

    def should_leave(self, d, pose, goal):
        """Leave rule: nearer than at the hit point by ``leave_margin``, goal direction free."""
        distance, bearing = target_geometry(pose, goal)
        reading = d[goal_sector(bearing)]
        free_run = max(0.0, reading - self.policy.obstacle_near)
        away = self.hit_point is not None and math.hypot(
            pose[0] - self.hit_point[0], pose[1] - self.hit_point[1]) > self.config.loop_radius
        if away and reading >= self.config.leave_clear and \
                distance - free_run < self.d_min - self.config.leave_margin:
            return True           # DistBug: the free run toward the goal ends nearer than ever
        if distance >= self.d_hit - self.config.leave_margin:
            return False
        return bool(reading >= min(distance, self.config.leave_clear))

    # ------------------------------------------------------------------ transitions
    def start_follow(self, side, pose, goal):
        """Enter follow mode at a hit point with the obstacle on ``side``."""
        self.mode = FOLLOW
        self.side = side
        self.hit_point = (float(pose[0]), float(pose[1]))
        if self.mapped:
            self.d_hit = math.inf     # planned distances of different plans do not compare
        self.d_hit = min(self.d_hit, target_geometry(pose, goal)[0])
        self.d_min = self.d_hit
        self._departed = False
        self._trail, self._travel = {}, 0.0
        self.hits += 1
        self.hit_list.append((self.hit_point[0], self.hit_point[1], side))

    def leave(self, pose=None):
        if pose is not None:
            self.last_leave, self.last_side = (float(pose[0]), float(pose[1])), self.side
        self.mode = GO
        self.side = 0
        self.hit_point = None
        self._departed = False

    def check_loop(self, pose):
        """Loop detection; returns 'switch', 'leave' or '' (see the module docstring)."""
        if self.hit_point is None:
            return ''
        r = math.hypot(pose[0] - self.hit_point[0], pose[1] - self.hit_point[1])
        if r > self.config.loop_departure:
            self._departed = True
        back = self._departed and r < self.config.loop_radius
        if not (back or self._on_trail(pose)):
            return ''
        self.loops += 1
        if self.loops == 1:
            self.side = -self.side
            self.hit_point = (float(pose[0]), float(pose[1]))
            self._departed = False
            self._trail, self._travel = {}, 0.0
            return 'switch'
        self.leave()
        self.d_hit = math.inf
        self.loops = 0
        return 'leave'

    def _on_trail(self, pose):
        """True when the robot is where it was earlier in this follow, heading the same way
        (the same ``loop_radius`` cell and 45-degree octant), more than twice
        ``loop_departure`` of travel ago: a loop even when it misses the hit point."""
        cell = self.config.loop_radius
        if cell <= 0.0:
            return False
        if self._last is not None:
            prev = self._last[0]
            self._travel += math.hypot(pose[0] - prev[0], pose[1] - prev[1])
        yaw = pose[2] if len(pose) > 2 else 0.0
        key = (math.floor(pose[0] / cell), math.floor(pose[1] / cell),
               math.floor(((yaw + math.pi) % (2.0 * math.pi)) / TRAIL_SECTOR))
        seen = self._trail.get(key)
        if seen is not None and self._travel - seen > 2.0 * self.config.loop_departure:
            return True
        if seen is None:
            self._trail[key] = self._travel
        return False

    def revisited(self, pose):
        """The side followed at the latest earlier hit point within ``revisit_radius``."""
        r = self.config.revisit_radius
        for x, y, side in reversed(self.hit_list):
            if math.hypot(pose[0] - x, pose[1] - y) < r:
                return side
        return None

    # ------------------------------------------------------------------ one step
    def plan(self, d, pose, goal):
        """What the rule base does now, before any learner: (kind, action, reason).

        ``kind`` is ``'hit'`` (front blocked in go mode: the side is to be chosen, then
        :meth:`act_hit`), ``'go'`` (a go-mode step; ``action`` is the rule's goal seeking) or
        ``'follow'`` (a follow-mode step, action final).
        """
        d = np.asarray(d, dtype=float)
        stuck = self.stuck(pose)
        distance, bearing = target_geometry(pose, goal)
        if self.mode == FOLLOW:
            self.d_min = min(self.d_min, distance)
            loop = self.check_loop(pose)
            if loop == 'switch':
                return 'follow', Action.BACK, 'loop: switch side'
            if loop == 'leave':
                return 'go', safe_goal_action(d, bearing, self.policy), 'loop: leave'
            if not stuck and self.should_leave(d, pose, goal):
                self.leave(pose)
                return 'go', safe_goal_action(d, bearing, self.policy), 'leave'
            action = follow_action(d, self.side, self.policy, self.config, stuck)
            if action == Action.BACK and self.backed:
                return 'follow', self.escape(d), 'escape'
            return 'follow', action, ''
        if front_blocked(d, self.policy, self.config, stuck):
            return 'hit', None, 'hit'
        return 'go', safe_goal_action(d, bearing, self.policy), ''

    def carries_on(self, pose):
        """True for a hit just after a leave (within ``loop_departure`` of it): the rule base
        keeps the side followed before, whoever else might choose."""
        return self.last_leave is not None and math.hypot(
            pose[0] - self.last_leave[0], pose[1] - self.last_leave[1]) < \
            self.config.loop_departure

    def rule_decides_side(self, pose):
        """True where the rule base keeps the side choice to itself, whoever else might
        choose: at a revisited hit point (the Rev-style reversal that keeps the base complete)
        and just after a leave (:meth:`carries_on`)."""
        return self.revisited(pose) is not None or self.carries_on(pose)

    def default_side(self, d, pose, goal):
        """The side the rule base itself takes at a hit here: the other way than last time at
        a revisited hit point, the side followed before just after a leave, else
        :meth:`hit_side`."""
        before = self.revisited(pose)
        if before is not None:
            return -before             # Rev-style: the other way than last time here
        if self.mapped:
            side = self.map_side(target_geometry(pose, goal)[1])
            if side:
                return side            # rules: map: the side the planned path goes round
        if self.carries_on(pose):
            return self.last_side      # hit again just after leaving: carry on as before
        return self.hit_side(np.asarray(d, dtype=float), target_geometry(pose, goal)[1])

    def act_hit(self, d, pose, goal, side=None):
        """Start following at a hit point on ``side`` (None: :meth:`default_side`); the action."""
        d = np.asarray(d, dtype=float)
        if side is None:
            side = self.default_side(d, pose, goal)
        stuck = self.stuck(pose)
        self.start_follow(side, pose, goal)
        action = follow_action(d, side, self.policy, self.config, stuck)
        if action == Action.BACK and self.backed:
            return self.escape(d)
        return action
