"""Situation encoding: the vector the critic's ART-2 clusters for a decision (``situation``).

``'inputs'`` (the paper's): the 15-vector, with the goal distance and bearing (x[12], x[13])
weighted by ``goal_weight``; ``'hidden'``: the actor's last hidden layer; ``'place'``: where the
decision is taken, ``s = (dx / L, dy / L, w cos(wall), w sin(wall), w cos(goal), w sin(goal))``
(:func:`place_vector`). :mod:`uhlm_ros.learners.uhlm` gives the paper basis and the departures.
"""
from dataclasses import dataclass
import math

import numpy as np

from sim_node.params import spec
from uhlm_ros.learners.base import check_finite, check_one_of, N_INPUTS
from uhlm_ros.models.common import clip_coordinate

SITUATIONS = ('inputs', 'hidden', 'place')
PLACE_WIDTH = 6          # situation='place': (dx, dy, wall cos, sin, goal cos, sin)
# situation='place' without a noted pose: the features' default target_distance_scale (m)
FALLBACK_DISTANCE_SCALE = 10.0


@dataclass(frozen=True)
class SituationConfig:
    """What a situation is (the situation-encoding part of ``uhlm`` and ``rnn_rl``)."""

    situation: str = spec('inputs', 'What ART-2 clusters as a situation: the 15-vector inputs, '
                          'the MLP\'s hidden features, or the place (position relative to the '
                          'goal over place_scale, wall and goal directions; a departure from '
                          'the paper\'s inputs).', choices=SITUATIONS)
    goal_weight: float = spec(1.0, 'Factor on the goal distance and bearing inputs (x[12], '
                              'x[13]) in the situation vector ART-2 clusters (situation=inputs '
                              'only; the actor sees the inputs unchanged; 1: as they are).',
                              min=0.0, max=100.0)
    place_scale: float = spec(12.0, 'situation=place: the arena size (m) the position relative '
                              'to the goal is divided by (each coordinate then clipped to '
                              '[-1, 1]).', min=0.1, max=1000.0)
    direction_weight: float = spec(0.5, 'situation=place: factor on the wall-direction and '
                                   'goal-direction unit vectors of the place vector.', min=0.0,
                                   max=100.0)

    def __post_init__(self):
        check_one_of('situation', self.situation, SITUATIONS)
        if not (math.isfinite(float(self.place_scale)) and float(self.place_scale) > 0.0):
            raise ValueError('place_scale must be finite and > 0, got %r' % (self.place_scale,))
        check_finite('goal_weight', self.goal_weight, 0.0)
        check_finite('direction_weight', self.direction_weight, 0.0)


class SituationEncoder:
    """The situation vector of a decision, and the pose the agent notes for it."""

    def __init__(self, config):
        self.config = config
        self._place = None          # (pose, goal) from the agent's note_place
        self._last_place = None     # (x, place vector) of the last predict

    def width(self):
        """The situation vector's length; None for the actor's hidden layer (its width)."""
        return {'inputs': N_INPUTS, 'place': PLACE_WIDTH}.get(self.config.situation)

    @property
    def reuses_nearest(self):
        """True when learn() of a predict's x may reuse that predict's nearest cluster (the
        situation is x itself, so the search would find the same one)."""
        return self.config.situation == 'inputs'

    def note_place(self, pose, goal):
        """The agent's pose (x, y, yaw) and goal (x, y) of the decision ``predict`` comes next
        (situation='place'; ignored for another situation)."""
        self._place = (pose, goal) if self.config.situation == 'place' else None

    def take_place(self):
        """The noted (pose, goal) of this decision (None: none), forgotten once taken."""
        place, self._place = self._place, None
        return place

    def forget(self):
        """Forget the last place (a restored state)."""
        self._last_place = None

    def encode(self, x, memo, actor, place=None):
        """The situation vector of the decision at ``x``: ``memo`` and ``actor`` give the hidden
        features, ``place`` the noted (pose, goal)."""
        cfg = self.config
        if cfg.situation == 'place':
            return self._place_of(x, place)
        if cfg.situation != 'inputs':
            return actor.hidden_of(x, memo)
        if float(cfg.goal_weight) == 1.0:
            return x
        s = np.array(x, dtype=float)
        s[12:14] *= float(cfg.goal_weight)     # goal distance and bearing
        return s

    def _place_of(self, x, place):
        """situation='place': the place vector of the decision at x. ``place`` is the
        (pose, goal) the agent noted for this predict; learn() of the same x reuses it."""
        cfg = self.config
        if place is not None:
            s = place_vector(x, place[0], place[1], float(cfg.place_scale),
                             float(cfg.direction_weight))
            if s is not None:
                self._last_place = (np.array(x, dtype=float), s)
                return s
        last = self._last_place
        if last is not None and same_vector(last[0], x):
            return last[1]
        return place_from_features(x, float(cfg.place_scale), float(cfg.direction_weight))


def same_vector(a, b):
    """a == b for two checked 1-D vectors (the hot path's cheaper np.array_equal)."""
    return a is b or (a.shape == b.shape and bool((a == b).all()))


def _unit(angle, weight):
    return weight * math.cos(angle), weight * math.sin(angle)


def _place(dx, dy, yaw, goal_dir, x, scale, weight):
    """(dx / L, dy / L) clipped to [-1, 1], the wall's and the goal's odom-frame directions."""
    # the wall: the nearest of the 12 sectors (sector j at body angle -pi + j pi / 6)
    j = int(np.argmin(np.asarray(x[:12], dtype=float)))
    wall = yaw - math.pi + j * math.pi / 6.0
    return np.array([min(max(dx / scale, -1.0), 1.0), min(max(dy / scale, -1.0), 1.0),
                     *_unit(wall, weight), *_unit(goal_dir, weight)])


def place_vector(x, pose, goal, scale, weight):
    """situation='place' from the pose (x, y, yaw) and goal (x, y): the position relative to the
    goal over ``scale`` (clipped to [-1, 1]), the wall's and the goal's direction in the odom
    frame as unit vectors times ``weight``. None for a pose or goal that is not finite (or not
    numbers): the caller falls back to :func:`place_from_features`."""
    try:
        px, py, yaw = (float(v) for v in tuple(pose)[:3])
        gx, gy = (float(v) for v in tuple(goal)[:2])
    except (TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in (px, py, yaw, gx, gy)):
        return None
    # positions clipped as the features clip them, so the difference stays finite
    px, py, gx, gy = (clip_coordinate(v) for v in (px, py, gx, gy))
    dx, dy = px - gx, py - gy
    return _place(dx, dy, yaw, math.atan2(-dy, -dx), x, scale, weight)


def place_from_features(x, scale, weight):
    """situation='place' rebuilt from the 15-vector alone (no pose noted): distance x[12] times
    the features' default scale (10 m, so clipped beyond), relative bearing x[13] (the default
    target_direction) and yaw x[14]."""
    yaw = float(x[14]) * 2.0 * math.pi - math.pi
    goal_dir = yaw + float(x[13]) * 2.0 * math.pi - math.pi
    d = float(x[12]) * FALLBACK_DISTANCE_SCALE
    return _place(-d * math.cos(goal_dir), -d * math.sin(goal_dir), yaw, goal_dir, x, scale,
                  weight)
