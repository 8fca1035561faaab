"""Node-level fuzzing: controller_node and critic_node in-process, one
Context per test, hostile messages on every subscribed topic and hostile set_parameters.

A seeded numpy generator builds the cases (reproducible: UHLM_FUZZ_SEED, default 12). The
profile is the fuzz suite's: UHLM_FUZZ_PROFILE=quick (default, CI: FUZZ_QUICK_MESSAGES per
topic) or long (``make fuzz``: 10,000 per topic); UHLM_FUZZ_MESSAGES overrides the count.
Asserted for every float of every message each node publishes (the strings of uhlm/steps
included): the node never crashes (no exception leaves a callback or spin), never publishes a
non-finite value, and answers a valid sequence afterwards. Each test prints its figures
(messages per topic, crashes, non-finite publications, exceptions caught at the node boundary,
answers after the fuzz) for docs/hardening_nodes.md.
"""
import math
import os

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, Twist, Vector3Stamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from uhlm_ros.nodes.common import CMD_VEL, LATCHED_1, RECORDS, RELIABLE_10, RELIABLE_50
from uhlm_ros.nodes.controller_node import ControllerNode
from uhlm_ros.nodes.critic_node import CriticNode
from uhlm_ros.params import CRITIC_PARAMS
from .fuzz_common import hostile_world_texts

pytestmark = pytest.mark.ros
PROFILE = os.environ.get('UHLM_FUZZ_PROFILE', 'quick')
FUZZ_QUICK_MESSAGES = 150
MESSAGES = int(os.environ.get('UHLM_FUZZ_MESSAGES')
               or (10_000 if PROFILE == 'long' else FUZZ_QUICK_MESSAGES))
SEED = int(os.environ.get('UHLM_FUZZ_SEED') or 12)
HUGE = 1.7e308
FLOATS = (math.nan, math.inf, -math.inf, HUGE, -HUGE, 1e308, -1e308, 5e-324, -5e-324, 0.0,
          -0.0, -1.0, 1.0, 1e9, -1e9, 2 ** 31, math.pi)
LENGTHS = (0, 1, 2, 11, 12, 13, 360, 4096, 4097, 100_000)
SECS = (0, 1, 2, -1, -(2 ** 31), 2 ** 31 - 1, 100, 7)
FRAMES = ('', 'odom', 'base_link', 'map', 'x' * 1000, '\u00e9\u00e8 \n\t')
DT_NS = 500_000_000


class Hostile:
    """Seeded builders of hostile messages."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def f(self):
        if self.rng.random() < 0.6:
            return float(FLOATS[self.rng.integers(len(FLOATS))])
        return float(self.rng.normal(0.0, 10.0 ** self.rng.integers(0, 6)))

    def stamp(self, header):
        header.stamp.sec = int(SECS[self.rng.integers(len(SECS))])
        header.stamp.nanosec = int(self.rng.integers(0, 1_000_000_000))
        header.frame_id = FRAMES[self.rng.integers(len(FRAMES))]

    def scan(self):
        msg = LaserScan()
        self.stamp(msg.header)
        n = int(LENGTHS[self.rng.integers(len(LENGTHS))])
        kind = self.rng.integers(3)
        if kind == 0:
            ranges = np.array([self.f() for _ in range(min(n, 50))] * (n // 50 + 1))[:n]
        elif kind == 1:
            ranges = self.rng.uniform(-1.0, 10.0, n)
        else:
            ranges = np.full(n, self.f())
        msg.ranges = ranges.astype(np.float32).tolist() if n <= 4096 else \
            np.nan_to_num(ranges, nan=np.nan).astype(np.float32)
        msg.angle_min, msg.angle_max = self.f(), self.f()
        msg.angle_increment = float((0.0, -0.5, self.f(), 2 * math.pi / max(n, 1))[
            self.rng.integers(4)])
        msg.range_min, msg.range_max = sorted((self.f(), self.f()),
                                              reverse=bool(self.rng.integers(2)))
        msg.scan_time = float((0.5, self.f(), 0.0, -0.5)[self.rng.integers(4)])
        return msg

    def odom(self):
        msg = Odometry()
        self.stamp(msg.header)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z = self.f(), self.f(), self.f()
        q.x, q.y, q.z, q.w = self.f(), self.f(), self.f(), self.f()
        msg.twist.twist.linear.x = self.f()
        return msg

    def goal(self):
        msg = PoseStamped()
        self.stamp(msg.header)
        msg.pose.position.x, msg.pose.position.y = self.f(), self.f()
        msg.pose.orientation.w = self.f()
        return msg

    def award(self):
        msg = Vector3Stamped()
        self.stamp(msg.header)
        msg.vector.x, msg.vector.y, msg.vector.z = self.f(), self.f(), self.f()
        return msg

    def episode(self):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        msg = DiagnosticArray()
        self.stamp(msg.header)
        msg.status = [DiagnosticStatus(name=('episode', 'x', '')[self.rng.integers(3)],
                                       message=('goal', 'collision', 'timeout', 'nan')[
                                           self.rng.integers(4)],
                                       values=[KeyValue(key='k', value=str(self.f()))])]
        return msg

    def collision(self):
        msg = PointStamped()
        self.stamp(msg.header)
        msg.point.x, msg.point.y = self.f(), self.f()
        return msg

    def clock(self):
        msg = Clock()
        msg.clock.sec = int(SECS[self.rng.integers(len(SECS))])
        msg.clock.nanosec = int(self.rng.integers(0, 1_000_000_000))
        return msg

    def parameter_value(self):
        choices = (math.nan, math.inf, -math.inf, HUGE, -1.0, 0.0, 1e9, -5, 0, 2 ** 62,
                   True, '', 'x' * 10_000, 'nan', [], [0], [100_000_000], [1.5, math.nan],
                   ['a'], [True], list(range(1000)))
        return choices[self.rng.integers(len(choices))]


def non_finite(msg, where=''):
    """Paths of the non-finite floats in ``msg`` (strings that parse as floats included)."""
    bad = []
    if isinstance(msg, float):
        return [] if math.isfinite(msg) else [where]
    if isinstance(msg, str):
        try:
            value = float(msg)
        except ValueError:
            return []
        return [] if math.isfinite(value) else ['%s=%r' % (where, msg)]
    if isinstance(msg, (list, tuple)) or (hasattr(msg, '__len__') and hasattr(msg, 'typecode')):
        for i, item in enumerate(msg):
            bad += non_finite(item, '%s[%d]' % (where, i))
        return bad
    if isinstance(msg, np.ndarray):
        return [] if np.all(np.isfinite(msg)) else [where + '[...]']
    if hasattr(msg, 'get_fields_and_field_types'):
        for field in msg.get_fields_and_field_types():
            bad += non_finite(getattr(msg, field), '%s.%s' % (where, field))
    return bad


class Harness(Node):
    """Publishes on every topic the node under test subscribes; checks all it publishes."""

    def __init__(self, context, outputs):
        super().__init__('fuzz_harness', context=context)
        self.pubs = {
            'scan': self.create_publisher(LaserScan, '/scan', 10),
            'odom': self.create_publisher(Odometry, '/odom', RELIABLE_10),
            'current_goal': self.create_publisher(PoseStamped, '/current_goal', LATCHED_1),
            'award': self.create_publisher(Vector3Stamped, '/award', RELIABLE_50),
            'episode': self.create_publisher(DiagnosticArray, '/episode', RELIABLE_50),
            'collision': self.create_publisher(PointStamped, '/collision', RELIABLE_10),
            'clock': self.create_publisher(Clock, '/clock', RELIABLE_10),
        }
        self.received = {topic: 0 for topic, _, _ in outputs}
        self.bad = []
        self.cmds = []
        for topic, kind, qos in outputs:
            self.create_subscription(kind, topic, self._checker(topic), qos)

    def _checker(self, topic):
        def check(msg):
            self.received[topic] += 1
            if topic == '/cmd_vel':
                self.cmds.append(msg)
            found = non_finite(msg, topic)
            if found:
                self.bad.append(found[:3])
        return check


def _valid_observation(harness, k, pose=(0.0, 0.0, 0.0), n=12):
    scan, odom = LaserScan(), Odometry()
    for msg in (scan, odom):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * DT_NS, 1_000_000_000)
    scan.header.frame_id, odom.header.frame_id = 'base_link', 'odom'
    scan.angle_min, scan.angle_increment = -math.pi, 2 * math.pi / n
    scan.angle_max = scan.angle_min + (n - 1) * scan.angle_increment
    scan.range_min, scan.range_max, scan.scan_time = 0.05, 6.0, 0.5
    scan.ranges = [float('inf')] * n
    odom.pose.pose.position.x, odom.pose.pose.position.y = pose[0], pose[1]
    odom.pose.pose.orientation.w = 1.0
    harness.pubs['scan'].publish(scan)
    harness.pubs['odom'].publish(odom)


def _goal(harness, x, y):
    msg = PoseStamped()
    msg.header.frame_id = 'odom'
    msg.pose.position.x, msg.pose.position.y = float(x), float(y)
    msg.pose.orientation.w = 1.0
    harness.pubs['current_goal'].publish(msg)


OUTPUTS = {ControllerNode: (('/cmd_vel', Twist, CMD_VEL),
                            ('/uhlm/steps', DiagnosticArray, RECORDS),
                            ('/uhlm/cluster_markers', MarkerArray, LATCHED_1),
                            ('/diagnostics', DiagnosticArray, RELIABLE_10)),
           CriticNode: (('/award', Vector3Stamped, RECORDS),
                        ('/award_components', DiagnosticArray, RECORDS))}
TOPICS = {ControllerNode: ('scan', 'odom', 'current_goal', 'award', 'clock'),
          CriticNode: ('scan', 'odom', 'current_goal', 'episode', 'collision', 'clock')}


@pytest.mark.parametrize('cls', [ControllerNode, CriticNode], ids=['controller', 'critic'])
def test_fuzz_node_messages_and_parameters(ros_context, spin, cls):
    ctx, executor = ros_context
    node = cls(context=ctx, parameter_overrides=[Parameter('use_sim_time', value=True)])
    harness = Harness(ctx, OUTPUTS[cls])
    executor.add_node(node)
    executor.add_node(harness)
    topics = TOPICS[cls]
    assert spin(executor, lambda: all(harness.pubs[t].get_subscription_count() >= 1
                                      for t in topics), timeout=10.0)
    gen = Hostile(SEED + (cls is CriticNode))
    sent = {t: 0 for t in topics}
    names = [p.name for p in (node.table if cls is ControllerNode else CRITIC_PARAMS)]
    params_tried = params_refused = 0
    for i in range(MESSAGES):
        for topic in topics:
            harness.pubs[topic].publish(getattr(gen, topic if topic != 'current_goal'
                                                else 'goal')())
            sent[topic] += 1
        if i % 7 == 0:      # now and then two consecutive well-formed steps at a hostile pose
            pose = (gen.f(), gen.f(), 0.0) if i % 14 else (0.0, 0.0, 0.0)
            _valid_observation(harness, 2 * i, pose)
            _valid_observation(harness, 2 * i + 1, pose)
        if i % 5 == 0:                      # hostile set_parameters (never raise, never stick)
            name = names[gen.rng.integers(len(names))]
            result = node.set_parameters([Parameter(name, value=gen.parameter_value())])[0]
            params_tried += 1
            params_refused += not result.successful
        for _ in range(len(topics) + 2):
            executor.spin_once(timeout_sec=0.0)   # raises if anything escaped a callback
    spin(executor, lambda: False, timeout=1.0)    # drain
    # Hostile values that were valid stay (e.g. max_step_distance 0: no award is ever given);
    # the valid sequence runs under the defaults again.
    table = node.table if cls is ControllerNode else CRITIC_PARAMS
    assert node.set_parameters_atomically([Parameter(p.name, value=p.default) for p in table
                                           if not p.read_only]).successful
    # A valid sequence afterwards: a new time base, a goal, three steps.
    _goal(harness, 10.0, 0.0)
    assert spin(executor, lambda: node.goal == (10.0, 0.0), timeout=5.0)
    base = 10 ** 6                          # far from every fuzzed stamp: a fresh time base
    answers_before = (node.steps if cls is ControllerNode else harness.received['/award'])
    for k in range(3):
        _valid_observation(harness, base + k, pose=(0.1 * k, 0.0, 0.0))
        spin(executor, lambda: False, timeout=0.2)
    if cls is ControllerNode:
        assert spin(executor, lambda: node.steps >= answers_before + 3, timeout=5.0)
        answers = node.steps - answers_before
    else:
        assert spin(executor, lambda: harness.received['/award'] >= answers_before + 2,
                    timeout=5.0)
        answers = harness.received['/award'] - answers_before
    print('\nFUZZ %s: %s messages per topic (%s), seed %d: crashes 0, non-finite '
          'publications %d, exceptions caught at the boundary %d, set_parameters %d '
          '(refused %d), published %s, answers after the fuzz %d'
          % (cls.__name__, MESSAGES, ', '.join(topics), SEED, len(harness.bad),
             getattr(node, 'callback_errors', 0), params_tried, params_refused,
             harness.received, answers))
    assert harness.bad == [], harness.bad[:5]
    if cls is CriticNode:       # the components record was checked too, not just the award
        assert harness.received['/award_components'] >= answers, harness.received


P_QUICK, P_LONG = 9, 60
P_TRIES = int(os.environ.get('UHLM_FUZZ_P_TRIES') or (P_LONG if PROFILE == 'long' else P_QUICK))
P_VALUES = ('nan', '.nan', 'inf', '-.inf', '1.7e308', '-1.7e308', '-1', '0', '1e400', '[]',
            '[0]', '[100000000]', '[1.5, .nan]', 'abc', "''", 'true', '[true]',
            '99999999999999999999',
            '"' + 'x' * 5000 + '"', '/dev/zero', '/nonexistent/x.npz', '{a: 1}')


def _p_cases():
    from sim_node.node import PARAMETERS
    from uhlm_ros.params import CRITIC_PARAMS, model_params, RUNTIME_PARAMS
    rng = np.random.default_rng(SEED)
    tables = {'controller_node': [p.name for p in RUNTIME_PARAMS + model_params()],
              'critic_node': [p.name for p in CRITIC_PARAMS],
              'sim_node': sorted(PARAMETERS)}
    for i in range(P_TRIES):
        node = ('controller_node', 'critic_node', 'sim_node')[i % 3]
        name = tables[node][rng.integers(len(tables[node]))]
        yield node, '%s:=%s' % (name, P_VALUES[rng.integers(len(P_VALUES))])


@pytest.mark.multiprocess
@pytest.mark.parametrize('node,param', list(_p_cases()))
def test_fuzz_start_up_parameter(node, param, tmp_path):
    """A hostile -p: one line and exit 2, or the node runs and stops cleanly; no traceback."""
    import signal
    import subprocess
    import time

    from conftest import executable
    proc = subprocess.Popen([executable(node), '--ros-args', '-p', param],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(tmp_path))
    deadline = time.monotonic() + 60
    err_start = []
    for line in proc.stderr:                # the node logs (RUNNING_LINE included) on stderr
        err_start.append(line)
        if 'running (SIGINT' in line or time.monotonic() > deadline:
            proc.send_signal(signal.SIGINT)
            break
    out, rest = proc.communicate(timeout=60)
    err = ''.join(err_start) + rest
    text = out + err
    assert 'Traceback' not in text, text[-2000:]
    if proc.returncode == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith('[%s] cannot start: ' % node), lines
        assert len(lines[0]) < 1000
        print('\nP-FUZZ %s %s -> %s' % (node, param[:60], lines[0][:160]))
    else:
        assert proc.returncode == 0, text[-2000:]
        print('\nP-FUZZ %s %s -> accepted, ran, stopped cleanly' % (node, param[:60]))


def _start_up_refusal(node, args, cwd):
    """Run ``node`` with ``args``; return (exit code, stderr lines, whole output)."""
    import subprocess

    from conftest import executable
    proc = subprocess.run([executable(node), '--ros-args'] + args, capture_output=True,
                          text=True, timeout=120, cwd=str(cwd))
    return (proc.returncode, [ln for ln in proc.stderr.splitlines() if ln.strip()],
            proc.stdout + proc.stderr)


@pytest.mark.multiprocess
@pytest.mark.parametrize('name', sorted(hostile_world_texts()) + ['/dev/zero'])
def test_fuzz_sim_node_refuses_a_hostile_world_file_at_start_up(name, tmp_path):
    """world:=FILE through -p: the campaign's hostile files (alias bombs, 50,000-deep nesting,
    a 100,000-point polygon, a python tag, a NaN size, an empty file, /dev/zero) each end in
    one line naming the file and exit 2, never a traceback or a MemoryError."""
    if name.startswith('/'):
        path = name
    else:
        path = str(tmp_path / (name + '.yaml'))
        with open(path, 'w') as f:
            f.write(hostile_world_texts()[name])
    code, lines, text = _start_up_refusal('sim_node', ['-p', 'world:=%s' % path], tmp_path)
    assert code == 2 and 'Traceback' not in text, text[-2000:]
    assert len(lines) == 1 and lines[0].startswith('[sim_node] cannot start: '), lines
    assert os.path.basename(path) in lines[0] and len(lines[0]) < 1000, lines
    print('\nWORLD-P %s -> %s' % (name, lines[0][:160]))
