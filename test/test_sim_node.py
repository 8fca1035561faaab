"""SimNode in-process on an isolated Context: topics, lockstep, NaN commands, services, params."""
import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_srvs.srv import SetBool, Trigger

from sim_node.node import SimNode
from sim_node.qos import GOAL_INPUT, LATCHED_1, MONITOR_EVENTS

pytestmark = pytest.mark.ros


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def yaw_of(odom):
    q = odom.pose.pose.orientation
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


class CommandProbe(Node):
    """A probe that sends Twist commands on its ``cmd`` publisher and names the episode events
    it recorded in ``events``."""

    def send(self, linear, angular=0.0):
        msg = Twist()
        msg.linear.x, msg.angular.z = float(linear), float(angular)
        self.cmd.publish(msg)

    def event_names(self):
        return [e.status[0].message for e in self.events]


class Probe(CommandProbe):
    """Test helper: records everything the sim publishes and sends commands."""

    def __init__(self, context):
        super().__init__('sim_probe', context=context)
        self.scans, self.odoms, self.clocks, self.events, self.collisions, self.goals = \
            [], [], [], [], [], []
        self.create_subscription(LaserScan, '/scan', self.scans.append, qos_profile_sensor_data)
        self.create_subscription(Odometry, '/odom', self.odoms.append, 10)
        self.create_subscription(Clock, '/clock', self.clocks.append, 10)
        self.create_subscription(DiagnosticArray, '/episode', self.events.append,
                                 MONITOR_EVENTS)
        self.create_subscription(PointStamped, '/collision', self.collisions.append, 10)
        self.create_subscription(PoseStamped, '/current_goal', self.goals.append, LATCHED_1)
        self.cmd = self.create_publisher(Twist, '/cmd_vel', 1)

    def __repr__(self):
        return 'Probe(events=%r, odom stamps=%r)' % (
            [(e.status[0].message, ns(e.header.stamp)) for e in self.events],
            [ns(o.header.stamp) for o in self.odoms])

    def event_values(self, i):
        return {kv.key: kv.value for kv in self.events[i].status[0].values}


class SimGraph:
    """SimNodes and their probes on the test's Context, destroyed by close() (Executor.shutdown()
    forgets its nodes, so the conftest teardown would leave them, and their transient-local
    /episode history, alive for the next test)."""

    def __init__(self, ros_context, spin):
        self.context, self.executor = ros_context
        self._spin = spin
        self.nodes = []

    def start(self, probes, **params):
        """A SimNode with ``params`` (no lockstep repeats unless given: every publication
        counted), then the nodes ``probes(context)``; returns (sim, probes) once every probe has
        a scan and an odometry."""
        params.setdefault('lockstep_resend', 0.0)
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        sim = SimNode(context=self.context, parameter_overrides=overrides)
        made = probes(self.context)
        for node in [sim] + made:
            self.nodes.append(node)
            self.executor.add_node(node)
        assert self.run(lambda: all(p.scans and p.odoms for p in made), 10.0)
        return sim, made

    def run(self, cond, timeout=5.0):
        return self._spin(self.executor, cond, timeout)

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()


@pytest.fixture
def make_graph(ros_context, spin):
    graph = SimGraph(ros_context, spin)

    def make(**params):
        sim, (probe,) = graph.start(lambda ctx: [Probe(ctx)], **params)
        return sim, probe

    yield make, graph.run
    graph.close()


def test_start_up_waits_for_startup_readers_of_scan_and_odom(ros_context, spin):
    """startup_readers 2: one reader of each is not enough; the second starts the episode."""
    ctx, executor = ros_context
    sim = SimNode(context=ctx, parameter_overrides=[Parameter('startup_readers', value=2),
                                                    Parameter('lockstep_timeout', value=30.0)])
    probe = Probe(ctx)
    late = Node('late_reader', context=ctx)
    nodes = [sim, probe, late]
    for node in (sim, probe):
        executor.add_node(node)
    try:
        port = sim.ports[0]
        assert spin(executor, lambda: port.scan_pub.get_subscription_count() >= 1
                    and port.odom_pub.get_subscription_count() >= 1
                    and port.cmd_sub.get_publisher_count() >= 1, 10.0)
        spin(executor, lambda: False, 1.0)
        assert probe.scans == [] and probe.odoms == []      # held: one reader each
        late.create_subscription(LaserScan, '/scan', lambda m: None, qos_profile_sensor_data)
        spin(executor, lambda: False, 0.5)
        assert probe.scans == []                            # odom still has one reader
        late.create_subscription(Odometry, '/odom', lambda m: None, 10)
        executor.add_node(late)
        assert spin(executor, lambda: len(probe.scans) >= 1 and len(probe.odoms) >= 1, 10.0)
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()


def call(run, node, srv_type, name, request):
    client = node.create_client(srv_type, name)
    assert run(client.service_is_ready, 5.0)
    future = client.call_async(request)
    assert run(future.done, 5.0)
    return future.result()


def test_scan_metadata_and_matching_stamps(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0)
    scan, odom = probe.scans[0], probe.odoms[0]
    assert scan.header.frame_id == 'base_link'
    assert len(scan.ranges) == 12
    assert scan.angle_min == pytest.approx(-math.pi)
    assert scan.angle_increment == pytest.approx(2 * math.pi / 12)
    assert scan.angle_max == pytest.approx(-math.pi + 11 * 2 * math.pi / 12)
    assert scan.range_min == 0.0 and scan.range_max == pytest.approx(6.0)
    assert scan.scan_time == pytest.approx(0.5)
    assert all(not math.isnan(r) for r in scan.ranges)
    assert all(math.isinf(r) or scan.range_min <= r <= scan.range_max for r in scan.ranges)
    assert odom.header.frame_id == 'odom' and odom.child_frame_id == 'base_link'
    assert ns(scan.header.stamp) == ns(odom.header.stamp)
    assert run(lambda: probe.clocks and probe.goals and probe.events)
    assert ns(probe.clocks[-1].clock) == ns(scan.header.stamp)
    assert probe.goals[-1].header.frame_id == 'odom'
    assert (probe.goals[-1].pose.position.x, probe.goals[-1].pose.position.y) == (18.0, 18.0)
    assert probe.event_names() == ['start']
    values = probe.event_values(0)
    assert values['episode'] == '0' and values['event'] == 'start'
    assert set(values) >= {'episode', 'event', 'steps', 'sim_time', 'collisions',
                           'path_length', 'x', 'y', 'yaw'}
    assert ns(probe.events[0].header.stamp) == ns(scan.header.stamp)
    x, y = odom.pose.pose.position.x, odom.pose.pose.position.y
    assert (x, y) == pytest.approx(sim.world.pose[:2])


def test_lockstep_one_step_per_command_and_twist_moves_robot(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0, world='one_obstacle')
    assert not run(lambda: len(probe.scans) > 1, 0.3)        # waits for a command
    odom0 = probe.odoms[-1]
    x0, y0, yaw0 = odom0.pose.pose.position.x, odom0.pose.pose.position.y, yaw_of(odom0)
    for k in range(1, 4):
        probe.send(1.0, 0.0)
        assert run(lambda: len(probe.scans) == k + 1 and len(probe.odoms) == k + 1)
        assert not run(lambda: len(probe.scans) > k + 1, 0.1)  # exactly one step
    odom = probe.odoms[-1]
    moved = math.hypot(odom.pose.pose.position.x - x0, odom.pose.pose.position.y - y0)
    assert moved == pytest.approx(1.5, abs=1e-6)              # 3 x 1.0 m/s x 0.5 s
    assert yaw_of(odom) == pytest.approx(yaw0, abs=1e-6)
    assert odom.twist.twist.linear.x == pytest.approx(1.0)
    stamps = [ns(s.header.stamp) for s in probe.scans]
    assert stamps == [stamps[0] + k * 500_000_000 for k in range(4)]
    assert [ns(o.header.stamp) for o in probe.odoms] == stamps
    assert run(lambda: len(probe.clocks) == 4)
    assert [ns(c.clock) for c in probe.clocks] == stamps      # /clock advances with the steps
    probe.send(0.0, math.pi)                                  # in-place quarter turn
    assert run(lambda: len(probe.odoms) == 5)
    assert yaw_of(probe.odoms[-1]) == pytest.approx(math.remainder(yaw0 + math.pi / 2,
                                                                   2 * math.pi), abs=1e-6)


def test_nan_and_absurd_commands(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0)
    before = sim.world.pose
    probe.send(math.nan, 1.0)
    assert run(lambda: len(probe.odoms) == 2)
    after = probe.odoms[-1].pose.pose
    assert (after.position.x, after.position.y) == pytest.approx(before[:2])
    assert sim.world.pose == before
    probe.send(math.inf, -math.inf)
    assert run(lambda: len(probe.odoms) == 3)
    assert sim.world.pose == before
    probe.send(1e9, 1e9)                                       # clamped to the limits
    assert run(lambda: len(probe.odoms) == 4)
    assert sim.world.command == (1.0, 2 * math.pi)
    for msg in probe.odoms + probe.scans:
        vals = ([msg.pose.pose.position.x, msg.pose.pose.position.y, yaw_of(msg)]
                if isinstance(msg, Odometry) else list(msg.ranges))
        assert not any(math.isnan(v) for v in vals)


def test_an_observation_without_its_command_is_published_again_unchanged(make_graph):
    """lockstep_resend: no command for 0.2 s, so the same observation (stamp, pose, ranges)
    is published again, every 0.2 s, until the command comes; then one step."""
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0, lockstep_resend=0.2, world='one_obstacle')
    assert run(lambda: len(probe.scans) >= 3 and len(probe.odoms) >= 3, 5.0)
    first = probe.scans[0]
    for scan, odom in zip(probe.scans, probe.odoms):
        assert ns(scan.header.stamp) == ns(first.header.stamp) == ns(odom.header.stamp)
        assert list(scan.ranges) == list(first.ranges)
        assert odom.pose.pose.position.x == probe.odoms[0].pose.pose.position.x
    assert sim.resends >= 2
    probe.send(1.0, 0.0)
    assert run(lambda: len({ns(s.header.stamp) for s in probe.scans}) == 2)
    stamps = sorted({ns(s.header.stamp) for s in probe.scans})
    assert stamps[1] - stamps[0] == 500_000_000                # one step, not one per copy


def test_lockstep_timeout_holds_still(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=0.1)
    assert run(lambda: len(probe.scans) >= 4, 5.0)             # keeps going without commands
    xs = [(o.pose.pose.position.x, o.pose.pose.position.y) for o in probe.odoms]
    assert all(p == xs[0] for p in xs)
    assert len({ns(s.header.stamp) for s in probe.scans}) == len(probe.scans)


def test_episode_end_discards_answer_then_starts_next(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0, episode_timeout=1.0, max_episodes=2)
    probe.send(0.5)
    assert run(lambda: len(probe.odoms) == 2)
    probe.send(0.5)                                            # step 2 of 2: timeout
    assert run(lambda: len(probe.odoms) == 3 and 'timeout' in probe.event_names())
    terminal = probe.odoms[-1]
    timeout_event = probe.events[probe.event_names().index('timeout')]
    assert ns(timeout_event.header.stamp) == ns(terminal.header.stamp)
    assert timeout_event.status[0].level == timeout_event.status[0].WARN
    probe.send(1.0)                                            # answers the terminal obs
    assert run(lambda: len(probe.odoms) == 4 and probe.event_names().count('start') == 2), probe
    first = probe.odoms[-1]
    # a gap of one extra control period marks the episode boundary in the stamps themselves
    assert ns(first.header.stamp) - ns(terminal.header.stamp) == 2 * 500_000_000
    start = probe.events[-1]
    assert start.status[0].message == 'start', probe
    assert {kv.key: kv.value for kv in start.status[0].values}['episode'] == '1'
    assert ns(start.header.stamp) == ns(first.header.stamp)
    assert sim.world.steps == 0                                # the answer was discarded
    probe.send(0.0)
    probe_count = len(probe.odoms)
    assert run(lambda: len(probe.odoms) == probe_count + 1)
    probe.send(0.0)
    assert run(lambda: probe.event_names().count('timeout') == 2)
    probe.send(0.0)                                            # answers the 2nd terminal obs
    assert run(lambda: 'finished' in probe.event_names())
    assert sim.get_parameter('paused').value is True
    n = len(probe.odoms)
    probe.send(1.0)
    assert not run(lambda: len(probe.odoms) > n, 0.3)          # paused after max_episodes


def test_services_next_episode_reset_pause(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0, seed=3)
    start0 = sim.world.pose
    probe.send(1.0)
    assert run(lambda: len(probe.odoms) == 2)
    res = call(run, probe, Trigger, '/sim_node/next_episode', Trigger.Request())
    assert res.success
    assert run(lambda: probe.event_names() == ['start', 'aborted', 'start']), probe
    assert probe.event_values(1)['episode'] == '0' and probe.event_values(2)['episode'] == '1'
    assert sim.world.episode == 1 and sim.world.pose != start0
    res = call(run, probe, Trigger, '/sim_node/reset', Trigger.Request())
    assert res.success and sim.world.episode == 0 and sim.world.pose == start0
    assert run(lambda: probe.event_names()[-2:] == ['aborted', 'start'])
    res = call(run, probe, SetBool, '/sim_node/set_paused', SetBool.Request(data=True))
    assert res.success and sim.get_parameter('paused').value is True
    n = len(probe.odoms)
    probe.send(1.0)
    assert not run(lambda: len(probe.odoms) > n, 0.2)
    call(run, probe, SetBool, '/sim_node/set_paused', SetBool.Request(data=False))
    assert run(lambda: len(probe.odoms) == n + 1)             # the stored command is applied
    stamps = [ns(o.header.stamp) for o in probe.odoms]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)


def test_invalid_parameters_refused_node_keeps_running(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0)
    for name, value in [('world', 'no_such_world'), ('n_beams', 0), ('range_max', -1.0),
                        ('mode', 'fast'), ('range_min', 10.0), ('episode_timeout', 0.01)]:
        result = sim.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
        assert result.reason, name
    assert sim.get_parameter('world').value == 'one_obstacle'
    probe.send(1.0)
    assert run(lambda: len(probe.odoms) == 2)
    result = sim.set_parameters([Parameter('world', value='corridor')])[0]
    assert result.successful
    assert run(lambda: probe.event_names()[-1] == 'start' and len(probe.odoms) >= 3)
    assert sim.world.spec.name == 'corridor'
    stamps = [ns(o.header.stamp) for o in probe.odoms]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # time never rewinds


def test_realtime_mode_steps_on_timer_and_stops_stale_commands(make_graph):
    make, run = make_graph
    sim, probe = make(mode='realtime', real_time_factor=50.0, cmd_timeout=0.5)
    probe.send(1.0)
    assert run(lambda: len(probe.odoms) >= 15, 5.0)
    xs = [o.pose.pose.position.x for o in probe.odoms]
    assert xs[-1] > xs[0]                                       # moved, then went stale
    assert probe.odoms[-1].twist.twist.linear.x == 0.0
    assert run(lambda: len(probe.clocks) >= 15)
    clocks = [ns(c.clock) for c in probe.clocks]
    assert clocks == sorted(clocks) and clocks[-1] > clocks[0]


def test_a_new_goal_mid_run_is_honoured(make_graph):
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0)
    assert run(lambda: len(probe.goals) >= 1)
    pub = probe.create_publisher(PoseStamped, '/goal_pose', GOAL_INPUT)   # as RViz's tool
    msg = PoseStamped()
    msg.header.frame_id = 'odom'
    msg.pose.position.x, msg.pose.position.y = 5.0, 15.0
    pub.publish(msg)
    assert run(lambda: sim.world.goal == (5.0, 15.0))
    # the sim republishes it latched on current_goal: the goal in force
    assert run(lambda: (probe.goals[-1].pose.position.x, probe.goals[-1].pose.position.y)
               == (5.0, 15.0))
    bad = PoseStamped()
    bad.pose.position.x, bad.pose.position.y = 10.0, 10.0     # inside one_obstacle's disc
    pub.publish(bad)
    run(lambda: False, 0.3)
    assert sim.world.goal == (5.0, 15.0)


def test_param_load_of_many_world_parameters_rebuilds_the_world_once(make_graph):
    """`ros2 param load` sends one set_parameters request with every parameter; rclpy applies
    them one by one, and the sim must still restart its world only once."""
    from rcl_interfaces.srv import SetParameters
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0)
    values = {'n_beams': 16, 'range_max': 7.0, 'range_min': 0.01, 'noise_std': 0.0,
              'control_period': 0.25, 'substeps': 5, 'max_linear': 0.8, 'max_angular': 3.0,
              'episode_timeout': 60.0, 'stop_on_collision': True, 'seed': 4,
              'world': 'corridor'}
    request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
    res = call(run, probe, SetParameters, '/sim_node/set_parameters', request)
    assert all(r.successful for r in res.results), [r.reason for r in res.results]
    assert run(lambda: probe.event_names()[-1:] == ['start'] and len(probe.events) >= 3, 5.0)
    run(lambda: False, 0.5)                                   # nothing more may follow
    assert probe.event_names() == ['start', 'aborted', 'start'], probe    # one restart
    assert sim.world.spec.name == 'corridor' and sim.world.n_beams == 16
    assert sim.world.control_period == 0.25
    assert len(probe.scans[-1].ranges) == 16


def test_a_world_file_changed_after_its_check_is_not_read_again(make_graph, tmp_path):
    """set_parameters checks the world by building it; the rebuild on the next wake uses that
    very World, so a file rewritten in between cannot swap in an unchecked one."""
    import os
    import sim_node
    make, run = make_graph
    sim, probe = make(lockstep_timeout=30.0)
    path = tmp_path / 'mine.yaml'
    shipped = os.path.join(os.path.dirname(sim_node.__file__), 'worlds', 'corridor.yaml')
    with open(shipped) as f:
        path.write_text(f.read())
    result = sim.set_parameters([Parameter('world', value=str(path))])[0]
    assert result.successful, result.reason
    path.write_text('[' * 50000)                     # rewritten before the rebuild
    assert run(lambda: probe.event_names()[-1:] == ['start'] and len(probe.events) >= 3)
    assert sim.world.spec.name == 'corridor' and sim._validated is None


def test_an_exception_in_a_callback_is_caught_and_the_loop_goes_on(make_graph):
    """A step that raises half-way (nothing published) must not stall lockstep: the sim waits
    for a command again and lockstep_timeout holds still; a service that raises answers."""
    make, run = make_graph
    sim, probe = make(lockstep_timeout=0.3)
    world = sim.world
    step = world.step

    def broken(*args):
        world.step = step
        raise RuntimeError('injected')

    world.step = broken
    probe.send(1.0)
    assert run(lambda: len(probe.odoms) >= 2)        # spin_once raised nothing
    assert sim.callback_errors == 1
    probe.send(1.0)
    assert run(lambda: len(probe.odoms) >= 3)        # the loop goes on
    restart = sim._restart
    sim._restart = lambda world: 1 / 0
    res = call(run, probe, Trigger, '/sim_node/reset', Trigger.Request())
    assert not res.success and res.message
    sim._restart = restart
    assert call(run, probe, Trigger, '/sim_node/reset', Trigger.Request()).success


DOOR_ROOM = """name: door_room
size: [12.0, 8.0]
robot: {radius: 0.2, start: [2.0, 4.0, 0.0]}
goal: {position: [10.0, 4.0], radius: 0.5}
obstacles:
  - {type: box, center: [6.0, 1.7], size: [0.3, 3.4]}
  - {type: box, center: [6.0, 5.5], size: [0.3, 1.8]}
doors:
  - {name: door1, center: [6.0, 4.0], size: [0.3, 1.2], closed_until_episode: 1}
"""


def test_door_service_opens_refuses_in_the_doorway_and_reset_restores_the_schedule(
        make_graph, tmp_path):
    make, run = make_graph
    path = tmp_path / 'door_room.yaml'
    path.write_text(DOOR_ROOM)
    sim, probe = make(world=str(path), lockstep_timeout=30.0)
    assert probe.event_values(0)['door.door1'] == 'closed'      # episode 0: closed
    assert sim.world.scan()[6] == pytest.approx(3.85)           # beam ahead: the door's face
    name = '/sim_node/doors/door1/set_open'
    res = call(run, probe, SetBool, name, SetBool.Request(data=True))
    assert res.success and res.message == 'door door1 open', res.message
    assert sim.world.doors == {'door1': True} and sim.world.scan()[6] == math.inf
    for k in range(8):                                          # 4 m on: centre in the door
        probe.send(1.0)
        assert run(lambda: len(probe.odoms) == k + 2)
    assert probe.odoms[-1].pose.pose.position.x == pytest.approx(6.0)
    res = call(run, probe, SetBool, name, SetBool.Request(data=False))
    assert not res.success and 'in the doorway' in res.message, res.message
    assert sim.world.doors == {'door1': True}
    assert call(run, probe, Trigger, '/sim_node/reset', Trigger.Request()).success
    assert run(lambda: probe.event_names()[-1:] == ['start'])
    assert sim.world.doors == {'door1': False}                  # the schedule of episode 0
    assert probe.event_values(len(probe.events) - 1)['door.door1'] == 'closed'
    # A world without doors has no door service; the start event no door key.
    n = len(probe.events)
    assert sim.set_parameters([Parameter('world', value='one_obstacle')])[0].successful
    assert run(lambda: probe.event_names()[n:] == ['aborted', 'start']), probe
    assert probe.event_values(n + 1)['world'] == 'one_obstacle'
    assert not any(k.startswith('door.') for k in probe.event_values(len(probe.events) - 1))
    names = [n for n, _ in sim.get_service_names_and_types_by_node('sim_node', '/')]
    assert '/sim_node/set_paused' in names and not any('/doors/' in n for n in names)


def test_the_first_observation_is_answered_by_a_controller_started_3_s_after_the_sim(
        ros_context, spin):
    """The start-up handshake: the sim's first observation waits for a matched cmd_vel writer
    (at most lockstep_timeout, here 10 s as uhlm-graph sets it), so a controller that starts
    3 s after the sim answers it, and the first step is that answer, not a hold."""
    import time

    from uhlm_ros.nodes.controller_node import ControllerNode
    ctx, executor = ros_context
    sim = SimNode(context=ctx, parameter_overrides=[Parameter('lockstep_timeout', value=10.0)])
    reader = Node('late_probe', context=ctx)        # scan and odom readers, no cmd_vel writer
    scans, odoms, cmds = [], [], []
    reader.create_subscription(LaserScan, '/scan', scans.append, 10)
    reader.create_subscription(Odometry, '/odom', odoms.append, 10)
    reader.create_subscription(Twist, '/cmd_vel', cmds.append, 10)
    nodes = [sim, reader]
    for node in nodes:
        executor.add_node(node)
    try:
        t0 = time.monotonic()
        spin(executor, lambda: False, 3.0)
        assert scans == [] and sim.world.episode == -1      # no controller yet: not begun
        controller = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('award_timeout', value=0.0)])
        nodes.append(controller)
        executor.add_node(controller)
        assert spin(executor, lambda: sim.world.steps >= 1 and cmds and len(odoms) >= 2, 10.0)
        assert time.monotonic() - t0 < 10.0                 # the handshake, not the timeout
        # The first step is the controller's answer to the first observation, not a hold.
        assert sim.world.command == pytest.approx((cmds[0].linear.x, cmds[0].angular.z))
        assert cmds[0].linear.x != 0.0 or cmds[0].angular.z != 0.0
        assert ns(odoms[1].header.stamp) == ns(odoms[0].header.stamp) + 500_000_000
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
