"""sim_node: the pymunk world (sim_node.world) as a ROS 2 node. Thin adapter; topics, services
and parameters are documented in msg_docs/sim_node.md.

Lockstep mode (default): after publishing the observation (scan + odom + clock) of step k the
node waits for the first /cmd_vel received after that publication, applies it for one control
period, publishes step k + 1, and so on; without a command within lockstep_timeout wall seconds
it holds the robot still for one period and warns. Realtime mode: a steady wall timer steps every
control_period / real_time_factor seconds with the latest command, or zero once that command is
older than cmd_timeout sim seconds.

Several robots: a world with a `robots:` list gets one set of topics per robot, prefixed with
its name (`robot1/scan`, `robot1/odom`, `robot1/cmd_vel`, ...; frames `robot1/odom` and
`robot1/base_link`, REP 105 with the name as the frame prefix); a one-robot world keeps the
unprefixed names. Lockstep waits for a command from every robot that was sent an observation,
then steps them all together. A robot that ends the episode gets its terminal observation, and
no more until every robot has ended it; then the next episode starts for all.
"""
import array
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


def robot_prefix(name):
    """The topic and frame prefix of robot ``name``: '' for the one robot of a one-robot world."""
    return name + '/' if name else ''


# The table (default, description, range) lives in sim_node.params, shared with the Gymnasium
# environment and the headless runner.
PARAMETERS = {p.name: p for p in SIM_PARAMS}
WORLD_PARAMS = ('world', 'seed', 'robots') + WORLD_KEYS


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
    if values['robots']:
        spec = spec.first_robots(values['robots'])
    return World(spec, seed=values['seed'], **{k: values[k] for k in WORLD_KEYS})


class _Port:
    """One robot's side of the node: its Robot, topics, frames and lockstep state."""

    def __init__(self, robot):
        self.robot = robot
        self.name = robot.name
        self.prefix = robot_prefix(robot.name)
        self.odom_frame = self.prefix + ODOM_FRAME
        self.base_frame = self.prefix + BASE_FRAME
        self.cmd = None             # lockstep: first command since the last publication
        self.cmd_ns = None          # realtime: sim time the latest command arrived
        self.awaiting = False       # lockstep: its observation waits for its command
        self.terminal = False       # its last observation ended its episode
        self.parked = False         # it answered its terminal observation: waits for the rest
        self.running = False        # its episode is in progress (started, not ended)
        self.last_msgs = None       # its last observation's (scan, odom) messages
        self.entities = []          # publishers and subscriptions, destroyed with the port

    def label(self):
        return ' of %s' % self.name if self.name else ''


class SimNode(Node):
    """Publishes scan odom /clock current_goal episode collision; takes cmd_vel, goal_pose (per
    robot, prefixed with its name in a world of several).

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

        self._clock_pub = self.create_publisher(ClockMsg, '/clock', RELIABLE_10,
                                                event_callbacks=quiet())
        # One tf for every robot (frames prefixed with the robot's name); None without tf2_msgs.
        self._tf = tf_publisher(self, event_callbacks=quiet())
        self._ports = []
        self._sync_ports()
        for srv_type, name, callback in ((Trigger, 'reset', self._on_reset),
                                         (Trigger, 'next_episode', self._on_next_episode),
                                         (SetBool, 'set_paused', self._on_set_paused)):
            self.create_service(srv_type, '~/' + name, guarded(self, callback, name,
                                                               self._safe_hold,
                                                               default=_failed_response))
        self._door_services = {}    # door name -> its ~/doors/<name>/set_open service
        self._sync_door_services()
        self._validated = None      # (values, World) of the last world change validated
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(guarded(self, self._apply_parameters,
                                                      'applying parameters', self._safe_hold))

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._time_offset_ns = 0
        self._last_obs_ns = None
        self._last_clock = None     # the last observation's /clock message
        self._episodes_ended = 0
        self._finished_at = None
        self._resume_pending = False
        self._world_dirty = False   # world parameters changed: rebuild once, on the next wake
        self._startup = True
        self._startup_wall = self._wall()
        self._stale_warned = False
        hold = self._safe_hold
        # Everything that is not a command arriving wakes this (matches, un-pause, parameters):
        # a one-shot timer, re-armed by _wake() (any executor supports timers).
        self._kick = self.create_timer(1e-3, guarded(self, self._on_kick_timer, 'wake-up', hold),
                                       clock=Clock(clock_type=ClockType.STEADY_TIME),
                                       autostart=False)
        self._hold_timer = None     # lockstep_timeout: armed at each publication
        self._resend_timer = None   # lockstep_resend: armed at each publication
        self.resends = 0            # observations published again (lockstep_resend)
        self._rt_timer = None
        self._configure_timers()
        for port in self._ports:
            self._publish_goal(port)    # latched: the goal is known before the first episode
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

    @property
    def ports(self):
        """Each robot's topics and state, in the world's order (read-only use, by tests)."""
        return tuple(self._ports)

    def _sync_ports(self):
        """One _Port per robot of the current world: a robot of the same name keeps its topics
        (and its readers' matches); the others' are created or destroyed."""
        robots = {robot.name: robot for robot in self._world.robots}
        kept = []
        for port in self._ports:
            if port.name in robots:
                kept.append(port)
            else:
                for entity in port.entities:
                    if hasattr(entity, 'publish'):
                        self.destroy_publisher(entity)
                    else:
                        self.destroy_subscription(entity)
        by_name = {port.name: port for port in kept}
        self._ports = []
        for robot in self._world.robots:
            port = by_name.get(robot.name)
            if port is None:
                port = self._open_port(robot)
            port.robot = robot
            self._ports.append(port)

    def _open_port(self, robot):
        port = _Port(robot)
        pre = port.prefix
        pub = self.create_publisher
        port.scan_pub = pub(LaserScan, pre + 'scan', RELIABLE_10,
                            event_callbacks=quiet(matched=lambda info: self._wake()))
        port.odom_pub = pub(Odometry, pre + 'odom', RELIABLE_10,
                            event_callbacks=quiet(matched=lambda info: self._wake()))
        port.goal_pub = pub(PoseStamped, pre + 'current_goal', LATCHED_1,
                            event_callbacks=quiet())
        port.episode_pub = pub(DiagnosticArray, pre + 'episode', EPISODE_EVENTS,
                               event_callbacks=quiet())
        port.collision_pub = pub(PointStamped, pre + 'collision', RELIABLE_10,
                                 event_callbacks=quiet())
        # Every callback is guarded (sim_node.run.guarded): an unexpected exception is logged
        # (throttled) and answered by _safe_hold; the node goes on.
        port.cmd_sub = self.create_subscription(
            Twist, pre + 'cmd_vel',
            guarded(self, lambda msg: self._on_cmd_vel(port, msg), pre + 'cmd_vel',
                    self._safe_hold),
            CMD_VEL, event_callbacks=SubscriptionEventCallbacks(
                matched=lambda info: self._wake()))
        goal_sub = self.create_subscription(
            PoseStamped, pre + 'goal_pose',
            guarded(self, lambda msg: self._on_goal_pose(port, msg), pre + 'goal_pose'),
            GOAL_INPUT)
        port.entities = [port.scan_pub, port.odom_pub, port.goal_pub, port.episode_pub,
                         port.collision_pub, port.cmd_sub, goal_sub]
        return port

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

    def _waiting(self):
        """Lockstep: the ports whose observation still waits for its command."""
        return [port for port in self._ports if port.awaiting and port.cmd is None]

    def _answered(self):
        """Lockstep: an observation is out and every robot sent it has answered."""
        return any(port.awaiting for port in self._ports) and not self._waiting()

    # ------------------------------------------------------------------ publishing
    def _publish_obs(self):
        """Scan and odom of every robot still in the episode, then one clock, all with the same
        sim-time stamp."""
        world = self._world
        ns = self._now_ns()
        stamp = stamp_from_ns(ns)
        lockstep = self._p('mode') == 'lockstep'
        for port in self._ports:
            port.cmd = None
            port.awaiting = False
            if port.parked:
                continue
            robot = port.robot
            x, y, yaw = robot.pose
            ranges = robot.scan()
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)) \
                    or np.isnan(ranges).any():
                self.get_logger().error('non-finite state %r%s; observation not published'
                                        % ((x, y, yaw), port.label()))
                continue
            scan = LaserScan()
            scan.header.stamp = stamp
            scan.header.frame_id = port.base_frame
            scan.angle_min = world.angle_min
            scan.angle_max = world.angle_max
            scan.angle_increment = world.angle_increment
            scan.time_increment = 0.0
            scan.scan_time = world.control_period
            scan.range_min = world.range_min
            scan.range_max = world.range_max
            # float32 bytes straight into the message's array('f'): the same values as a list
            # of floats, without the setter's per-element checks (about 25 against 4 us)
            scan.ranges = array.array('f', ranges.astype(np.float32).tobytes())
            port.scan_pub.publish(scan)
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = port.odom_frame
            odom.child_frame_id = port.base_frame
            odom.pose.pose.position.x = x
            odom.pose.pose.position.y = y
            q = odom.pose.pose.orientation
            q.x, q.y, q.z, q.w = yaw_to_quaternion(yaw)
            v, w = robot.velocity
            odom.twist.twist.linear.x = v
            odom.twist.twist.angular.z = w
            port.odom_pub.publish(odom)
            if self._tf is not None:        # once per observation (not again on a resend)
                self._tf(odom)
            port.last_msgs = (scan, odom)
            port.awaiting = lockstep
        # /clock last: the controller and the critic act on scan + odom, the clock can wait.
        clock = ClockMsg(clock=stamp)
        self._clock_pub.publish(clock)
        self._last_clock = clock
        self._last_obs_ns = ns
        if lockstep and not self._p('paused') and self._waiting():
            self._hold_timer.reset()
            if self._resend_timer is not None:
                self._resend_timer.reset()

    def _on_resend(self):
        """lockstep_resend passed and an observation still has no command: publish it again,
        unchanged (a reader that matched after it was sent, or lost it, gets it now; the
        controller and the critic drop an observation they have had). Repeats every
        lockstep_resend until the command comes or lockstep_timeout holds the robot still."""
        waiting = self._waiting()
        if (self._p('mode') != 'lockstep' or not waiting or self._p('paused')
                or self._startup):
            self._resend_timer.cancel()
            return
        for port in waiting:
            if port.last_msgs is not None:
                scan, odom = port.last_msgs
                port.scan_pub.publish(scan)
                port.odom_pub.publish(odom)
        if self._last_clock is not None:
            self._clock_pub.publish(self._last_clock)
        self.resends += 1
        self.get_logger().info('no cmd_vel within lockstep_resend %.3g s%s: observation '
                               'published again (%d so far)'
                               % (self._p('lockstep_resend'), _of(waiting), self.resends),
                               throttle_duration_sec=WARN_THROTTLE)

    def _publish_goal(self, port):
        msg = PoseStamped()
        msg.header.stamp = stamp_from_ns(self._now_ns())
        msg.header.frame_id = port.odom_frame
        msg.pose.position.x, msg.pose.position.y = port.robot.goal
        msg.pose.orientation.w = 1.0
        port.goal_pub.publish(msg)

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

    def _publish_event(self, port, event, ns):
        world, robot = self._world, port.robot
        x, y, yaw = robot.pose
        record = EpisodeEvent(
            key=ns, event=event, episode=world.episode, steps=robot.steps, sim_time=ns * 1e-9,
            collisions=robot.collisions, path_length=float(robot.path_length), x=x, y=y,
            yaw=yaw, world=world.spec.name, episodes_ended=self._episodes_ended)
        status = DiagnosticStatus()
        status.name = STATUS_NAME
        status.hardware_id = 'sim_node'
        status.message = event
        status.level = (DiagnosticStatus.OK if event in ('start', 'goal', 'finished')
                        else DiagnosticStatus.WARN)
        status.values = [KeyValue(key=k, value=v) for k, v in record.values()]
        if port.name:           # EpisodeEvent ignores extra keys
            status.values.append(KeyValue(key='robot', value=port.name))
        if event == 'start':    # the doors of the episode
            status.values += [KeyValue(key='door.' + name, value='open' if is_open else 'closed')
                              for name, is_open in world.doors.items()]
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(ns)
        msg.status = [status]
        port.episode_pub.publish(msg)

    # ------------------------------------------------------------------ episode flow
    def _start_episode(self):
        """Reset the world to the next episode; publish goals, 'start' and the first obs."""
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
        ns = self._now_ns()
        for port in self._ports:
            port.terminal = port.parked = False
            port.running = True
            self._publish_goal(port)
            self._publish_event(port, 'start', ns)
        self._publish_obs()

    def _end_running(self, event):
        """End the running episode early (aborted) for every robot still in it; no-op if no
        episode is running."""
        running = [port for port in self._ports if port.running]
        if not running:
            return
        self._episodes_ended += 1
        ns = self._last_obs_ns if self._last_obs_ns is not None else self._now_ns()
        for port in running:
            port.running = False
            self._publish_event(port, event, ns)

    def _next_or_finish(self):
        limit = self._p('max_episodes')
        if limit > 0 and self._episodes_ended >= limit \
                and self._finished_at != self._episodes_ended:
            self._finished_at = self._episodes_ended
            for port in self._ports:
                self._publish_event(port, 'finished', self._last_obs_ns)
                port.awaiting = False
            self._resume_pending = True
            self.set_parameters([Parameter('paused', Parameter.Type.BOOL, True)])
            self.get_logger().info('%d episodes done: finished, paused' % self._episodes_ended)
            return
        self._start_episode()

    def _step(self, commands):
        """Apply one command per robot ({port: (linear, angular)}, missing: still) for one
        control period and publish what happened. The answer to a terminal observation is
        discarded: that robot waits for the others (or, the last one, starts the next
        episode)."""
        for port in self._ports:
            if port.terminal:
                port.terminal = False
                port.parked = True
        if all(port.parked for port in self._ports):
            self._next_or_finish()
            return
        world = self._world
        results = world.step_all([commands.get(port, (0.0, 0.0)) for port in self._ports])
        ns = self._now_ns()
        ended = []
        for port, result in zip(self._ports, results):
            if result is None:
                continue
            if result.clamped:
                linear, angular = commands.get(port, (0.0, 0.0))
                self.get_logger().warn('cmd_vel%s (%g, %g) beyond limits (%g m/s, %g rad/s): '
                                       'clamped' % (port.label(), linear, angular,
                                                    world.max_linear, world.max_angular),
                                       throttle_duration_sec=WARN_THROTTLE)
            if result.collided and result.contact is not None:
                msg = PointStamped()
                msg.header.stamp = stamp_from_ns(ns)
                msg.header.frame_id = port.odom_frame
                msg.point.x, msg.point.y = result.contact
                port.collision_pub.publish(msg)
            if result.done:
                port.running = False
                port.terminal = True
                ended.append((port, result.outcome))
        if ended and world.done:
            self._episodes_ended += 1
        for port, outcome in ended:
            self._publish_event(port, outcome, ns)
        self._publish_obs()

    def _begin(self):
        self._startup = False
        self._start_episode()

    # ------------------------------------------------------------------ callbacks
    def _on_goal_pose(self, port, msg):
        """A new goal from a user mid-run: episodes end there from now on (our own echo of the
        current goal is ignored). It is republished, so the latched sample is the new goal."""
        robot = port.robot
        x, y = float(msg.pose.position.x), float(msg.pose.position.y)
        gx, gy = robot.goal
        if abs(x - gx) < 1e-9 and abs(y - gy) < 1e-9:
            return
        try:
            robot.set_goal(x, y)
        except ValueError as exc:
            self.get_logger().warn('ignoring %sgoal_pose: %s' % (port.prefix, exc),
                                   throttle_duration_sec=5.0)
            self._publish_goal(port)      # keep the latched sample on the goal in force
            return
        self.get_logger().info('new goal%s (%.3f, %.3f)' % (port.label(), x, y))
        self._publish_goal(port)

    def _on_cmd_vel(self, port, msg):
        v, w = float(msg.linear.x), float(msg.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().warn('cmd_vel%s with NaN/inf (%r, %r): treated as zero'
                                   % (port.label(), v, w), throttle_duration_sec=WARN_THROTTLE)
            v = w = 0.0
        if self._p('mode') == 'lockstep':
            if port.awaiting and port.cmd is None:
                port.cmd = (v, w)
                if not self._p('paused') and self._answered():
                    self._hold_timer.cancel()
                    self._step_answered()
        else:
            port.cmd = (v, w)
            port.cmd_ns = self._now_ns()
            self._stale_warned = False

    def _step_answered(self):
        """Lockstep: every robot has answered: step them with their commands."""
        commands = {port: port.cmd for port in self._ports if port.awaiting}
        for port in self._ports:
            port.awaiting = False
        self._step(commands)

    def _connected(self):
        """The start-up gate: every robot's scan and odom each have startup_readers matched
        readers (a graph sets 2: a reader that matches late would miss the first observations
        and break the pairing of its run) and its cmd_vel a matched writer."""
        n = self._p('startup_readers')
        return all(port.scan_pub.get_subscription_count() >= n
                   and port.odom_pub.get_subscription_count() >= n
                   and port.cmd_sub.get_publisher_count() > 0 for port in self._ports)

    def _wake(self):
        self._kick.reset()

    def _on_kick_timer(self):
        self._kick.cancel()
        self._on_kick()

    def _safe_hold(self):
        """The safe action after an unexpected error in a callback: in lockstep, wait for the
        next commands again, so lockstep_timeout holds the robots still and the loop never
        stalls (a step that raised half-way published nothing to answer)."""
        if self._startup or self._p('paused') or self._p('mode') != 'lockstep':
            return
        for port in self._ports:
            if not port.parked:
                port.cmd = None
                port.awaiting = True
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
        if self._p('mode') == 'lockstep' and any(port.awaiting for port in self._ports):
            if self._answered():        # the commands arrived while paused
                self._hold_timer.cancel()
                self._step_answered()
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
        waiting = self._waiting()
        if self._p('mode') != 'lockstep' or not waiting:
            return
        self.get_logger().warn('no cmd_vel%s within lockstep_timeout %.3g s: holding still'
                               % (_of(waiting), self._p('lockstep_timeout')),
                               throttle_duration_sec=WARN_THROTTLE)
        for port in waiting:
            port.cmd = (0.0, 0.0)
        self._step_answered()

    def _on_realtime_tick(self):
        if self._p('paused') or self._startup or self._resume_pending:
            return
        commands = {}
        now = self._now_ns()
        for port in self._ports:
            v, w = 0.0, 0.0
            if port.cmd is not None:
                age = (now - port.cmd_ns) * 1e-9
                if age <= self._p('cmd_timeout'):
                    v, w = port.cmd
                elif not self._stale_warned:
                    self._stale_warned = True
                    self.get_logger().info('cmd_vel%s older than cmd_timeout: stopping the '
                                           'robot' % port.label())
            commands[port] = (v, w)
        self._step(commands)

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
            self._sync_ports()
            self._sync_door_services()
        self._episodes_ended = 0
        self._finished_at = None
        self._resume_pending = False
        for port in self._ports:
            port.terminal = port.parked = False
            port.cmd = None
        if self._startup:
            self._startup = False
        self._start_episode()

    def _on_next_episode(self, request, response):
        if self._startup:
            self._begin()
        else:
            self._end_running('aborted')
            for port in self._ports:
                port.terminal = False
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
                lockstep = self._p('mode') == 'lockstep' and self._last_obs_ns is not None
                for port in self._ports:
                    port.awaiting = lockstep and not port.terminal and not port.parked
                    port.cmd = None
        if 'paused' in names and self._p('paused'):
            self._hold_timer.cancel()
        self._wake()


def _of(ports):
    """' of robot1, robot2' for named robots, '' for the one robot of a one-robot world."""
    names = [port.name for port in ports if port.name]
    return ' of %s' % ', '.join(names) if names else ''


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
