"""Pieces both learning-side nodes use: scan/odom pairing, message conversion, the start-up
gate; the QoS profiles and the main() idiom are the graph's one set in :mod:`sim_node.qos` and
:mod:`sim_node.run` (re-exported here, so the sim need not import uhlm_ros)."""
from collections import OrderedDict
import math

from rclpy.clock import Clock, ClockType

from sim_node.qos import (CMD_VEL, GOAL_INPUT, LATCHED_1, quiet, RECORDS,  # noqa: F401
                          RELIABLE_10, RELIABLE_200, RELIABLE_50, SENSOR_DEEP)
from sim_node.run import declare, guarded, one_line, run_node  # noqa: F401
from uhlm_ros.navigation.wire import quaternion_to_yaw, stamp_key


MAX_SCAN_RANGES = 4096      # the sim's n_beams limit
# A LaserScan of MAX_SCAN_RANGES ranges and as many intensities, with a header and frame id to
# spare, in CDR: anything longer is refused before it is deserialised.
MAX_SCAN_BYTES = 8 * MAX_SCAN_RANGES + 4096


def bounded_scan_callback(node, callback):
    """A raw (serialized) LaserScan subscription callback that refuses oversized scans.

    rclpy would turn a 100,000-range scan into Python objects before any check of ours; taking
    the CDR bytes and checking their length first keeps the memory and the time per oversized
    message flat. Scans within the limit are deserialised and handed on.
    """
    from sensor_msgs.msg import LaserScan

    def check(msg):
        if len(msg.ranges) > MAX_SCAN_RANGES:
            node.get_logger().warn('dropping a scan of %d ranges (at most %d)'
                                   % (len(msg.ranges), MAX_SCAN_RANGES),
                                   throttle_duration_sec=5.0)
            return None
        return callback(msg)

    return bounded_callback(node, check, LaserScan, 'scan', MAX_SCAN_BYTES,
                            '%d ranges' % MAX_SCAN_RANGES)


# Every other message the learning nodes take (odometry, goal, award, episode event, contact)
# is a few hundred bytes plus its strings (frame ids, the episode record's values): anything
# longer is hostile and refused before it is deserialised, so neither rclpy nor a pairing
# buffer holds it (a 400 kB frame id in 200-deep odometry cost 144 MB).
MAX_MESSAGE_BYTES = 64 * 1024


def bounded_callback(node, callback, msg_type, topic, limit=MAX_MESSAGE_BYTES, why=''):
    """A raw (serialized) subscription callback that drops messages longer than ``limit``
    bytes (one warning per 5 s) and hands the others, deserialised, to ``callback``."""
    from rclpy.serialization import deserialize_message

    def on_raw(raw):
        if len(raw) > limit:
            node.get_logger().warn('dropping a %s message of %d bytes (at most %d%s)'
                                   % (topic, len(raw), limit, ': ' + why if why else ''),
                                   throttle_duration_sec=5.0)
            return None
        return callback(deserialize_message(raw, msg_type))

    return on_raw


def pose_from_odometry(msg):
    """(x, y, yaw) of a nav_msgs/Odometry; may contain NaN if the message does."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return float(p.x), float(p.y), quaternion_to_yaw(q.x, q.y, q.z, q.w)


def goal_from_pose_stamped(msg):
    """(x, y) of a geometry_msgs/PoseStamped, or None if not finite."""
    x, y = float(msg.pose.position.x), float(msg.pose.position.y)
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


def finite_goal(node, msg):
    """(x, y) of a geometry_msgs/PoseStamped; None, after a throttled warning of ``node``, when
    it is not finite (the nodes ignore such a goal)."""
    goal = goal_from_pose_stamped(msg)
    if goal is None:
        node.get_logger().warn('ignoring a goal that is not finite', throttle_duration_sec=5.0)
    return goal


def warn_time_jump(node, last_key, key, state):
    """A throttled warning of ``node``: the stamps jumped from ``last_key`` to ``key`` (ns), so
    ``state`` starts over."""
    node.get_logger().warn(
        'stamps jumped %s from %.3f s to %.3f s: %s reset'
        % ('back' if key < last_key else 'ahead', last_key * 1e-9, key * 1e-9, state),
        throttle_duration_sec=5.0)


# A stamp this far before the last observation paired is not a late message but a clock that
# went back (the sim restarted, sim time starts again at 0); this far after it, a clock that
# jumped ahead. Either resets the pairing state (like tf2's and Nav2's "jump back in time").
JUMP_BACK_NS = 1_000_000_000            # 2 control periods
JUMP_AHEAD_NS = 3600 * 1_000_000_000    # an hour of sim time between two steps


class ObservationPairer:
    """Pairs /scan and /odom of the same control step by their header stamp.

    Returns each complete (key, scan, odom) once, in stamp order; an observation older than the
    last one returned is dropped (it can no longer be acted on), unless it is more than
    JUMP_BACK_NS older or JUMP_AHEAD_NS newer: then the time base jumped, the buffers are
    cleared, ``on_jump(last_key, key)`` is called and pairing starts again from that message.
    Buffers are bounded.
    """

    def __init__(self, max_buffered=20, on_jump=None):
        self.max_buffered = max_buffered
        self.on_jump = on_jump
        self._scans = OrderedDict()
        self._odoms = OrderedDict()
        self.last_key = None
        self.jumps = 0

    def reset(self):
        """Forget everything buffered and the last key (a new time base)."""
        self._scans.clear()
        self._odoms.clear()
        self.last_key = None

    def add_scan(self, msg):
        return self._add(self._scans, self._odoms, msg, is_scan=True)

    def add_odom(self, msg):
        return self._add(self._odoms, self._scans, msg, is_scan=False)

    def _add(self, mine, other, msg, is_scan):
        key = stamp_key(msg.header.stamp)
        if self.last_key is not None and (key < self.last_key - JUMP_BACK_NS
                                          or key > self.last_key + JUMP_AHEAD_NS):
            last = self.last_key
            self.reset()
            self.jumps += 1
            if self.on_jump is not None:
                self.on_jump(last, key)
        elif self.last_key is not None and key <= self.last_key:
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


class StartGate:
    """A node's start-up gate: items are held until ``ready()`` (the node's own matched counts)
    or until ``wait`` wall seconds after the first held item, then passed to ``release`` in
    order; from then on :meth:`hold` lets everything through. ``wait`` <= 0: always open.

    ``keep``: how many of the newest held items to keep (the controller answers only its newest
    observation; the critic sends every award). ``describe()``: what the timeout warning says
    is missing. Call :meth:`matched` from the matched-endpoint events the gate waits for.
    """

    def __init__(self, node, wait, ready, release, describe, keep=1, safe=None):
        self.node, self.wait = node, wait
        self.open = wait <= 0.0
        self._ready, self._release, self._describe, self._keep = ready, release, describe, keep
        self._held = []
        self._timer = node.create_timer(
            max(wait, 1e-3), guarded(node, self._on_timeout, 'start-up wait', safe),
            clock=Clock(clock_type=ClockType.STEADY_TIME), autostart=False)

    def hold(self, item):
        """False: the gate is open, use ``item`` now. True: the gate took it (and releases it,
        with what it held before, at once if the links are there now)."""
        if self.open:
            return False
        if not self._held:
            self._timer.reset()
        self._held.append(item)
        del self._held[:-self._keep]
        if self._ready():
            self._open()
        return True

    def matched(self):
        """A matched-endpoint event: open if the links are all there now."""
        if not self.open and self._ready():
            self._open()

    def _on_timeout(self):
        if not self.open:
            self.node.get_logger().warn('start-up: after startup_wait %.3g s %s'
                                        % (self.wait, self._describe()))
            self._open()

    def _open(self):
        self.open = True
        self._timer.cancel()
        held, self._held = self._held, []
        for item in held:
            self._release(item)
