"""controller_node: the hybrid MLP-ART-RL controller as a ROS 2 node.

A thin adapter over :class:`uhlm_ros.navigation.agent.Agent`: it pairs ``scan`` and ``odom`` by
stamp, waits (at most ``award_timeout``) for the critic's award of the previous step so learning
and deciding happen in the same order as in the headless runner, publishes one ``cmd_vel`` per
observation, and learns from each ``award`` matched by stamp to the step it judges.
Event-driven: a one-shot timer ends the wait for an award, a watchdog re-armed by every
observation stops the robot when inputs go stale; nothing polls.
Topics, services and parameters: msg_docs/controller_node.md.
"""
import collections
import math
import os
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from uhlm_ros import learners
from uhlm_ros.models.state import clean_temporaries
from uhlm_ros.navigation.agent import Agent, STOP
from uhlm_ros.navigation.map_memory import MapMemory, memory_arrays, read_memory
from uhlm_ros.navigation.wire import max_step_gap, stamp_key
from uhlm_ros.nodes.common import (bounded_callback, bounded_scan_callback, CMD_VEL,
                                   finite_goal, guarded, LATCHED_1, ObservationPairer,
                                   pose_from_odometry, quiet, RECORDS, RELIABLE_10, RELIABLE_50,
                                   run_node, StartGate, warn_time_jump)
from uhlm_ros.nodes.params import (apply_aliases, declare_all, help_rows, make_validator,
                                   unknown_overrides)
from uhlm_ros.params import (agent_config, ALIASES, learner_params, make_learner,
                             RUNTIME_PARAMS)
from uhlm_ros.records import Award, Decision, Learned


STALE_GAPS = 3              # observation intervals the stale watchdog looks back on
MAX_EXPECTED_GAP_S = 5.0    # an interval longer than this is a pause, not the step rate
MEMORY_NS = 'uhlm_map_memory'   # uhlm/cluster_markers: the map memory's POINTS marker


def _kv(**values):
    return [KeyValue(key=k, value=str(val)) for k, val in values.items()]


def _pairs(pairs):
    return [KeyValue(key=k, value=v) for k, v in pairs]


def unknown_parameter_warnings(names, learner):
    """One line per start-up value no table of the controller has (it has no effect): a
    parameter of another learner names the learners that take it."""
    lines = []
    for name in names:
        takers = [n for n in learners.names() if name in learners.parameters(n)]
        if takers:
            lines.append('parameter %s is not one of learner %s\'s, ignored (learners that take '
                         'it: %s)' % (name, learner, ', '.join(takers)))
        else:
            lines.append('parameter %s is not a parameter of controller_node, ignored' % name)
    return lines


class ControllerNode(Node):
    """Thin rclpy adapter around the shared Agent."""

    def __init__(self, **kwargs):
        super().__init__('controller_node', **kwargs)
        apply_aliases(self, ALIASES)
        self.values = declare_all(self, RUNTIME_PARAMS)
        # Only the chosen learner's parameters (from the registry, with its defaults).
        self.model_table = learner_params(self.values['learner'])
        self.values.update(declare_all(self, self.model_table))
        self._warn_unknown(unknown_overrides(self))
        self.table = RUNTIME_PARAMS + self.model_table
        v = self.values
        self.learner = self._make_or_load_learner(v)
        self.agent = Agent(self.learner, agent_config(v), seed=v['seed'],
                           memory=self._load_memory(v))
        self.add_on_set_parameters_callback(make_validator(self.table, self._rebuild))

        self.goal = None
        self.pairer = ObservationPairer(on_jump=self._on_time_jump)
        self.prev_key = None
        self.waiting = None             # (key, scan, odom, wall time) held for an award
        self.last_obs_key = None
        self.stale = False
        self.last_mode = ''
        self.last_award = 0
        self.steps = self.learned_steps = 0
        self.award_timeouts = 0     # decisions taken without the previous step's award
        # No award came within award_timeout: the writers on award (counted, not known) may be
        # idle tools or a critic that is gone, so no step waits again until an award arrives.
        self.awards_silent = False
        self.markers = MarkerArray()

        pub = self.create_publisher         # quiet(): see sim_node.qos
        self.cmd_pub = pub(Twist, 'cmd_vel', CMD_VEL,
                           event_callbacks=quiet(matched=lambda info: self._gate_matched()))
        self.step_pub = pub(DiagnosticArray, 'uhlm/steps', RECORDS,
                            event_callbacks=quiet(matched=lambda info: self._gate_matched()))
        self.marker_pub = pub(MarkerArray, 'uhlm/cluster_markers', LATCHED_1,
                              event_callbacks=quiet())
        self.diag_pub = pub(DiagnosticArray, '/diagnostics', RELIABLE_10,
                            event_callbacks=quiet())
        self._publish_memory()      # a loaded map memory (map_memory)
        # Every callback is guarded (sim_node.run.guarded): an exception is logged, throttled,
        # and answered by stopping the robot; the node goes on.
        stop = self._safe_stop
        self.create_subscription(LaserScan, 'scan', guarded(     # raw: sized before decoding
            self, bounded_scan_callback(self, self._on_scan), 'scan', stop),
            qos_profile_sensor_data, raw=True)
        # The other inputs are raw too: anything longer than MAX_MESSAGE_BYTES is dropped
        # before it is deserialised (common.bounded_callback).
        for msg_type, topic, callback, qos in (
                (Odometry, 'odom', self._on_odom, RELIABLE_10),
                (PoseStamped, 'current_goal', self._on_goal, LATCHED_1),
                (Vector3Stamped, 'award', self._on_award, RELIABLE_50)):
            events = SubscriptionEventCallbacks(matched=lambda info: self._gate_matched()) \
                if topic == 'award' else None
            sub = self.create_subscription(msg_type, topic, guarded(
                self, bounded_callback(self, callback, msg_type, topic), topic, stop), qos,
                raw=True, event_callbacks=events)
        self.award_sub = sub
        self.create_service(Trigger, '~/save_model', guarded(
            self, self._on_save, 'save_model', default=_failed_response))

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall_clock = wall
        self._award_timer = self._stale_timer = None
        self._make_timers()
        # The start-up gate (startup_wait): the first observation is held until the award input
        # has a matched writer and uhlm/steps its readers, so neither the critic's first award
        # nor the first decision record is lost to a link that matched a moment after the others
        # (in a graph on a loaded machine that broke the pairing of the whole run). Opened by a
        # matched event or by this one-shot timer.
        self.gate = StartGate(self, v['startup_wait'], self._gate_ready, self._observe,
                              self._gate_missing, keep=1, safe=stop)
        self.create_timer(1.0, guarded(self, self._publish_diagnostics, 'diagnostics'),
                          clock=wall)
        if v['save_period'] > 0:
            self.create_timer(v['save_period'], guarded(self, self.save_model, 'periodic save'),
                              clock=wall)

    # -- set-up ------------------------------------------------------------------------------
    def _check_model_file(self, path):
        """Refuse at start a model_file whose folder cannot be written; clean its leftovers."""
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise ValueError('parameter model_file: folder %s does not exist, got %r'
                             % (folder, path))
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ValueError('parameter model_file: folder %s is not writable, got %r'
                             % (folder, path))
        if os.path.isdir(path):
            raise ValueError('parameter model_file: %r is a folder, not a file' % path)
        removed = clean_temporaries(path)
        if removed:
            self.get_logger().warn('removed %d temporary file(s) of interrupted saves of %s'
                                   % (len(removed), path))

    def _make_or_load_learner(self, v):
        path = v['model_file']
        if path:
            self._check_model_file(path)
        if path and os.path.exists(path):
            learner = learners.load(path, v['learner'])   # a bad file raises, naming itself
            if learner.name != v['learner']:
                self.get_logger().warn('%s holds a %s learner; using it instead of %s'
                                       % (path, learner.name, v['learner']))
            self.get_logger().info('resumed %s from %s (%d clusters)'
                                   % (learner.name, path, learner.n_clusters))
            return learner
        return make_learner(v, self.model_table)

    def _warn_unknown(self, names):
        for line in unknown_parameter_warnings(names, self.values['learner']):
            self.get_logger().warning(line)

    def _load_memory(self, v):
        """The map memory the run starts from: model_file's when it holds one (a bad one raises,
        naming the file), else an empty one."""
        memory = MapMemory(v['map.memory_radius'], v['map.memory_max'])
        path = v['model_file']
        if path and os.path.exists(path) and read_memory(path, memory):
            self.get_logger().info('resumed a map memory of %d obstacle points from %s%s' % (
                memory.n_points_, path, '' if v['map.memory'] else
                ' (map.memory is false: no map starts from it)'))
        return memory

    def _rebuild(self, changes):
        values = dict(self.values, **changes)
        config = agent_config(values)            # ValueError refuses the change
        self.agent.config = config
        self.agent.turn.limits = config.limits
        self.values = values
        if {'award_timeout', 'input_timeout'} & set(changes):
            self._make_timers()

    def _make_timers(self):
        """One-shot award wait and the stale-input watchdog (both idle until armed)."""
        for timer in (self._award_timer, self._stale_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._award_timer = self.create_timer(
            max(self.values['award_timeout'], 1e-3),
            guarded(self, self._on_award_timeout, 'award wait', self._safe_stop),
            clock=self._wall_clock, autostart=False)
        self._stale_timer = self.create_timer(
            max(self.values['input_timeout'], 1e-3), guarded(self, self._on_stale,
                                                             'stale watchdog', self._safe_stop),
            clock=self._wall_clock, autostart=False)
        self._stale_period_ns = int(self.values['input_timeout'] * 1e9)
        self._gaps = collections.deque(maxlen=STALE_GAPS)
        self._last_obs_wall = None

    # -- inputs ------------------------------------------------------------------------------
    def _on_goal(self, msg):
        goal = finite_goal(self, msg)
        if goal is not None:
            self.goal = goal
            self._gate_matched()        # the start gate waits for the goal too

    def _on_time_jump(self, last_key, key):
        """The stamps jumped (sim restarted, clock reset): start over from this observation."""
        warn_time_jump(self, last_key, key, 'pairing and episode state')
        self.waiting = None
        self._award_timer.cancel()
        self.agent.end_episode()         # no award can reach the records of the old time base
        self.agent.turn.cancel()
        self.prev_key = self.last_obs_key = None

    def _safe_stop(self):
        """The safe action after an unexpected error: drop what was held and stop the robot."""
        self.waiting = None
        self._award_timer.cancel()
        self.agent.turn.cancel()
        self._publish_command(0.0, 0.0)

    def _on_scan(self, msg):
        self._observe(self.pairer.add_scan(msg))

    def _on_odom(self, msg):
        self._observe(self.pairer.add_odom(msg))

    def _arm_stale_watchdog(self):
        """Re-arm the stale-input watchdog: input_timeout after the next observation was due.

        The next observation is due one observation interval after this one: the smallest of
        the last STALE_GAPS wall gaps (a few ms in lockstep, one control period in realtime
        mode at real_time_factor 1), so the stop comes input_timeout after the last input in
        lockstep and one pause does not stretch it.
        """
        if self.values['input_timeout'] <= 0.0:
            return                  # off
        now = time.monotonic()
        if self._last_obs_wall is not None:
            self._gaps.append(min(now - self._last_obs_wall, MAX_EXPECTED_GAP_S))
        self._last_obs_wall = now
        period = self.values['input_timeout'] + (min(self._gaps) if self._gaps else 0.0)
        period_ns = int(period * 1e9)
        if abs(period_ns - self._stale_period_ns) > 0.05 * self._stale_period_ns:
            self._stale_timer.timer_period_ns = period_ns
            self._stale_period_ns = period_ns
        self._stale_timer.reset()               # a complete observation: inputs are fresh

    def _gate_ready(self):
        # cmd_vel's reader too (a command published before the sim's reader matched is lost),
        # and the goal (without one the answer is a stop, which the lockstep sim would take for
        # the first step's command)
        return (self.award_sub.get_publisher_count() >= 1 and
                self.cmd_pub.get_subscription_count() >= 1 and
                self.step_pub.get_subscription_count() >= self.values['startup_step_readers']
                and self.goal is not None)

    def _gate_missing(self):
        return ('award has %d writer(s), cmd_vel %d reader(s), uhlm/steps %d reader(s) (want 1, '
                '1 and %d), goal %s: deciding anyway'
                % (self.award_sub.get_publisher_count(), self.cmd_pub.get_subscription_count(),
                   self.step_pub.get_subscription_count(), self.values['startup_step_readers'],
                   'known' if self.goal is not None else 'not received'))

    def _gate_matched(self):
        gate = getattr(self, 'gate', None)      # events may come before the gate exists
        if gate is not None:
            gate.matched()

    def _observe(self, ready):
        if ready is None:
            return
        if self.gate.hold(ready):      # held until the links are there (newest only)
            return
        self._arm_stale_watchdog()
        if self.waiting is not None:           # a newer observation overtakes a held one
            self._decide(*self.waiting[:3])
        key, scan = ready[0], ready[1]
        gap = max_step_gap(scan.scan_time)
        if self.last_obs_key is not None and gap is not None and key - self.last_obs_key > gap:
            # Not one step after the last observation: a new episode (the sim leaves a gap) or
            # lost messages. No award can reach the records kept so far.
            self.agent.end_episode()
            self.prev_key = None
            episode_ended = True
            self._publish_memory()
        else:
            episode_ended = False
        self.last_obs_key = key
        self.stale = False
        self.waiting = (*ready, time.monotonic())
        if self.goal is not None:
            # What no learning changes (the scan's sectors, the episode map's marks and plan)
            # is done now, while the critic judges the previous step: off the critical path.
            odom = ready[2]
            self.agent.prepare(key, scan.ranges, scan.angle_min, scan.angle_increment,
                               scan.range_min, scan.range_max, pose_from_odometry(odom),
                               self.goal)
        self._try_decide()
        if episode_ended and self.values['model_file']:
            self.save_model()         # at every episode end (after the first decision of the next)

    def _on_award(self, msg):
        v = msg.vector
        try:     # any finite total of the critic's components is an award
            award = Award.from_vector(stamp_key(msg.header.stamp), v.x, v.y, v.z)
        except ValueError as exc:
            self.get_logger().warn('ignoring %s' % exc, throttle_duration_sec=5.0)
            return
        self.awards_silent = False  # a critic is judging: wait for its awards again
        learned = self.agent.apply_award(award.key, award.value)
        self._try_decide()          # the command first: the learned record is off the loop
        if learned is not None:
            self.last_award = learned.award
            self.learned_steps += 1
            self._publish_learned(learned)

    def _on_award_timeout(self):
        """award_timeout passed while an observation waited: decide without the award."""
        self._award_timer.cancel()
        if self.waiting is not None:
            self.award_timeouts += 1
            self.awards_silent = True
            self.get_logger().warn(
                'no award of the previous step within award_timeout %.3g s: deciding without '
                'it (that step is not learned; %d so far), and without waiting until an award '
                'comes'
                % (self.values['award_timeout'], self.award_timeouts),
                throttle_duration_sec=5.0)
            self._decide(*self.waiting[:3])

    # -- deciding ----------------------------------------------------------------------------
    def _try_decide(self):
        if self.waiting is None:
            return
        key, scan, odom, since = self.waiting
        if (self.prev_key is not None and self.agent.expects_award(self.prev_key)
                and self.award_sub.get_publisher_count() > 0 and not self.awards_silent
                and time.monotonic() - since < self.values['award_timeout']):
            if self._award_timer.is_canceled():
                self._award_timer.reset()       # the award of the previous step is on its way
            return
        self._decide(key, scan, odom)

    def _decide(self, key, scan, odom):
        self.waiting = None
        self._award_timer.cancel()
        pose = pose_from_odometry(odom)
        if self.goal is None:
            self.get_logger().warn('no goal on current_goal yet: standing still',
                                   throttle_duration_sec=5.0)
            self._publish_command(0.0, 0.0)
            return
        d = self.agent.decide(key, scan.ranges, scan.angle_min, scan.angle_increment,
                              scan.range_min, scan.range_max, pose, self.goal)
        if d.mode == STOP:
            self.get_logger().warn('stopping: %s' % d.reason, throttle_duration_sec=5.0)
        self._publish_command(d.linear, d.angular)
        self._publish_decision(key, d.mode, d.action, d.linear, d.angular, pose, d.outputs)
        self.prev_key = key
        self.steps += 1

    def _on_stale(self):
        """No complete observation (scan and odom of one stamp) for input_timeout."""
        self._stale_timer.cancel()              # re-armed by the next observation
        if self.waiting is not None:
            # An observation is held for the critic's award (at most award_timeout): the
            # inputs are not stale, and a zero Twist now would be taken for this step's command.
            self._stale_timer.reset()
            return
        if self.stale:
            return
        self.stale = True
        self.agent.turn.cancel()
        self._publish_command(0.0, 0.0)
        self.get_logger().warn('no complete scan + odometry for input_timeout %.1f s: '
                               'robot stopped' % self.values['input_timeout'])

    # -- outputs -----------------------------------------------------------------------------
    def _publish_command(self, linear, angular):
        msg = Twist()
        msg.linear.x = float(linear) if math.isfinite(linear) else 0.0
        msg.angular.z = float(angular) if math.isfinite(angular) else 0.0
        self.cmd_pub.publish(msg)

    def _stamped(self, key, name, values):
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(key, 1_000_000_000)
        msg.header.frame_id = 'odom'
        msg.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name=name,
                                       hardware_id='uhlm_ros', values=values)]
        return msg

    def _publish_decision(self, key, mode, action, linear, angular, pose, outputs=None):
        self.last_mode = mode
        record = Decision(key, mode, action, linear, angular, *pose, self.learner.n_clusters,
                          self.learner.vigilance_, tuple(outputs) if outputs is not None else ())
        self.step_pub.publish(self._stamped(key, Decision.STATUS, _pairs(record.values())))

    def _publish_learned(self, learned):
        record = Learned.from_step(learned, self.learner.n_clusters)
        self.step_pub.publish(self._stamped(learned.key, Learned.STATUS,
                                            _pairs(record.values())))
        if record.created:
            self._add_marker(learned, learned.info)

    @staticmethod
    def _marker(ns, marker_id, kind):
        """A Marker in the odom frame, action ADD, identity orientation."""
        m = Marker()
        m.header.frame_id = 'odom'
        m.ns, m.id, m.type, m.action = ns, int(marker_id), kind, Marker.ADD
        m.pose.orientation.w = 1.0
        return m

    def _add_marker(self, learned, info):
        m = self._marker('uhlm_clusters', info.cluster, Marker.SPHERE)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(learned.key, 1_000_000_000)
        m.pose.position.x, m.pose.position.y = learned.pose[0], learned.pose[1]
        m.scale.x = m.scale.y = m.scale.z = 0.3
        # The paper's yellow points; punished clusters in red.
        m.color.r, m.color.g, m.color.b, m.color.a = ((1.0, 0.9, 0.0, 1.0)
                                                      if info.cluster_award >= 0
                                                      else (1.0, 0.2, 0.2, 1.0))
        self.markers.markers.append(m)
        self.marker_pub.publish(self.markers)

    def _publish_memory(self):
        """The map memory (``map.memory``), when it holds points: one POINTS marker (namespace
        ``uhlm_map_memory``, id 0) in uhlm/cluster_markers, replaced at every episode end."""
        points = self.agent.memory_points()
        if points is None or not len(points):
            return
        m = self._marker(MEMORY_NS, 0, Marker.POINTS)
        m.header.stamp = self.get_clock().now().to_msg()
        m.scale.x = m.scale.y = 0.08
        m.color.r, m.color.g, m.color.b, m.color.a = 0.3, 0.5, 1.0, 1.0
        m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in points]
        self.markers.markers = [k for k in self.markers.markers if k.ns != MEMORY_NS] + [m]
        self.marker_pub.publish(self.markers)

    def _publish_diagnostics(self):
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.stale else DiagnosticStatus.OK,
            # the fully qualified node name, so the robots of namespaced graphs on one domain
            # are told apart (/robot1/controller_node: rnn_rl), as diagnostic aggregators expect
            name='%s: %s' % (self.get_fully_qualified_name(), self.learner.name),
            hardware_id='uhlm_ros',
            message='inputs stale: robot stopped' if self.stale else 'running',
            values=_kv(learner=self.learner.name, clusters=self.learner.n_clusters,
                       vigilance='%.6g' % self.learner.vigilance_, mode=self.last_mode,
                       last_award=self.last_award, steps=self.steps,
                       learned_steps=self.learned_steps, award_timeouts=self.award_timeouts))
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [status]
        self.diag_pub.publish(msg)

    # -- state ---------------------------------------------------------------------------------
    def save_model(self):
        """Save the run's learned state (the learner's, with the map memory beside it)
        atomically to model_file; return (ok, message)."""
        path = self.values['model_file']
        if not path:
            return False, 'model_file is empty: nothing saved'
        if not self.learner.learns and not self.agent.config.map.memory:
            return False, 'learner %s learns nothing and map.memory is off: nothing saved' \
                % self.learner.name
        try:
            self.learner.save(path, memory_arrays(self.agent.memory))
        except (OSError, ValueError) as exc:
            self.get_logger().error('saving %s failed: %s' % (path, exc))
            return False, str(exc)
        return True, 'saved %d clusters to %s' % (self.learner.n_clusters, path)

    def _on_save(self, request, response):
        response.success, response.message = self.save_model()
        return response


def _failed_response(request, response):
    response.success, response.message = False, 'internal error (logged)'
    return response


def _save_at_shutdown(node):
    ok, message = node.save_model()
    if ok:
        print('[controller_node] ' + message, flush=True)


def main(args=None):
    """Entry point of `ros2 run uhlm_ros controller_node`."""
    run_node(ControllerNode, 'controller_node', args, before_destroy=_save_at_shutdown,
             parameters=help_rows(RUNTIME_PARAMS + learner_params()), doc=__doc__)


if __name__ == '__main__':
    main()
