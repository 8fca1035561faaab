"""sim_node: the pymunk world (sim_node.world) as a ROS 2 node. Thin adapter; topics, services
and parameters are documented in msg_docs/sim_node.md.

Lockstep mode (default): after publishing the observation (scan + odom + clock) of step k the
node waits for the first /cmd_vel received after that publication, applies it for one control
period, publishes step k + 1, and so on; without a command within lockstep_timeout wall seconds
it holds the robot still for one period and warns. Realtime mode: a steady wall timer steps every
control_period / real_time_factor seconds with the latest command, or zero once that command is
older than cmd_timeout sim seconds.
"""
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from std_srvs.srv import SetBool, Trigger

from sim_node.params import MODES, SIM_PARAMS, WORLD_KEYS
from sim_node.qos import CMD_VEL, EPISODE_EVENTS, GOAL_INPUT, LATCHED_1, quiet, RELIABLE_10
from sim_node.records import EpisodeEvent, STATUS_NAME
from sim_node.run import declare, guarded, one_line, run_node
from sim_node.tf_wire import tf_publisher
from sim_node.world import load_world, World, WorldError

ODOM_FRAME = 'odom'
BASE_FRAME = 'base_link'
WARN_THROTTLE = 5.0  # wall s between repeated warnings of one kind


# The table (default, description, range) lives in sim_node.params, shared with the Gymnasium
# environment and the headless runner.
PARAMETERS = {p.name: p for p in SIM_PARAMS}
WORLD_PARAMS = ('world', 'seed') + WORLD_KEYS


def yaw_to_quaternion(yaw):
    """(x, y, z, w) of a rotation by yaw about +z (REP 103)."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def stamp_from_ns(ns):
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def build_world(values):
    """A World from a dict of node parameter values (raises WorldError / ValueError)."""
    if values['mode'] not in MODES:
        raise ValueError('mode must be lockstep or realtime, got %r' % values['mode'])
    spec = load_world(values['world'])
    return World(spec, seed=values['seed'], **{k: values[k] for k in WORLD_KEYS})


class SimNode(Node):
    """Publishes scan odom /clock current_goal episode collision; takes cmd_vel, goal_pose.

    Event-driven: no timer polls. The lockstep loop advances on each cmd_vel; one steady-clock
    timer, re-armed at each publication, holds the robot still after lockstep_timeout; the
    start-up waits for matched-endpoint events (a scan reader and a cmd_vel writer) or the
    timeout; un-pausing and parameter changes wake a guard condition.
    """

    def __init__(self, **kwargs):
        super().__init__('sim_node', **kwargs)
        for p in SIM_PARAMS:
            declare(self, p.name, p.default, p.descriptor())
        values = self._values()
        self._world = build_world(values)  # an invalid start-up value raises here

        pub = self.create_publisher
        self._scan_pub = pub(LaserScan, 'scan', RELIABLE_10,
                             event_callbacks=quiet(matched=lambda info: self._wake()))
        self._odom_pub = pub(Odometry, 'odom', RELIABLE_10,
                             event_callbacks=quiet(matched=lambda info: self._wake()))
        self._clock_pub = pub(ClockMsg, '/clock', RELIABLE_10, event_callbacks=quiet())
        self._goal_pub = pub(PoseStamped, 'current_goal', LATCHED_1, event_callbacks=quiet())
        self._episode_pub = pub(DiagnosticArray, 'episode', EPISODE_EVENTS,
                                event_callbacks=quiet())
        self._collision_pub = pub(PointStamped, 'collision', RELIABLE_10,
                                  event_callbacks=quiet())
        self._tf = tf_publisher(self, event_callbacks=quiet())    # None without tf2_msgs
        # Every callback is guarded (sim_node.run.guarded): an unexpected exception is logged
        # (throttled) and answered by _safe_hold, services answer success false; the node goes
        # on.
        hold = self._safe_hold
        self._cmd_sub = self.create_subscription(
            Twist, 'cmd_vel', guarded(self, self._on_cmd_vel, 'cmd_vel', hold), CMD_VEL,
            event_callbacks=SubscriptionEventCallbacks(
                matched=lambda info: self._wake()))
        self.create_subscription(PoseStamped, 'goal_pose',
                                 guarded(self, self._on_goal_pose, 'goal_pose'), GOAL_INPUT)
        for srv_type, name, callback in ((Trigger, 'reset', self._on_reset),
                                         (Trigger, 'next_episode', self._on_next_episode),
                                         (SetBool, 'set_paused', self._on_set_paused)):
            self.create_service(srv_type, '~/' + name, guarded(self, callback, name, hold,
                                                               default=_failed_response))
        self._door_services = {}    # door name -> its ~/doors/<name>/set_open service
        self._sync_door_services()
        self._validated = None      # (values, World) of the last world change validated
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(guarded(self, self._apply_parameters,
                                                      'applying parameters', hold))

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._time_offset_ns = 0
        self._last_obs_ns = None
        self._cmd = None            # lockstep: first command since the last publication
        self._cmd_ns = None         # realtime: sim time the latest command arrived
        self._awaiting = False      # lockstep: an observation waits for its command
        self._terminal = False      # the last observation ended an episode
        self._running = False       # an episode is in progress (started, not ended)
        self._episodes_ended = 0
        self._finished_at = None
        self._resume_pending = False
        self._world_dirty = False   # world parameters changed: rebuild once, on the next wake
        self._startup = True
        self._startup_wall = self._wall()
        self._stale_warned = False
        # Everything that is not a command arriving wakes this (matches, un-pause, parameters):
        # a one-shot timer, re-armed by _wake() (any executor supports timers).
        self._kick = self.create_timer(1e-3, guarded(self, self._on_kick_timer, 'wake-up', hold),
                                       clock=Clock(clock_type=ClockType.STEADY_TIME),
                                       autostart=False)
        self._hold_timer = None     # lockstep_timeout: armed at each publication
        self._resend_timer = None   # lockstep_resend: armed at each publication
        self._last_msgs = None      # the last observation's (scan, odom, clock) messages
        self.resends = 0            # observations published again (lockstep_resend)
        self._rt_timer = None
        self._configure_timers()
        self._publish_goal()        # latched: the goal is known before the first episode
        self._wake()        # realtime mode, or the loop already connected: begin

    # ------------------------------------------------------------------ helpers
    def _values(self):
        return {name: self.get_parameter(name).value for name in PARAMETERS}

    def _p(self, name):
        return self.get_parameter(name).value

    def _wall(self):
        return self._steady.now().nanoseconds * 1e-9

    def _now_ns(self):
        return self._time_offset_ns + int(round(self._world.time * 1e9))

    @property
    def world(self):
        """The World being simulated (read-only use, e.g. by tests)."""
        return self._world

    def _configure_timers(self):
        for timer in (self._rt_timer, self._hold_timer, self._resend_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._rt_timer = self._resend_timer = None
        if self._p('lockstep_resend') > 0.0:
            self._resend_timer = self.create_timer(
                self._p('lockstep_resend'),
                guarded(self, self._on_resend, 'observation resend'), clock=self._steady,
                autostart=False)
        self._hold_timer = self.create_timer(
            self._p('lockstep_timeout'),
            guarded(self, self._on_hold_timeout, 'lockstep timeout', self._safe_hold),
            clock=self._steady, autostart=False)
        if self._startup:
            self._hold_timer.reset()    # the start-up gives up waiting after lockstep_timeout
        if self._p('mode') == 'realtime':
            period = self._p('control_period') / self._p('real_time_factor')
            self._rt_timer = self.create_timer(
                period, guarded(self, self._on_realtime_tick, 'realtime step'),
                clock=self._steady)

    # ------------------------------------------------------------------ publishing
    def _publish_obs(self):
        """Scan, odom and clock of the current state, all with the same sim-time stamp."""
        world = self._world
        ns = self._now_ns()
        stamp = stamp_from_ns(ns)
        x, y, yaw = world.pose
        ranges = world.scan()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)) \
                or np.isnan(ranges).any():
            self.get_logger().error('non-finite state %r; observation not published'
                                    % ((x, y, yaw),))
            return
        scan = LaserScan()
        scan.header.stamp = stamp
        scan.header.frame_id = BASE_FRAME
        scan.angle_min = world.angle_min
        scan.angle_max = world.angle_max
        scan.angle_increment = world.angle_increment
        scan.time_increment = 0.0
        scan.scan_time = world.control_period
        scan.range_min = world.range_min
        scan.range_max = world.range_max
        scan.ranges = ranges.astype(np.float32).tolist()
        self._scan_pub.publish(scan)
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = ODOM_FRAME
        odom.child_frame_id = BASE_FRAME
        odom.pose.pose.position.x = x
        odom.pose.pose.position.y = y
        q = odom.pose.pose.orientation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(yaw)
        v, w = world.velocity
        odom.twist.twist.linear.x = v
        odom.twist.twist.angular.z = w
        self._odom_pub.publish(odom)
        if self._tf is not None:        # once per observation (not again on a resend)
            self._tf(odom)
        # /clock last: the controller and the critic act on scan + odom, the clock can wait.
        clock = ClockMsg(clock=stamp)
        self._clock_pub.publish(clock)
        self._last_msgs = (scan, odom, clock)
        self._last_obs_ns = ns
        self._cmd = None
        self._awaiting = self._p('mode') == 'lockstep'
        if self._awaiting and not self._p('paused'):
            self._hold_timer.reset()
            if self._resend_timer is not None:
                self._resend_timer.reset()

    def _on_resend(self):
        """lockstep_resend passed and the observation still has no command: publish it again,
        unchanged (a reader that matched after it was sent, or lost it, gets it now; the
        controller and the critic drop an observation they have had). Repeats every
        lockstep_resend until the command comes or lockstep_timeout holds the robot still."""
        if (self._p('mode') != 'lockstep' or not self._awaiting or self._cmd is not None
                or self._p('paused') or self._startup or self._last_msgs is None):
            self._resend_timer.cancel()
            return
        scan, odom, clock = self._last_msgs
        self._scan_pub.publish(scan)
        self._odom_pub.publish(odom)
        self._clock_pub.publish(clock)
        self.resends += 1
        self.get_logger().info('no cmd_vel within lockstep_resend %.3g s: observation '
                               'published again (%d so far)'
                               % (self._p('lockstep_resend'), self.resends),
                               throttle_duration_sec=WARN_THROTTLE)

    def _publish_goal(self):
        msg = PoseStamped()
        msg.header.stamp = stamp_from_ns(self._now_ns())
        msg.header.frame_id = ODOM_FRAME
        msg.pose.position.x, msg.pose.position.y = self._world.goal
        msg.pose.orientation.w = 1.0
        self._goal_pub.publish(msg)

    def _sync_door_services(self):
        """One ~/doors/<name>/set_open service per door of the current world: a rebuilt world
        may bring other doors."""
        doors = self._world.doors
        for name in [n for n in self._door_services if n not in doors]:
            self.destroy_service(self._door_services.pop(name))
        for name in doors:
            if name not in self._door_services:
                what = 'doors/%s/set_open' % name
                self._door_services[name] = self.create_service(
                    SetBool, '~/' + what,
                    guarded(self, lambda request, response, name=name:
                            self._on_set_door(name, request, response),
                            what, self._safe_hold, default=_failed_response))

    def _publish_event(self, event, ns):
        world = self._world
        x, y, yaw = world.pose
        record = EpisodeEvent(
            key=ns, event=event, episode=world.episode, steps=world.steps, sim_time=ns * 1e-9,
            collisions=world.collisions, path_length=float(world.path_length), x=x, y=y,
            yaw=yaw, world=world.spec.name, episodes_ended=self._episodes_ended)
        status = DiagnosticStatus()
        status.name = STATUS_NAME
        status.hardware_id = 'sim_node'
        status.message = event
        status.level = (DiagnosticStatus.OK if event in ('start', 'goal', 'finished')
                        else DiagnosticStatus.WARN)
        status.values = [KeyValue(key=k, value=v) for k, v in record.values()]
        if event == 'start':    # the doors of the episode (EpisodeEvent ignores extra keys)
            status.values += [KeyValue(key='door.' + name, value='open' if is_open else 'closed')
                              for name, is_open in world.doors.items()]
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(ns)
        msg.status = [status]
        self._episode_pub.publish(msg)

    # ------------------------------------------------------------------ episode flow
    def _start_episode(self):
        """Reset the world to the next episode; publish goal, 'start' and the first obs."""
        self._world.reset()
        if self._last_obs_ns is not None:
            # Leave a gap of (at least) one extra control period between the last observation
            # of an episode and the first of the next: two observations more than one period
            # apart are not one step, so the critic and the controller can tell an episode
            # boundary from the stamps alone (an /episode event may arrive after them).
            period_ns = int(round(self._world.control_period * 1e9))
            behind = self._last_obs_ns + 2 * period_ns - self._now_ns()
            if behind > 0:
                self._time_offset_ns += behind
        self._terminal = False
        self._running = True
        self._publish_goal()
        self._publish_event('start', self._now_ns())
        self._publish_obs()

    def _end_running(self, event):
        """End the running episode early (aborted); no-op if none is running."""
        if self._running:
            self._running = False
            self._episodes_ended += 1
            self._publish_event(event, self._last_obs_ns if self._last_obs_ns is not None
                                else self._now_ns())

    def _next_or_finish(self):
        limit = self._p('max_episodes')
        if limit > 0 and self._episodes_ended >= limit \
                and self._finished_at != self._episodes_ended:
            self._finished_at = self._episodes_ended
            self._publish_event('finished', self._last_obs_ns)
            self._resume_pending = True
            self._awaiting = False
            self.set_parameters([Parameter('paused', Parameter.Type.BOOL, True)])
            self.get_logger().info('%d episodes done: finished, paused' % self._episodes_ended)
            return
        self._start_episode()

    def _step(self, linear, angular):
        """Apply one command for one control period and publish what happened."""
        if self._terminal:          # the command answered a terminal observation: discard it
            self._terminal = False
            self._next_or_finish()
            return
        result = self._world.step(linear, angular)
        if result.clamped:
            self.get_logger().warn('cmd_vel (%g, %g) beyond limits (%g m/s, %g rad/s): clamped'
                                   % (linear, angular, self._world.max_linear,
                                      self._world.max_angular),
                                   throttle_duration_sec=WARN_THROTTLE)
        ns = self._now_ns()
        if result.collided and result.contact is not None:
            msg = PointStamped()
            msg.header.stamp = stamp_from_ns(ns)
            msg.header.frame_id = ODOM_FRAME
            msg.point.x, msg.point.y = result.contact
            self._collision_pub.publish(msg)
        if result.done:
            self._running = False
            self._terminal = True
            self._episodes_ended += 1
            self._publish_event(result.outcome, ns)
        self._publish_obs()

    def _begin(self):
        self._startup = False
        self._start_episode()

    # ------------------------------------------------------------------ callbacks
    def _on_goal_pose(self, msg):
        """A new goal from a user mid-run: episodes end there from now on (our own echo of the
        current goal is ignored). It is republished, so the latched sample is the new goal."""
        x, y = float(msg.pose.position.x), float(msg.pose.position.y)
        gx, gy = self._world.goal
        if abs(x - gx) < 1e-9 and abs(y - gy) < 1e-9:
            return
        try:
            self._world.set_goal(x, y)
        except ValueError as exc:
            self.get_logger().warn('ignoring /goal_pose: %s' % exc, throttle_duration_sec=5.0)
            self._publish_goal()      # keep the latched sample on the goal in force
            return
        self.get_logger().info('new goal (%.3f, %.3f)' % (x, y))
        self._publish_goal()

    def _on_cmd_vel(self, msg):
        v, w = float(msg.linear.x), float(msg.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().warn('cmd_vel with NaN/inf (%r, %r): treated as zero' % (v, w),
                                   throttle_duration_sec=WARN_THROTTLE)
            v = w = 0.0
        if self._p('mode') == 'lockstep':
            if self._awaiting and self._cmd is None:
                self._cmd = (v, w)
                if not self._p('paused'):
                    self._awaiting = False
                    self._hold_timer.cancel()
                    self._step(v, w)
        else:
            self._cmd = (v, w)
            self._cmd_ns = self._now_ns()
            self._stale_warned = False

    def _connected(self):
        """The start-up gate: scan and odom each have startup_readers matched readers (a graph
        sets 2: a reader that matches late would miss the first observations and break the
        pairing of its run) and cmd_vel a matched writer."""
        n = self._p('startup_readers')
        return (self._scan_pub.get_subscription_count() >= n
                and self._odom_pub.get_subscription_count() >= n
                and self._cmd_sub.get_publisher_count() > 0)

    def _wake(self):
        self._kick.reset()

    def _on_kick_timer(self):
        self._kick.cancel()
        self._on_kick()

    def _safe_hold(self):
        """The safe action after an unexpected error in a callback: in lockstep, wait for the
        next command again, so lockstep_timeout holds the robot still and the loop never stalls
        (a step that raised half-way published nothing to answer)."""
        if self._startup or self._p('paused') or self._p('mode') != 'lockstep':
            return
        self._cmd = None
        self._awaiting = True
        self._hold_timer.reset()

    def _on_kick(self):
        """Woken by a matched endpoint, an un-pause or a parameter change."""
        if self._world_dirty:
            self._world_dirty = False
            values = self._values()
            validated, self._validated = self._validated, None
            if validated is not None and validated[0] == values:
                world = validated[1]    # the World validated: the file is not read again
            else:
                try:
                    world = build_world(values)
                except (WorldError, ValueError) as exc:     # validated before: not expected
                    self.get_logger().error('world not rebuilt: %s' % exc)
                    return
            self.get_logger().info('world parameters changed: restarting %s at episode 0'
                                   % world.spec.name)
            self._restart(world)
            return
        if self._p('paused'):
            return
        if self._startup:
            if self._p('mode') != 'lockstep' or self._connected() or \
                    self._wall() - self._startup_wall >= self._p('lockstep_timeout'):
                self._hold_timer.cancel()
                self._begin()
            elif self._hold_timer.is_canceled():
                self._hold_timer.reset()   # keep a deadline on the wait
            return
        if self._resume_pending:
            self._resume_pending = False
            self._start_episode()
            return
        if self._p('mode') == 'lockstep' and self._awaiting:
            if self._cmd is not None:   # arrived while paused
                self._awaiting = False
                self._hold_timer.cancel()
                self._step(*self._cmd)
            else:
                self._hold_timer.reset()   # the lockstep timeout restarts at the un-pause

    def _on_hold_timeout(self):
        """No command within lockstep_timeout (or the start-up waited that long)."""
        self._hold_timer.cancel()
        if self._p('paused'):
            return
        if self._startup:
            self._begin()
            return
        if self._p('mode') != 'lockstep' or not self._awaiting:
            return
        self.get_logger().warn('no cmd_vel within lockstep_timeout %.3g s: holding still'
                               % self._p('lockstep_timeout'),
                               throttle_duration_sec=WARN_THROTTLE)
        self._awaiting = False
        self._step(0.0, 0.0)

    def _on_realtime_tick(self):
        if self._p('paused') or self._startup or self._resume_pending:
            return
        v, w = 0.0, 0.0
        if self._cmd is not None:
            age = (self._now_ns() - self._cmd_ns) * 1e-9
            if age <= self._p('cmd_timeout'):
                v, w = self._cmd
            elif not self._stale_warned:
                self._stale_warned = True
                self.get_logger().info('cmd_vel older than cmd_timeout: stopping the robot')
        self._step(v, w)

    def _on_reset(self, request, response):
        self._restart(self._world)
        response.success = True
        response.message = 'restarted at episode 0 (seed %d)' % self._world.seed
        return response

    def _restart(self, world):
        """End the running episode as aborted and start episode 0 of `world` afresh."""
        self._end_running('aborted')
        if world is self._world:
            world.restart()
        else:
            last = self._last_obs_ns if self._last_obs_ns is not None else -1
            self._time_offset_ns = max(0, last + int(round(world.control_period * 1e9)))
            self._world = world
            self._sync_door_services()
        self._episodes_ended = 0
        self._finished_at = None
        self._resume_pending = False
        self._terminal = False
        self._cmd = None
        if self._startup:
            self._startup = False
        self._start_episode()

    def _on_next_episode(self, request, response):
        if self._startup:
            self._begin()
        else:
            self._end_running('aborted')
            self._terminal = False
            self._resume_pending = False
            self._next_or_finish()
        response.success = True
        response.message = 'episode %d' % self._world.episode
        return response

    def _on_set_paused(self, request, response):
        result = self.set_parameters([Parameter('paused', Parameter.Type.BOOL,
                                                bool(request.data))])[0]
        response.success = result.successful
        response.message = 'paused' if request.data else 'running'
        return response

    def _on_set_door(self, name, request, response):
        """Open (data true) or close a door now; it stays so until ~/reset or a world change."""
        world = self._world
        state = 'open' if request.data else 'closed'
        if name not in world.doors:         # the world changed under the call
            response.success = False
            response.message = 'no door %s in world %s' % (name, world.spec.name)
            return response
        try:
            world.set_door(name, bool(request.data))
        except ValueError as exc:
            response.success = False
            response.message = str(exc)
            self.get_logger().warn(str(exc), throttle_duration_sec=1.0)
            return response
        self.get_logger().info('door %s %s (episode %d)' % (name, state, world.episode))
        response.success = True
        response.message = 'door %s %s' % (name, state)
        return response

    def _validate_parameters(self, params):
        changes = {p.name: p.value for p in params}
        if 'mode' in changes and changes['mode'] not in MODES:
            return SetParametersResult(successful=False,
                                       reason='mode must be lockstep or realtime, got %r'
                                       % (changes['mode'],))
        if any(name in WORLD_PARAMS for name in changes):
            values = self._values()
            values.update(changes)
            try:
                world = build_world(values)
            except (WorldError, ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            except Exception as exc:    # noqa: B902 - never let a set_parameters kill the sim
                return SetParametersResult(successful=False,
                                           reason='refused: %s' % one_line(exc))
            # Kept for the rebuild (_on_kick): a file that changes between the check and the
            # rebuild cannot swap in an unchecked world.
            self._validated = (values, world)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        """Applied after a set: world parameters only mark the world for a rebuild, done once
        on the next wake, so `ros2 param load` (one set per parameter) restarts it once."""
        names = {p.name for p in params}
        if names & set(WORLD_PARAMS):
            self._world_dirty = True
        if names & {'mode', 'control_period', 'real_time_factor', 'lockstep_timeout',
                    'lockstep_resend'}:
            self._configure_timers()
            if 'mode' in names:
                self._awaiting = self._p('mode') == 'lockstep' and not self._terminal \
                    and self._last_obs_ns is not None
                self._cmd = None
        if 'paused' in names and self._p('paused'):
            self._hold_timer.cancel()
        self._wake()


def _failed_response(request, response):
    response.success, response.message = False, 'internal error (logged)'
    return response


def parameter_rows():
    """(name, default, description) of every parameter, for --help."""
    return [(p.name, p.default, p.description) for p in SIM_PARAMS]


def main(args=None):
    """Entry point of `ros2 run uhlm_ros sim_node`."""
    run_node(SimNode, 'sim_node', args, parameters=parameter_rows(), doc=__doc__)


if __name__ == '__main__':
    main()
