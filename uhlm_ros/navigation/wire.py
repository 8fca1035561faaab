"""What a value looks like after a trip through a ROS message, for code on both sides.

The headless runner passes its observations through these same functions so that it sees
exactly what the controller sees over DDS (LaserScan ranges are float32; the yaw travels as a
quaternion), which is what makes the headless/ROS parity test hold bit for bit.

Bounded arithmetic: a quaternion that is not of unit norm is normalised first (a
zero or non-finite one gives NaN, which the nodes refuse as a non-finite pose); a ``scan_time``
outside [MIN_SCAN_TIME, MAX_SCAN_TIME] counts as unknown; records (``/uhlm/steps`` values, CSV
cells) carry a non-finite float as the empty string, never as 'nan' or 'inf'.
"""
import math

import numpy as np


def yaw_to_quaternion(yaw):
    """(x, y, z, w) of a rotation by ``yaw`` about +z (REP 103); NaN for a non-finite yaw."""
    half = 0.5 * float(yaw)
    if not math.isfinite(half):
        return 0.0, 0.0, math.nan, math.nan
    return 0.0, 0.0, math.sin(half), math.cos(half)


# A scan_time (s) outside [MIN_SCAN_TIME, MAX_SCAN_TIME] is not a control period: the step gap
# counts as unknown (a denormal scan_time gave a gap of 0 ns: every step a new episode).
MIN_SCAN_TIME = 1e-6
MAX_SCAN_TIME = 3600.0
# |norm^2 - 1| up to which a quaternion counts as a unit one and is used as it is (bit for bit
# the formula of before; every quaternion of yaw_to_quaternion is within 1e-15).
UNIT_TOLERANCE = 1e-9


def quaternion_to_yaw(x, y, z, w):
    """Yaw (rad, [-pi, pi]) of a quaternion, normalised first unless it is a unit one.

    A zero quaternion or one with a non-finite component gives NaN (never an overflow: huge
    components are scaled down before squaring).
    """
    x, y, z, w = float(x), float(y), float(z), float(w)
    norm2 = x * x + y * y + z * z + w * w
    if not abs(norm2 - 1.0) <= UNIT_TOLERANCE:
        m = max(abs(x), abs(y), abs(z), abs(w))
        if not (math.isfinite(m) and m > 0.0):
            return math.nan
        x, y, z, w = x / m, y / m, z / m, w / m
        n = math.sqrt(x * x + y * y + z * z + w * w)   # in [1, 2]: no overflow, no zero
        x, y, z, w = x / n, y / n, z / n, w / n
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def stamp_key(stamp):
    """An integer key (nanoseconds) for a builtin_interfaces/Time, used to pair messages."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def as_float32(values):
    """Values as a float32 message field would carry them, back as float64."""
    return np.asarray(values, dtype=np.float32).astype(np.float64)


def through_odometry(pose):
    """A pose (x, y, yaw) after the trip through nav_msgs/Odometry."""
    x, y, yaw = pose
    return float(x), float(y), quaternion_to_yaw(*yaw_to_quaternion(yaw))


def max_step_gap(scan_time):
    """Largest stamp difference (ns) of two consecutive observations of one episode.

    The sim publishes one observation per control period (``LaserScan.scan_time``) and leaves
    an extra period between episodes, so anything beyond 1.5 periods is not one step. None when
    ``scan_time`` is unknown (not finite or outside [MIN_SCAN_TIME, MAX_SCAN_TIME], 0 included).
    """
    if not (math.isfinite(scan_time) and MIN_SCAN_TIME <= scan_time <= MAX_SCAN_TIME):
        return None
    return int(1.5 * scan_time * 1e9)


def record_float(value):
    """A float as a record carries it (``/uhlm/steps`` values, CSV cells): ``repr`` of the
    float, or '' when it is not finite (never the strings 'nan' or 'inf')."""
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):
        return ''
    return repr(value) if math.isfinite(value) else ''


def parse_record_float(text):
    """The float of a record string written by :func:`record_float`: NaN for '' (or anything
    that is not a finite number)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return math.nan
    return value if math.isfinite(value) else math.nan
