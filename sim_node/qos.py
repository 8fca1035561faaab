"""The one QoS module of the graph: every node (sim, critic, controller) and uhlm-graph's monitor
take their profiles from here. Free of uhlm_ros, so the sim can import it (msg_docs/graph.md
explains each choice).
"""
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def keep_last(depth, best_effort=False, latched=False):
    """A keep-last profile of ``depth``: reliable unless ``best_effort``, transient local with
    ``latched`` (else rclpy's default durability, volatile)."""
    extra = dict(durability=DurabilityPolicy.TRANSIENT_LOCAL) if latched else {}
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else
                      ReliabilityPolicy.RELIABLE, **extra)


# Observations (scan, odom, clock) from the sim: reliable, a short queue.
RELIABLE_10 = keep_last(10)
RELIABLE_50 = keep_last(50)
RELIABLE_200 = keep_last(200)
# The critic is not in the lockstep loop and may fall behind it for a moment: sensor-data QoS
# (best effort, compatible with any publisher) with a queue deep enough to catch up. 50, not
# 200: the reader's history holds what it queues at the largest size seen, so oversized scans
# (refused by size, unread) cost at most 50 of them (benchmarks/
# bench_hardening.py --only soak).
SENSOR_DEEP = keep_last(50, best_effort=True)
# cmd_vel: only the latest command matters.
CMD_VEL = keep_last(1)
# State whose last value a late joiner needs (the goal in force, the cluster markers).
LATCHED_1 = keep_last(1, latched=True)
# goal_pose input: reliable and volatile, so RViz's 2D Goal Pose tool and `ros2 topic pub`
# with default QoS match (a transient-local reader would refuse their volatile writers).
GOAL_INPUT = keep_last(10)
# Records (award, uhlm/steps): volatile, so `ros2 topic echo --once` shows the next, i.e. a
# recent, sample; reliable with a deep writer queue so a slow reader loses nothing once matched.
# uhlm-graph's monitor matches them before the sim is un-paused, so it hears every record.
RECORDS = keep_last(1000)
# Episode events: the last two (an episode's end and the next start) stay latched, so a late
# joiner learns where the run stands and `echo --once` shows a recent event.
EPISODE_EVENTS = keep_last(2, latched=True)
# The monitor's readers: deep, so nothing is dropped while the script is busy.
MONITOR_RECORDS = keep_last(20000)
MONITOR_EVENTS = keep_last(2000, latched=True)


def quiet(matched=None):
    """Event callbacks for a writer without rclpy's default QoS-event handlers.

    Each default handler is one more waitable that rclpy's Python executor rebuilds into the
    wait set at every wake-up, which was most of the sim's CPU per lockstep step. The readers
    keep their defaults, so an incompatible QoS is still reported (by the reader's node).
    """
    return PublisherEventCallbacks(matched=matched, use_default_callbacks=False)


def quiet_reader(matched=None):
    """The same for a reader whose QoS warnings nobody needs (uhlm-graph's monitor)."""
    return SubscriptionEventCallbacks(matched=matched, use_default_callbacks=False)
