"""critic_node: judges every control step and publishes the award on ``award``.

Subscribes ``scan``, ``odom`` (paired by stamp) and ``current_goal`` (the sim's latched goal in
force); for the observation of step
k+1 it publishes the award of step k as geometry_msgs/Vector3Stamped: header.stamp = the stamp of
step k's observation (the step whose command is judged), vector.x = award (+1, -1, 0),
vector.y = progress toward the target (m, > 0 closer), vector.z = 1 if the target was visible.
A plain std_msgs/Float32 carries no stamp, so it could not be matched to its step.
"""
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import LaserScan

from uhlm_ros.navigation.award import (COMPONENTS_STATUS, components_values, Critic,
                                       EventPairer, target_visible)
from uhlm_ros.navigation.wire import max_step_gap, stamp_key
from uhlm_ros.nodes.common import (bounded_callback, bounded_scan_callback, finite_goal,
                                   guarded, LATCHED_1, ObservationPairer, pose_from_odometry,
                                   quiet, RECORDS, RELIABLE_10, RELIABLE_200, RELIABLE_50,
                                   run_node, SENSOR_DEEP, StartGate, warn_time_jump)
from uhlm_ros.nodes.params import declare_all, help_rows, make_validator
from uhlm_ros.params import award_config, CRITIC_NODE_PARAMS
from uhlm_ros.records import Award


PAIR_BUFFER = 200       # observations held while their partner is on its way


class CriticNode(Node):
    """Thin adapter over :class:`uhlm_ros.navigation.award.Critic`."""

    def __init__(self, **kwargs):
        super().__init__('critic_node', **kwargs)
        self._values = declare_all(self, CRITIC_NODE_PARAMS)
        self.critic = Critic(award_config(self._values))
        self.add_on_set_parameters_callback(make_validator(CRITIC_NODE_PARAMS, self._rebuild))
        self.goal = None
        self.pairer = ObservationPairer(max_buffered=PAIR_BUFFER, on_jump=self._on_time_jump)
        # The start-up gate (startup_wait): the first awards are held (in order) until award
        # has startup_award_readers matched readers, so none is lost to a reader that matched
        # a moment after the others; opened by the matched event or by the one-shot timer.
        self.gate = StartGate(self, self._values['startup_wait'], self._gate_ready, self._send,
                              self._gate_missing, keep=PAIR_BUFFER)
        # award and award_components are created once scan and odom have each matched a
        # writer on this side (_open_outputs): a writer of award then says the critic hears the
        # sensors, so whoever waits for it (uhlm-graph's monitor, before it un-pauses the sim;
        # the controller's start gate) knows the first observation will not be lost to the
        # critic. A writer-side match alone (the sim's startup_readers) leaves a window in which
        # the sim's first observation reaches a reader that does not yet know the sim.
        self.pub = self.components_pub = None
        # Guarded callbacks (sim_node.run.guarded): an exception is logged, throttled, and
        # answered by forgetting the step being judged (no award is better than a wrong one).
        reset = self.critic.reset
        inputs = SubscriptionEventCallbacks(matched=self._on_input_matched)
        self.scan_sub = self.create_subscription(LaserScan, 'scan', guarded(   # raw: sized first
            self, bounded_scan_callback(self, self._on_scan), 'scan', reset),
            SENSOR_DEEP, raw=True, event_callbacks=inputs)
        # Terminal / contact award components: the rule is in EventPairer.
        self.events = EventPairer(self.critic.config)
        # Raw as well: a message longer than MAX_MESSAGE_BYTES is dropped before it is
        # deserialised (common.bounded_callback). Odometry is as deep as the scans (50): the
        # reader's history keeps what it queues at the largest size seen, and a pair needs both.
        subs = {}
        for msg_type, topic, callback, qos in (
                (Odometry, 'odom', self._on_odom, RELIABLE_50),
                (PoseStamped, 'current_goal', self._on_goal, LATCHED_1),
                (DiagnosticArray, 'episode', self._on_episode, RELIABLE_200),
                (PointStamped, 'collision', self._on_collision, RELIABLE_10)):
            subs[topic] = self.create_subscription(msg_type, topic, guarded(
                self, bounded_callback(self, callback, msg_type, topic), topic, reset), qos,
                raw=True, event_callbacks=inputs if topic == 'odom' else None)
        self.odom_sub = subs['odom']
        self._on_input_matched()

    def _on_input_matched(self, info=None):
        if self.pub is None and self.scan_sub.get_publisher_count() >= 1 and \
                self.odom_sub.get_publisher_count() >= 1:
            self._open_outputs()

    def _open_outputs(self):
        """Create award and award_components (once): see __init__."""
        if self.pub is not None:
            return
        self.pub = self.create_publisher(Vector3Stamped, 'award', RECORDS,   # see sim_node.qos
                                         event_callbacks=quiet(matched=self._gate_matched))
        # The components of every published award, same stamp (msg_docs/critic_node.md).
        self.components_pub = self.create_publisher(DiagnosticArray, 'award_components',
                                                    RECORDS, event_callbacks=quiet())

    def _rebuild(self, changes):
        values = dict(self._values, **changes)
        self.critic.config = award_config(values)
        self.events.config = self.critic.config
        self._values = values

    def _on_episode(self, msg):
        for status in msg.status:
            if status.name == 'episode' and status.message == 'goal':
                self._publish(self.events.event(stamp_key(msg.header.stamp), 'goal'))

    def _on_collision(self, msg):
        self._publish(self.events.event(stamp_key(msg.header.stamp), 'collision'))

    def _on_goal(self, msg):
        goal = finite_goal(self, msg)
        if goal is None:
            return
        if goal != self.goal:
            self.critic.reset()        # progress toward another target is not comparable
        self.goal = goal

    def _on_time_jump(self, last_key, key):
        warn_time_jump(self, last_key, key, 'pairing and critic state')
        self.critic.reset()
        self.events = EventPairer(self.critic.config)   # its keys belong to the old time base

    def _on_scan(self, msg):
        self._judge(self.pairer.add_scan(msg))

    def _on_odom(self, msg):
        self._judge(self.pairer.add_odom(msg))

    def _judge(self, ready):
        if ready is None:
            return
        key, scan, odom = ready
        pose = pose_from_odometry(odom)
        if self.goal is None or not all(math.isfinite(v) for v in pose):
            self.get_logger().warn('no goal yet or pose not finite: no award',
                                   throttle_duration_sec=5.0)
            self.critic.reset()
            return
        visible = target_visible(scan.ranges, scan.angle_min, scan.angle_increment, pose,
                                 self.goal, self.critic.config.visible_margin)
        award = self.critic.observe(key, pose, self.goal, visible, max_step_gap(scan.scan_time))
        if award is not None:
            self._publish(self.events.judged(key, award))

    def _gate_ready(self):
        return (self.pub is not None and
                self.pub.get_subscription_count() >= self._values['startup_award_readers'])

    def _gate_missing(self):
        return 'award has %d reader(s) (want %d): publishing anyway' % (
            self.pub.get_subscription_count() if self.pub is not None else 0,
            self._values['startup_award_readers'])

    def _gate_matched(self, info):
        gate = getattr(self, 'gate', None)      # events may come before the gate exists
        if gate is not None:
            gate.matched()

    def _publish(self, award):
        self._open_outputs()      # an observation's callback may run before the matched events
        if award is None or self.gate.hold(award):     # held in order until award's readers
            return
        self._send(award)

    def _send(self, award):
        msg = Vector3Stamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(award.key, 1_000_000_000)
        msg.header.frame_id = 'odom'
        record = Award(award.key, award.value, award.progress, award.visible)
        msg.vector.x, msg.vector.y, msg.vector.z = record.vector()
        self.pub.publish(msg)
        if award.components is not None:
            parts = DiagnosticArray()
            parts.header = msg.header
            parts.status = [DiagnosticStatus(
                level=DiagnosticStatus.OK, name=COMPONENTS_STATUS, message='',
                values=[KeyValue(key=k, value=v) for k, v in components_values(award)])]
            self.components_pub.publish(parts)


def main(args=None):
    """Entry point of `ros2 run uhlm_ros critic_node`."""
    run_node(CriticNode, 'critic_node', args, parameters=help_rows(CRITIC_NODE_PARAMS),
             doc=__doc__)


if __name__ == '__main__':
    main()
