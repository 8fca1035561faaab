"""What a value looks like after a trip through a ROS message, for code on both sides.

The headless runner passes its observations through these same functions so that it sees
exactly what the controller sees over DDS (LaserScan ranges are float32; the yaw travels as a
quaternion), which is what makes the headless/ROS parity test hold bit for bit.
"""
import math

import numpy as np


def yaw_to_quaternion(yaw):
    """(x, y, z, w) of a rotation by ``yaw`` about +z (REP 103)."""
    half = 0.5 * float(yaw)
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(x, y, z, w):
    """Yaw (rad, [-pi, pi]) of a quaternion; NaN components give NaN."""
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
    ``scan_time`` is unknown (0 or not finite).
    """
    if not (math.isfinite(scan_time) and scan_time > 0.0):
        return None
    return int(1.5 * scan_time * 1e9)
