"""Fuzz sim_node in-process on an isolated Context: /cmd_vel and /goal_pose with
hostile values, set_parameters with hostile world files and values.

Property: the node never raises out of a callback, publishes no NaN (LaserScan ranges may be
+-inf: REP 117 "no return" and "too close"), keeps its world when a parameter is refused, and
steps again on a valid command afterwards. The node lives for the whole test: examples share
it, so the sequence is reproducible from the seed but the node's state is not reset between
examples (a failure may need the examples before it).
"""
import math
import os
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from sim_node.node import SimNode
from sim_node.qos import EPISODE_EVENTS, GOAL_INPUT, LATCHED_1
from .fuzz_common import (assert_finite, fuzz, hostile_floats, hostile_world_texts,
                          mixed_floats)

pytestmark = pytest.mark.ros

# One example sends 10 to 20 messages, so max_examples // 10 examples send at least
# max_examples messages per topic (10,000 in the long profile).
MIN_MESSAGES, MESSAGES = 10, 20
NODE_SETTINGS = dict(
    max_examples=max(5, settings.default.max_examples // 10),
    suppress_health_check=list(settings.default.suppress_health_check)
    + [HealthCheck.function_scoped_fixture])


class Probe(Node):
    """Records every output of the sim; publishes commands and goals."""

    def __init__(self, context):
        super().__init__('fuzz_probe', context=context)
        self.outputs = []
        self.odoms = []
        for msg_type, topic, qos in ((LaserScan, '/scan', 10), (Clock, '/clock', 10),
                                     (DiagnosticArray, '/episode', EPISODE_EVENTS),
                                     (PointStamped, '/collision', 10),
                                     (PoseStamped, '/current_goal', LATCHED_1)):
            self.create_subscription(msg_type, topic, self.outputs.append, qos)
        self.create_subscription(Odometry, '/odom', self._on_odom, 10)
        self.cmd = self.create_publisher(Twist, '/cmd_vel', 1)
        self.goal = self.create_publisher(PoseStamped, '/goal_pose', GOAL_INPUT)

    def _on_odom(self, msg):
        self.odoms.append(msg)
        self.outputs.append(msg)

    def check_outputs(self):
        """Every output so far is free of NaN (and of inf except in scan ranges); then forget."""
        for msg in self.outputs:
            if isinstance(msg, LaserScan):
                assert not any(math.isnan(r) for r in msg.ranges), msg   # +-inf: REP 117
                scan = LaserScan()
                scan.header, scan.angle_min, scan.angle_max = msg.header, msg.angle_min, \
                    msg.angle_max
                scan.angle_increment, scan.scan_time = msg.angle_increment, msg.scan_time
                scan.range_min, scan.range_max = msg.range_min, msg.range_max
                assert_finite(scan, 'scan')
            else:
                assert_finite(msg, type(msg).__name__)
        del self.outputs[:]


@pytest.fixture
def sim_graph(ros_context, spin):
    ctx, executor = ros_context
    sim = SimNode(context=ctx, parameter_overrides=[Parameter('lockstep_timeout', value=30.0)])
    probe = Probe(ctx)
    for node in (sim, probe):
        executor.add_node(node)

    def run(cond, timeout=2.0):
        return spin(executor, cond, timeout)

    assert run(lambda: probe.odoms, 10.0)
    yield sim, probe, run
    for node in (sim, probe):
        executor.remove_node(node)
        node.destroy_node()


def _answers(sim, probe, run):
    """A valid command gives exactly the next step (lockstep)."""
    n = len(probe.odoms)
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.2, 0.1
    probe.cmd.publish(msg)
    assert run(lambda: len(probe.odoms) > n, 5.0), 'no step after a valid command'
    probe.check_outputs()


twists = st.lists(st.tuples(*[hostile_floats()] * 6), min_size=MIN_MESSAGES,
                  max_size=MESSAGES)


@fuzz
@settings(**NODE_SETTINGS)
@given(commands=twists)
def test_cmd_vel(sim_graph, commands):
    sim, probe, run = sim_graph
    for values in commands:
        msg = Twist()
        (msg.linear.x, msg.linear.y, msg.linear.z,
         msg.angular.x, msg.angular.y, msg.angular.z) = values
        n = len(probe.odoms)
        probe.cmd.publish(msg)
        assert run(lambda: len(probe.odoms) > n, 5.0), 'no step for %r' % (values,)
    probe.check_outputs()
    assert all(math.isfinite(v) for v in sim.world.pose)
    _answers(sim, probe, run)


goals = st.lists(st.tuples(mixed_floats(-5.0, 25.0), mixed_floats(-5.0, 25.0), hostile_floats(),
                           st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1),
                           st.text(max_size=12)), min_size=MIN_MESSAGES, max_size=MESSAGES)


@fuzz
@settings(**NODE_SETTINGS)
@given(messages=goals)
def test_goal_pose(sim_graph, messages):
    sim, probe, run = sim_graph
    for x, y, w, sec, nanosec, frame in messages:
        msg = PoseStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = frame
        msg.pose.position.x, msg.pose.position.y = x, y
        msg.pose.orientation.w = w
        probe.goal.publish(msg)
        run(lambda: False, 0.02)
    gx, gy = sim.world.goal
    w, h = sim.world.spec.size
    assert math.isfinite(gx) and math.isfinite(gy) and 0.0 < gx < w and 0.0 < gy < h
    probe.check_outputs()
    _answers(sim, probe, run)


_TMP = tempfile.TemporaryDirectory(prefix='uhlm_fuzz_sim_')
WORLD_FILES = {}
for _name, _text in hostile_world_texts().items():
    WORLD_FILES[_name] = os.path.join(_TMP.name, _name + '.yaml')
    with open(WORLD_FILES[_name], 'w') as _f:
        _f.write(_text)


FLOAT_PARAMS = ('range_max', 'range_min', 'noise_std', 'control_period', 'max_linear',
                'max_angular', 'episode_timeout', 'real_time_factor', 'cmd_timeout')
INT_PARAMS = ('seed', 'n_beams', 'substeps', 'max_episodes')
parameter = st.one_of(
    st.tuples(st.sampled_from(FLOAT_PARAMS), hostile_floats()),
    st.tuples(st.sampled_from(INT_PARAMS), st.integers(-2 ** 63, 2 ** 63 - 1)),
    st.tuples(st.just('mode'), st.text(max_size=10)),
    st.tuples(st.just('world'), st.sampled_from(sorted(WORLD_FILES) + [
        '/dev/zero', '/dev/null', 'no_such_world', '', '/'])))


@fuzz
@settings(**NODE_SETTINGS)
@given(changes=st.lists(parameter, min_size=1, max_size=5))
def test_set_parameters_refuses_and_keeps_the_world(sim_graph, changes):
    sim, probe, run = sim_graph
    for name, value in changes:
        if name == 'world' and value in WORLD_FILES:
            value = WORLD_FILES[value]
        world = sim.world
        before = sim.get_parameter(name).value
        result = sim.set_parameters([Parameter(name, value=value)])[0]
        if name == 'world':
            assert not result.successful, value       # every one of these is hostile
        if not result.successful:
            assert sim.world is world and sim.get_parameter(name).value == before
            assert result.reason and '\n' not in result.reason and len(result.reason) < 400
        else:                                           # a valid value: restore the default
            sim.set_parameters([Parameter(name, value=before)])
    probe.check_outputs()
    _answers(sim, probe, run)


def test_every_hostile_world_refused_by_the_running_sim(sim_graph):
    """The issue's campaign killed the running sim with 3 of 3 such files via set_parameters."""
    sim, probe, run = sim_graph
    world = sim.world
    for name, path in sorted(WORLD_FILES.items()) + [('dev_zero', '/dev/zero')]:
        start = time.monotonic()
        result = sim.set_parameters([Parameter('world', value=path)])[0]
        assert not result.successful, name
        assert time.monotonic() - start < 5.0, name           # target 1 s: see the benchmark
        assert result.reason.startswith(os.path.basename(path)), result.reason
        assert sim.world is world and sim.get_parameter('world').value == 'one_obstacle'
    _answers(sim, probe, run)
