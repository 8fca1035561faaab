"""The paper's 15-vector (section IV) from a laser scan, the robot pose and the target.

Layout of the feature vector (every entry in [0, 1]):

====== ===================================================================================
index  meaning
====== ===================================================================================
0..11  the 12 distance sensors around the body: the scan reduced to 12 sectors (nearest
       valid reading per sector) divided by ``range_max``; sector j is centred on body angle
       ``-pi + j * pi / 6`` (sector 6 straight ahead), like the sim's 12 beams
12     distance to the target divided by ``target_distance_scale``, clipped to 1
13     direction to the target: bearing of the target relative to the robot's heading
       (egocentric, default) or in the odom frame (``absolute``), mapped from [-pi, pi) to [0, 1)
14     direction of the robot: its yaw in the odom frame, mapped from [-pi, pi) to [0, 1)
====== ===================================================================================

REP 117 readings: ``+inf`` (no return within range) counts as ``range_max``; ``-inf`` (too close
to measure) counts as ``range_min``; NaN (measurement error) and finite readings outside
``[range_min, range_max]`` are discarded, never trusted. A sector left with no valid reading is
reported as ``range_max`` and is not counted in ``n_valid``; callers treat a scan with no valid
reading at all as bad input (the controller then stops the robot).

Bounded arithmetic: no input makes a NaN or an infinity by overflow.

* Pose and goal positions are clipped to ``+-MAX_COORDINATE`` (1e6 m, a thousand times the
  largest world) before any difference is taken, so distances stay finite: a goal at
  (1.7e308, 1.7e308) is a goal very far to the north-east (feature 12 is 1, as for any goal
  beyond ``target_distance_scale``). Yaw is only wrapped, which is finite for any finite value.
* Non-finite positions are refused: ``make_features`` raises ValueError, ``target_geometry``
  returns NaN for them (its callers refuse such a pose before: the agent stops, the critic
  does not judge the step).
* In a scan, beams whose angle ``angle_min + i * angle_increment`` is not finite (overflow for
  huge metadata) are discarded like invalid readings; ``angle_increment`` 0 or negative is
  accepted as written (every beam at ``angle_min``, or a clockwise scan).
"""
from dataclasses import dataclass
import functools
import math

import numpy as np

from sim_node.params import spec
# Positions (m) are clipped to +-MAX_COORDINATE before any arithmetic (see the module docstring);
# the clip is shared with the learners' place situations, so it lives with the models.
from uhlm_ros.models.common import clip_coordinate, MAX_COORDINATE  # noqa: F401

N_SECTORS = 12
N_FEATURES = N_SECTORS + 3
TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """Wrap an angle (radians, scalar or array) to [-pi, pi); a non-finite angle gives NaN.
    A scalar (a Python or numpy float or int) gives a float, computed with Python's float
    arithmetic (its ``%`` is numpy's remainder for floats: the same value, at a tenth of the
    cost of a numpy call; the per-step geometry calls it a dozen times)."""
    if isinstance(angle, (float, int)) and not isinstance(angle, bool):
        a = float(angle)
        if not math.isfinite(a):
            return math.nan
        return (a + math.pi) % TWO_PI - math.pi
    with np.errstate(invalid='ignore'):
        return (np.asarray(angle, dtype=float) + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True)
class ScanSectors:
    """Nearest valid distance per sector (metres) and how many sectors had a valid reading."""

    distances: np.ndarray
    n_valid: int


def reduce_scan(ranges, angle_min, angle_increment, range_min, range_max, n_sectors=N_SECTORS):
    """Reduce a scan of any beam count to ``n_sectors`` (nearest valid reading per sector).

    Each beam goes to the sector whose centre (``-pi + j * 2 pi / n_sectors``) is nearest to its
    body angle. Raises ValueError for metadata that cannot describe a scan.
    """
    if not (math.isfinite(range_max) and range_max > 0.0):
        raise ValueError('range_max must be finite and > 0, got %r' % (range_max,))
    if not (math.isfinite(range_min) and 0.0 <= range_min < range_max):
        raise ValueError('range_min must be finite and in [0, range_max), got %r' % (range_min,))
    if not (math.isfinite(angle_min) and math.isfinite(angle_increment)):
        raise ValueError('angle_min and angle_increment must be finite')
    r = np.asarray(ranges, dtype=float).ravel()
    out = np.full(n_sectors, float(range_max))
    if r.size == 0:
        return ScanSectors(out, 0)
    finite, order, starts, present = _scan_layout(float(angle_min), float(angle_increment),
                                                  r.size, n_sectors)
    value = np.where(r == np.inf, range_max, np.where(r == -np.inf, range_min, r))
    with np.errstate(invalid='ignore'):
        valid = (value >= range_min) & (value <= range_max)   # NaN fails both
    if finite is not None:
        valid &= finite
    if not valid.any():                 # (no beam with a finite angle: none valid)
        return ScanSectors(out, 0)
    # the nearest valid reading of each sector: the minimum over its beams (an exact
    # operation, in any order), an invalid beam counting +inf
    nearest = np.minimum.reduceat(np.where(valid, value, np.inf)[order], starts)
    out[present] = np.minimum(out[present], nearest)
    return ScanSectors(out, int(np.count_nonzero(nearest < np.inf)))


def scan_angles(angle_min, angle_increment, size):
    """The beam angles ``angle_min + k angle_increment`` of a scan (read-only, cached per
    geometry; huge metadata overflows to inf without a warning) and whether all are finite."""
    return _scan_angles(float(angle_min), float(angle_increment), int(size))


@functools.lru_cache(maxsize=16)
def _scan_angles(angle_min, angle_increment, size):
    with np.errstate(over='ignore', invalid='ignore'):
        angles = angle_min + angle_increment * np.arange(size)
    angles.setflags(write=False)
    return angles, bool(np.isfinite(angles).all())


@functools.lru_cache(maxsize=16)
def _scan_layout(angle_min, angle_increment, size, n_sectors):
    """Which sector each beam of a scan goes to depends on its metadata alone, so it is worked
    out once per geometry: (the mask of beams whose angle is finite, or None when all are;
    those beams' indices sorted by sector, stably; where each sector's run starts in that
    order; the sectors that have a beam)."""
    angles, all_finite = _scan_angles(angle_min, angle_increment, size)
    finite = None if all_finite else np.isfinite(angles)
    beams = np.arange(size) if all_finite else np.flatnonzero(finite)
    width = TWO_PI / n_sectors
    sector = np.rint((wrap_angle(angles[beams]) + math.pi) / width).astype(int) % n_sectors
    by_sector = np.argsort(sector, kind='stable')
    order, sorted_sector = beams[by_sector], sector[by_sector]
    starts = np.flatnonzero(np.r_[True, sorted_sector[1:] != sorted_sector[:-1]]) \
        if order.size else np.zeros(0, dtype=np.int64)
    layout = (finite, order, starts, sorted_sector[starts])
    for a in layout:
        if a is not None:
            a.setflags(write=False)
    return layout


@dataclass(frozen=True)
class FeatureConfig:
    """How the 15-vector is normalised (see the module docstring)."""

    target_distance_scale: float = spec(10.0, 'Target distance (m) that maps to feature 1.0.',
                                        min=1e-3, max=1e4)
    target_direction: str = spec('relative', 'Direction-to-target feature: relative to the '
                                 'heading or in the odom frame.',
                                 choices=('relative', 'absolute'))

    def __post_init__(self):
        if not (math.isfinite(self.target_distance_scale) and self.target_distance_scale > 0):
            raise ValueError('target_distance_scale must be > 0')
        if self.target_direction not in ('relative', 'absolute'):
            raise ValueError("target_direction must be 'relative' or 'absolute'")


def target_geometry(pose, goal):
    """Distance (m) and bearing relative to the heading (rad, [-pi, pi)) from pose to goal.

    Positions are clipped to +-MAX_COORDINATE first, so both are finite for any finite input;
    a non-finite input gives NaN.
    """
    x, y, yaw = pose
    dx = clip_coordinate(goal[0]) - clip_coordinate(x)
    dy = clip_coordinate(goal[1]) - clip_coordinate(y)
    return math.hypot(dx, dy), float(wrap_angle(math.atan2(dy, dx) - yaw))


def _unit_angle(angle):
    return float((wrap_angle(angle) + math.pi) / TWO_PI)


def make_features(sectors, range_max, pose, goal, config=FeatureConfig()):
    """Build the 15-vector from sector distances (m), the pose (x, y, yaw) and the goal (x, y)."""
    d = np.asarray(sectors, dtype=float)
    if d.shape != (N_SECTORS,):
        raise ValueError('need %d sector distances, got shape %s' % (N_SECTORS, d.shape))
    if np.isnan(d).any():
        raise ValueError('sector distances must not be NaN')
    if not (math.isfinite(range_max) and range_max > 0.0):
        raise ValueError('range_max must be finite and > 0, got %r' % (range_max,))
    if not all(math.isfinite(v) for v in (*pose, *goal[:2])):
        raise ValueError('pose and goal must be finite')
    dist, bearing = target_geometry(pose, goal)
    if config.target_direction == 'absolute':
        bearing = bearing + pose[2]
    x = np.empty(N_FEATURES)
    with np.errstate(over='ignore'):      # a denormal range_max: inf, clipped to 1
        x[:N_SECTORS] = np.clip(d / range_max, 0.0, 1.0)
    x[12] = min(dist / config.target_distance_scale, 1.0)
    x[13] = _unit_angle(bearing)
    x[14] = _unit_angle(pose[2])
    return x
