"""Pieces both learning-side nodes use: QoS profiles, scan/odom pairing, message conversion."""
from collections import OrderedDict
import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

from uhlm_ros.navigation.wire import quaternion_to_yaw, stamp_key

RELIABLE_10 = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
RELIABLE_50 = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
# Records others log (awards, step records): a deep, transient-local writer history, so a slow
# reader such as the graph's monitor loses nothing while it catches up, and a reader whose
# match completes a moment after the first records still gets them.
RECORDS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The critic is not in the lockstep loop and may fall behind it for a moment: sensor-data QoS
# (best effort, compatible with any publisher) with a queue deep enough to catch up.
SENSOR_DEEP = QoSProfile(depth=200, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE_200 = QoSProfile(depth=200, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE)
CMD_VEL = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE)
LATCHED_1 = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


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


def run_node(make_node, name, args=None, before_destroy=None):
    """main() of a node (demo_nodes_py style): spin until Ctrl-C or SIGTERM, then clean up.

    A ValueError while building the node (a refused start-up parameter, an unreadable model
    file) is printed with the reason and exits with code 2; nothing is saved then.
    ``before_destroy(node)`` runs at shutdown (the controller saves its model there).
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print('[%s] cannot start: %s' % (name, exc), file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            if before_destroy is not None:
                before_destroy(node)
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)
