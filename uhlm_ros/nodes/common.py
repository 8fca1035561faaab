"""Pieces both learning-side nodes use: scan/odom pairing, message conversion; the QoS profiles
and the main() idiom are the graph's one set in :mod:`sim_node.qos` and :mod:`sim_node.run`
(re-exported here, so the sim need not import uhlm_ros)."""
from collections import OrderedDict
import math

from sim_node.qos import (CMD_VEL, GOAL_INPUT, LATCHED_1, quiet, RECORDS,  # noqa: F401
                          RELIABLE_10, RELIABLE_200, RELIABLE_50, SENSOR_DEEP)
from sim_node.run import declare, run_node  # noqa: F401
from uhlm_ros.navigation.wire import quaternion_to_yaw, stamp_key


def pose_from_odometry(msg):
    """(x, y, yaw) of a nav_msgs/Odometry; may contain NaN if the message does."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return float(p.x), float(p.y), quaternion_to_yaw(q.x, q.y, q.z, q.w)


def goal_from_pose_stamped(msg):
    """(x, y) of a geometry_msgs/PoseStamped, or None if not finite."""
    x, y = float(msg.pose.position.x), float(msg.pose.position.y)
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


class ObservationPairer:
    """Pairs /scan and /odom of the same control step by their header stamp.

    Returns each complete (key, scan, odom) once, in stamp order; an observation older than the
    last one returned is dropped (it can no longer be acted on). Buffers are bounded.
    """

    def __init__(self, max_buffered=20):
        self.max_buffered = max_buffered
        self._scans = OrderedDict()
        self._odoms = OrderedDict()
        self.last_key = None

    def add_scan(self, msg):
        return self._add(self._scans, self._odoms, msg, is_scan=True)

    def add_odom(self, msg):
        return self._add(self._odoms, self._scans, msg, is_scan=False)

    def _add(self, mine, other, msg, is_scan):
        key = stamp_key(msg.header.stamp)
        if self.last_key is not None and key <= self.last_key:
            return None
        mine[key] = msg
        while len(mine) > self.max_buffered:
            mine.popitem(last=False)
        if key not in other:
            return None
        partner = other.pop(key)
        del mine[key]
        for buf in (self._scans, self._odoms):     # anything older is now useless
            for old in [k for k in buf if k < key]:
                del buf[old]
        self.last_key = key
        return (key, msg, partner) if is_scan else (key, partner, msg)
