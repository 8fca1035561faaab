"""In-process tests of controller_node and critic_node on one Context and one executor.

A test node plays the simulator: it publishes scans, odometry and the goal with chosen stamps.
"""
import math
import os

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped, Twist, Vector3Stamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger

from uhlm_ros.navigation.wire import stamp_key, yaw_to_quaternion
from uhlm_ros.nodes.common import CMD_VEL, LATCHED_1, RELIABLE_10, RELIABLE_50
from uhlm_ros.nodes.controller_node import ControllerNode
from uhlm_ros.nodes.critic_node import CriticNode

pytestmark = pytest.mark.ros
DT_NS = 500_000_000


class FakeSim(Node):
    """Publishes what the sim would and records what the learning nodes send back."""

    def __init__(self, context, critic=True):
        super().__init__('fake_sim', context=context)
        self.scan_pub = self.create_publisher(LaserScan, '/scan', 10)
        self.odom_pub = self.create_publisher(Odometry, '/odom', RELIABLE_10)
        self.goal_pub = self.create_publisher(PoseStamped, '/current_goal', LATCHED_1)
        self.award_pub = self.create_publisher(Vector3Stamped, '/award', RELIABLE_50) \
            if critic else None
        self.cmds, self.awards, self.steps = [], [], []
        self.create_subscription(Twist, '/cmd_vel', self.cmds.append, CMD_VEL)
        self.create_subscription(Vector3Stamped, '/award', self.awards.append, RELIABLE_50)
        self.create_subscription(DiagnosticArray, '/uhlm/steps', self.steps.append, RELIABLE_50)

    def goal(self, x, y):
        msg = PoseStamped()
        msg.header.frame_id = 'odom'
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)

    def observe(self, k, pose, ranges=None, n=12, odom_first=False, child_frame='base_link'):
        stamp = divmod(k * DT_NS, 1_000_000_000)
        scan = LaserScan()
        scan.header.frame_id = 'base_link'
        scan.header.stamp.sec, scan.header.stamp.nanosec = stamp
        scan.angle_min = -math.pi
        scan.angle_increment = 2 * math.pi / n
        scan.angle_max = scan.angle_min + (n - 1) * scan.angle_increment
        scan.range_min, scan.range_max = 0.05, 6.0
        scan.scan_time = DT_NS * 1e-9
        scan.ranges = [float(r) for r in (np.full(n, np.inf) if ranges is None else ranges)]
        odom = Odometry()
        odom.header.frame_id, odom.child_frame_id = 'odom', child_frame
        odom.header.stamp.sec, odom.header.stamp.nanosec = stamp
        odom.pose.pose.position.x, odom.pose.pose.position.y = pose[0], pose[1]
        q = yaw_to_quaternion(pose[2])
        o = odom.pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        first, second = (odom, scan) if odom_first else (scan, odom)
        (self.odom_pub if first is odom else self.scan_pub).publish(first)
        (self.odom_pub if second is odom else self.scan_pub).publish(second)

    def award(self, k, value):
        msg = Vector3Stamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * DT_NS, 1_000_000_000)
        msg.vector.x = float(value)
        self.award_pub.publish(msg)

    def records(self, name):
        out = []
        for msg in self.steps:
            for st in msg.status:
                if st.name == name:
                    out.append({kv.key: kv.value for kv in st.values})
        return out


def connected(executor, sim, node, spin, topics=('/scan', '/odom', '/current_goal')):
    assert spin(executor, lambda: all(sim.count_subscribers(t) >= 1 for t in topics) and
                node.count_subscribers('/cmd_vel') >= 0, timeout=5.0)


def goal_heard(executor, sim, node, spin, goal=(6.0, 5.0)):
    """``node`` (a controller or a critic) connected to ``sim``, which sends ``goal``: the
    node has it."""
    connected(executor, sim, node, spin)
    sim.goal(*goal)
    assert spin(executor, lambda: node.goal is not None)


def first_step_answered(executor, sim, ctrl, spin):
    """The goal heard, then the first observation, at (5, 5), answered by one command."""
    goal_heard(executor, sim, ctrl, spin)
    sim.observe(1, (5.0, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 1)


def observe_steps(executor, sim, ctrl, spin, steps, award=None):
    """Observations 1..steps on a line at y = 5 (the goal at (6, 5)), each answered by a
    command; with ``award`` the critic's award of each step follows its command."""
    goal_heard(executor, sim, ctrl, spin)
    for k in range(1, steps + 1):
        sim.observe(k, (5.0 + 0.1 * k, 5.0, 0.0))
        assert spin(executor, lambda: len(sim.cmds) == k)
        if award is not None:
            sim.award(k, award)


def make(ros_context, cls, critic=True, **params):
    ctx, executor = ros_context
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    node = cls(context=ctx, parameter_overrides=overrides)
    sim = FakeSim(ctx, critic=critic)
    executor.add_node(node)
    executor.add_node(sim)
    return executor, sim, node


def test_controller_answers_a_scan_with_a_twist(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode)
    first_step_answered(executor, sim, ctrl, spin)
    cmd = sim.cmds[0]
    assert math.isfinite(cmd.linear.x) and math.isfinite(cmd.angular.z)
    assert cmd.linear.x > 0.0 or cmd.angular.z != 0.0
    assert spin(executor, lambda: len(sim.records('uhlm/decision')) == 1)
    assert sim.records('uhlm/decision')[0]['mode'] == 'model'


@pytest.mark.parametrize('ranges', [[], [math.nan] * 12, [1.0] * 5, [-math.inf] * 3 + [2.0] * 9,
                                    [math.nan] * 360])
def test_bad_scans_never_crash_nor_publish_nan(ros_context, spin, ranges):
    # No award comes here: a short award_timeout lets each step go on without it.
    executor, sim, ctrl = make(ros_context, ControllerNode, award_timeout=0.1)
    goal_heard(executor, sim, ctrl, spin)
    sim.observe(1, (5.0, 5.0, 0.0), ranges=ranges, n=max(len(ranges), 1))
    sim.observe(2, (math.nan, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 2)
    for cmd in sim.cmds:
        assert math.isfinite(cmd.linear.x) and math.isfinite(cmd.angular.z)
    assert sim.cmds[1].linear.x == 0.0 and sim.cmds[1].angular.z == 0.0
    # and it still works afterwards
    sim.observe(3, (5.0, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 3)


def test_awards_pair_with_their_step_when_reordered(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode, award_timeout=0.0)
    goal_heard(executor, sim, ctrl, spin)
    sim.observe(1, (5.0, 5.0, 0.0), odom_first=True)
    assert spin(executor, lambda: len(sim.cmds) == 1)
    sim.observe(2, (5.1, 5.2, 0.3))
    assert spin(executor, lambda: len(sim.cmds) == 2)
    sim.award(2, -1)
    sim.award(1, 1)
    sim.award(1, 1)            # a duplicate teaches nothing
    sim.award(7, 1)            # an unknown step teaches nothing
    assert spin(executor, lambda: len(sim.records('uhlm/learned')) >= 2)
    spin(executor, lambda: False, timeout=0.3)
    learned = sim.records('uhlm/learned')
    assert len(learned) == 2
    by_key = {int(r['key']): r for r in learned}
    k1, k2 = 1 * DT_NS, 2 * DT_NS
    assert by_key[k1]['award'] == '1' and float(by_key[k1]['x']) == 5.0
    assert by_key[k2]['award'] == '-1' and float(by_key[k2]['x']) == pytest.approx(5.1)
    assert ctrl.learned_steps == 2


def _first_step_answered(ros_context, spin, **params):
    """A controller with a critic's award link, a goal and its first observation answered."""
    executor, sim, ctrl = make(ros_context, ControllerNode, **params)
    connected(executor, sim, ctrl, spin, topics=('/scan', '/odom', '/current_goal', '/award'))
    assert spin(executor, lambda: ctrl.count_publishers('/award') >= 1)
    first_step_answered(executor, sim, ctrl, spin)
    return executor, sim, ctrl


def test_controller_waits_for_the_previous_award_before_deciding(ros_context, spin):
    executor, sim, ctrl = _first_step_answered(ros_context, spin, award_timeout=5.0)
    sim.observe(2, (5.2, 5.0, 0.0))
    spin(executor, lambda: False, timeout=0.3)
    assert len(sim.cmds) == 1             # held: the award of step 1 is expected
    sim.award(1, 1)
    assert spin(executor, lambda: len(sim.cmds) == 2)
    assert ctrl.learned_steps == 1


def test_an_observation_published_again_is_answered_once(ros_context, spin):
    """The sim's lockstep_resend repeats an observation still waiting for its command: the
    controller, which has answered it, does not answer it again (a second command would be taken
    for the next step's): its ObservationPairer returns each observation once."""
    executor, sim, ctrl = make(ros_context, ControllerNode, award_timeout=0.0)
    first_step_answered(executor, sim, ctrl, spin)
    sim.observe(1, (5.0, 5.0, 0.0))
    spin(executor, lambda: False, timeout=0.3)
    assert len(sim.cmds) == 1 and ctrl.steps == 1
    sim.observe(2, (5.2, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 2)


def test_a_missing_award_costs_its_step_and_is_counted(ros_context, spin):
    """No award for step 1 within award_timeout: step 2 is answered without it, the decision is
    counted (diagnostics' award_timeouts; a warning in the log) and nothing is learned."""
    executor, sim, ctrl = _first_step_answered(ros_context, spin, award_timeout=0.3)
    assert ctrl.award_timeouts == 0
    sim.observe(2, (5.2, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 2, timeout=5.0)
    assert ctrl.award_timeouts == 1 and ctrl.learned_steps == 0


def test_after_a_missing_award_no_step_waits_until_an_award_comes(ros_context, spin):
    """A writer on award that sends nothing (an idle tool, a critic that is gone) costs one
    award_timeout, not one per step: the next observations are answered at once; an award
    that arrives means a critic judges again, and the next step waits for its award."""
    import time
    executor, sim, ctrl = _first_step_answered(ros_context, spin, award_timeout=0.5)
    sim.observe(2, (5.2, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 2, timeout=5.0)
    assert ctrl.award_timeouts == 1
    for k in (3, 4):
        t0 = time.monotonic()
        sim.observe(k, (5.2 + 0.1 * k, 5.0, 0.0))
        assert spin(executor, lambda: len(sim.cmds) == k, timeout=5.0)
        assert time.monotonic() - t0 < 0.4, k           # not held for award_timeout
    assert ctrl.award_timeouts == 1 and ctrl.awards_silent
    sim.award(4, 1)                                     # the critic is back
    assert spin(executor, lambda: ctrl.learned_steps == 1)
    assert not ctrl.awards_silent
    sim.observe(5, (5.8, 5.0, 0.0))                     # step 4 is judged: answered
    assert spin(executor, lambda: len(sim.cmds) == 5)
    sim.observe(6, (5.9, 5.0, 0.0))
    spin(executor, lambda: False, timeout=0.2)
    assert len(sim.cmds) == 5                           # held for the award of step 5
    sim.award(5, 1)
    assert spin(executor, lambda: len(sim.cmds) == 6)
    assert ctrl.award_timeouts == 1 and ctrl.learned_steps == 2


def _first_observation_without_a_critic(ros_context, spin, startup_wait, hold):
    """A controller with startup_wait and no award writer, sent one observation: after
    ``hold`` seconds it has not answered."""
    executor, sim, ctrl = make(ros_context, ControllerNode, critic=False,
                               startup_wait=startup_wait)
    goal_heard(executor, sim, ctrl, spin)
    sim.observe(1, (5.0, 5.0, 0.0))
    spin(executor, lambda: False, timeout=hold)
    assert sim.cmds == []                  # held: no critic yet
    return executor, sim, ctrl


def test_start_gate_holds_the_first_observation_until_the_critic_matches(ros_context, spin):
    """startup_wait: no command while the award input has no writer; the critic's
    matched event releases the held observation (uhlm-graph's start-up gate)."""
    executor, sim, ctrl = _first_observation_without_a_critic(ros_context, spin, 30.0, 0.5)
    sim.observe(2, (5.0, 5.0, 0.0))        # a newer observation replaces the held one
    spin(executor, lambda: False, timeout=0.2)
    assert sim.cmds == []
    critic = Node('late_critic', context=ros_context[0])
    critic.create_publisher(Vector3Stamped, '/award', RELIABLE_50)
    executor.add_node(critic)
    try:
        assert spin(executor, lambda: len(sim.cmds) == 1, timeout=10.0)
        spin(executor, lambda: False, timeout=0.2)
        assert len(sim.cmds) == 1          # one answer, to the newest observation
        assert [int(r['key']) for r in sim.records('uhlm/decision')] == [2 * DT_NS]
        sim.observe(3, (5.1, 5.0, 0.0))    # open for good: the next one is answered at once
        assert spin(executor, lambda: len(sim.cmds) >= 2, timeout=5.0)
    finally:
        executor.remove_node(critic)
        critic.destroy_node()


def test_start_gate_gives_up_after_startup_wait(ros_context, spin):
    executor, sim, ctrl = _first_observation_without_a_critic(ros_context, spin, 0.4, 0.15)
    assert spin(executor, lambda: len(sim.cmds) == 1, timeout=5.0)    # without a critic
    cmd = sim.cmds[0]
    assert math.isfinite(cmd.linear.x) and math.isfinite(cmd.angular.z)


def test_stale_input_stops_the_robot(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode, input_timeout=0.2)
    first_step_answered(executor, sim, ctrl, spin)
    assert spin(executor, lambda: len(sim.cmds) == 2, timeout=3.0)
    assert sim.cmds[1].linear.x == 0.0 and sim.cmds[1].angular.z == 0.0
    assert ctrl.stale


def test_no_stale_stop_with_input_timeout_0(ros_context, spin):
    """input_timeout 0 (uhlm-graph's lockstep): no stop command when inputs pause (in lockstep
    it would be taken for the next step's command)."""
    executor, sim, ctrl = make(ros_context, ControllerNode, input_timeout=0.0)
    first_step_answered(executor, sim, ctrl, spin)
    spin(executor, lambda: False, timeout=1.0)
    assert len(sim.cmds) == 1 and not ctrl.stale


def test_uhlm_graph_sets_the_lockstep_waits_in_lockstep_only():
    import argparse
    from uhlm_ros.graph.cli import build_params
    base = dict(world='one_obstacle', seed=0, rtf=10.0, episodes=1, learner='rnn_rl',
                overrides=[])
    lock = build_params(argparse.Namespace(mode='lockstep', **base), '/tmp/m.npz')
    real = build_params(argparse.Namespace(mode='realtime', **base), '/tmp/m.npz')
    assert lock['controller_node']['ros__parameters']['input_timeout'] == 0.0
    assert 'input_timeout' not in real['controller_node']['ros__parameters']
    # and the loop's wall-clock waits get room: the command wait beyond the award wait
    assert lock['controller_node']['ros__parameters']['award_timeout'] == 5.0
    assert lock['sim_node']['ros__parameters']['lockstep_timeout'] == 10.0
    assert 'award_timeout' not in real['controller_node']['ros__parameters']


def test_invalid_parameter_is_refused_and_node_keeps_running(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode)
    result = ctrl.set_parameters([Parameter('obstacle_near', value=-1.0)])[0]
    assert not result.successful and 'obstacle_near' in result.reason
    result = ctrl.set_parameters([Parameter('obstacle_near', value=5.0)])[0]
    assert not result.successful                  # above obstacle_far
    result = ctrl.set_parameters([Parameter('obstacle_near', value=0.5)])[0]
    assert result.successful and ctrl.agent.config.policy.obstacle_near == 0.5


def test_the_critic_judges_an_observation_published_again_once(ros_context, spin):
    """A repeated observation (the sim's lockstep_resend) is not judged again: no second award
    for the step before it (a rule step's award would count twice in a semi-MDP transition): the
    pairer returns each observation once."""
    executor, sim, critic = make(ros_context, CriticNode)
    goal_heard(executor, sim, critic, spin, goal=(10.0, 0.0))
    blocked = np.full(12, 1.0)
    sim.observe(1, (0.0, 0.0, 0.0), blocked)
    sim.observe(2, (0.25, 0.0, 0.0), blocked)
    assert spin(executor, lambda: len(sim.awards) == 1)
    sim.observe(2, (0.25, 0.0, 0.0), blocked)      # the same observation again
    spin(executor, lambda: False, timeout=0.3)
    assert len(sim.awards) == 1
    sim.observe(3, (0.5, 0.0, 0.0), blocked)
    assert spin(executor, lambda: len(sim.awards) == 2)
    assert [stamp_key(a.header.stamp) for a in sim.awards] == [1 * DT_NS, 2 * DT_NS]


def test_critic_award_signs(ros_context, spin):
    executor, sim, critic = make(ros_context, CriticNode)
    goal_heard(executor, sim, critic, spin, goal=(10.0, 0.0))
    blocked = np.full(12, 1.0)                 # the target is never visible
    sim.observe(1, (0.0, 0.0, 0.0), blocked)
    sim.observe(2, (0.25, 0.0, 0.0), blocked)  # closer: +1 for step 1
    sim.observe(3, (0.0, 0.0, 0.0), blocked)   # farther: -1 for step 2
    sim.observe(4, (0.0, 0.0, math.pi))        # no move, target visible: +1 for step 3
    assert spin(executor, lambda: len(sim.awards) == 3)
    got = [(stamp_key(a.header.stamp), a.vector.x) for a in sim.awards]
    assert got == [(1 * DT_NS, 1.0), (2 * DT_NS, -1.0), (3 * DT_NS, 1.0)]
    assert sim.awards[2].vector.z == 1.0 and sim.awards[1].vector.z == 0.0
    assert sim.awards[0].vector.y == pytest.approx(0.25)


def test_critic_start_gate_holds_its_first_awards_until_its_readers_match(ros_context, spin):
    """startup_wait: awards judged before award has startup_award_readers readers are held,
    in order, and all sent once the last reader matches; later ones go out at once."""
    executor, sim, critic = make(ros_context, CriticNode, startup_wait=30.0,
                                 startup_award_readers=2)
    goal_heard(executor, sim, critic, spin, goal=(10.0, 0.0))
    blocked = np.full(12, 1.0)
    sim.observe(1, (0.0, 0.0, 0.0), blocked)
    sim.observe(2, (0.25, 0.0, 0.0), blocked)
    sim.observe(3, (0.0, 0.0, 0.0), blocked)
    spin(executor, lambda: False, timeout=0.5)
    assert sim.awards == []                 # one reader (the fake sim) of the two
    late = []
    monitor = Node('late_monitor', context=ros_context[0])
    monitor.create_subscription(Vector3Stamped, '/award', late.append, RELIABLE_50)
    executor.add_node(monitor)
    try:
        assert spin(executor, lambda: len(sim.awards) == 2 and len(late) == 2, timeout=10.0)
        for heard in (sim.awards, late):
            assert [(stamp_key(a.header.stamp), a.vector.x) for a in heard] == \
                [(1 * DT_NS, 1.0), (2 * DT_NS, -1.0)]
        sim.observe(4, (0.25, 0.0, 0.0), blocked)
        assert spin(executor, lambda: len(sim.awards) == 3 and len(late) == 3, timeout=5.0)
    finally:
        executor.remove_node(monitor)
        monitor.destroy_node()


def test_the_critic_offers_award_once_it_hears_scan_and_odom(ros_context, spin):
    """award and award_components appear only when scan and odom have each matched a writer
    on the critic's own side: whoever waits for an award writer (uhlm-graph, before it
    un-pauses the sim) then knows the critic will hear the first observation."""
    ctx, executor = ros_context
    critic = CriticNode(context=ctx)
    probe = Node('probe', context=ctx)
    executor.add_node(critic)
    executor.add_node(probe)
    spin(executor, lambda: False, timeout=1.0)
    assert probe.count_publishers('/award') == 0 and critic.pub is None
    probe.create_publisher(LaserScan, '/scan', 10)
    assert spin(executor, lambda: critic.scan_sub.get_publisher_count() == 1, timeout=10.0)
    spin(executor, lambda: False, timeout=0.5)
    assert critic.pub is None and probe.count_publishers('/award') == 0     # no odom yet
    probe.create_publisher(Odometry, '/odom', RELIABLE_10)
    assert spin(executor, lambda: probe.count_publishers('/award') == 1 and
                probe.count_publishers('/award_components') == 1, timeout=10.0)
    assert critic.odom_sub.get_publisher_count() == 1


def test_diagnostics_name_the_robot_by_the_nodes_fully_qualified_name(ros_context, spin):
    """Two namespaced controllers on one domain publish /diagnostics statuses that can be told
    apart: each name starts with the node's fully qualified name."""
    ctx, executor = ros_context
    heard = []
    probe = Node('diag_probe', context=ctx)
    probe.create_subscription(DiagnosticArray, '/diagnostics', heard.append, RELIABLE_50)
    nodes = [ControllerNode(context=ctx, namespace=ns) for ns in ('robot1', 'robot2')]
    for n in [probe] + nodes:
        executor.add_node(n)
    names = lambda: {st.name for msg in heard for st in msg.status}     # noqa: E731
    assert spin(executor, lambda: {'/robot1/controller_node: rnn_rl',
                                   '/robot2/controller_node: rnn_rl'} <= names(), timeout=10.0), \
        names()


def test_save_kill_restart_resumes_clusters(ros_context, spin, tmp_path):
    path = str(tmp_path / 'model.npz')
    # the paper's model, named: its clusters are what this test follows; the simple rules:
    # every step of this static scene is a model step (the boundary rules refuse a 180-degree
    # turn in the band, and this test is about saving, not rules)
    executor, sim, ctrl = make(ros_context, ControllerNode, model_file=path, award_timeout=0.0,
                               rules='simple', learner='mlp_art_rl')
    goal_heard(executor, sim, ctrl, spin)
    for k in range(1, 6):
        sim.observe(k, (5.0 + 0.1 * k, 5.0, 0.2 * k))
        assert spin(executor, lambda: len(sim.cmds) == k)
        sim.award(k, 1 if k % 2 else -1)
        assert spin(executor, lambda: ctrl.learned_steps == k)
    clusters = ctrl.learner.n_clusters
    centers = np.array(ctrl.learner.model.cluster_centers_)
    assert clusters >= 1
    client = sim.create_client(Trigger, '/controller_node/save_model')
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(Trigger.Request())
    assert spin(executor, future.done)
    assert future.result().success and os.path.exists(path)
    executor.remove_node(ctrl)
    ctrl.destroy_node()
    ctx, _ = ros_context
    again = ControllerNode(context=ctx, parameter_overrides=[Parameter('model_file', value=path),
                                                             Parameter('learner',
                                                                       value='mlp_art_rl')])
    executor.add_node(again)
    assert again.learner.n_clusters == clusters
    # loaded from the file, not recomputed: the very same numbers
    np.testing.assert_array_equal(np.array(again.learner.model.cluster_centers_), centers)


def test_episode_gap_in_stamps_drops_records_and_critic_skips_it(ros_context, spin):
    """The sim leaves an extra period between episodes: no award pairs across it."""
    ctx, executor = ros_context
    ctrl = ControllerNode(context=ctx, parameter_overrides=[
        Parameter('award_timeout', value=5.0)])
    critic = CriticNode(context=ctx)
    sim = FakeSim(ctx)
    for n in (ctrl, critic, sim):
        executor.add_node(n)
    assert spin(executor, lambda: sim.count_subscribers('/scan') >= 2 and
                ctrl.count_publishers('/award') >= 1)
    sim.goal(6.0, 5.0)
    assert spin(executor, lambda: ctrl.goal is not None and critic.goal is not None)
    sim.observe(1, (5.0, 5.0, 0.0))                  # model zone: a record waits for step 1
    assert spin(executor, lambda: len(sim.cmds) == 1)
    assert ctrl.agent.expects_award(1 * DT_NS)
    sim.observe(3, (2.0, 2.0, 0.0))                  # two periods later: a new episode
    # answered at once (nothing to wait for), and the critic judged nothing across the gap
    assert spin(executor, lambda: len(sim.cmds) == 2, timeout=2.0)
    spin(executor, lambda: False, timeout=0.3)
    assert sim.awards == [] and ctrl.learned_steps == 0
    assert not ctrl.agent.expects_award(1 * DT_NS)
    sim.observe(4, (2.2, 2.0, 0.0))                  # one period: judged again
    assert spin(executor, lambda: len(sim.awards) == 1)
    assert stamp_key(sim.awards[0].header.stamp) == 3 * DT_NS


def test_a_corrupt_model_file_is_refused_and_left_untouched(ros_context, tmp_path):
    ctx, _ = ros_context
    path = tmp_path / 'model.npz'
    path.write_bytes(b'PK\x03\x04 not really a zip')
    before = path.read_bytes()
    with pytest.raises(ValueError, match='model.npz'):
        ControllerNode(context=ctx, parameter_overrides=[Parameter('model_file',
                                                                   value=str(path))])
    assert path.read_bytes() == before


def test_controller_main_exits_with_a_reason_on_a_bad_model_file(tmp_path):
    import subprocess
    import sys
    path = tmp_path / 'model.npz'
    path.write_text('hello')
    proc = subprocess.run([sys.executable, '-m', 'uhlm_ros.nodes.controller_node', '--ros-args',
                           '-p', 'model_file:=%s' % path], capture_output=True, text=True,
                          timeout=60, env=dict(os.environ))
    assert proc.returncode == 2
    assert 'cannot start' in proc.stderr and 'model.npz' in proc.stderr
    assert path.read_text() == 'hello'


def test_a_late_reader_of_the_records_gets_a_recent_one_not_the_oldest(ros_context, spin):
    """What `ros2 topic echo uhlm/steps --once` sees: records are volatile, so a reader that
    joins after steps 1-3 first gets step 4's record, not step 1's from a latched history."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    executor, sim, ctrl = make(ros_context, ControllerNode, award_timeout=0.0)
    observe_steps(executor, sim, ctrl, spin, 3)
    late = []
    # like `ros2 topic echo`: the reader asks for all the durability the writer offers
    reader = sim.create_subscription(
        DiagnosticArray, '/uhlm/steps', late.append,
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL
                   if ctrl.step_pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                   else DurabilityPolicy.VOLATILE))
    assert spin(executor, lambda: reader.get_publisher_count() >= 1)
    spin(executor, lambda: False, timeout=0.3)
    sim.observe(4, (5.4, 5.0, 0.0))
    assert spin(executor, lambda: late)
    assert stamp_key(late[0].header.stamp) == 4 * DT_NS


def _episode_event(k, event):
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * DT_NS, 1_000_000_000)
    msg.status = [DiagnosticStatus(name='episode', message=event)]
    return msg


def test_critic_pairs_goal_and_collision_events_by_stamp(ros_context, spin):
    """An event before its observation is merged; one after it is a supplement (same stamp)."""
    executor, sim, critic = make(ros_context, CriticNode, goal_award=10.0,
                                 collision_award=-2.0)
    episode_pub = sim.create_publisher(DiagnosticArray, '/episode', RELIABLE_50)
    collision_pub = sim.create_publisher(PointStamped, '/collision', RELIABLE_10)
    connected(executor, sim, critic, spin)
    assert spin(executor, lambda: sim.count_subscribers('/episode') >= 1 and
                sim.count_subscribers('/collision') >= 1)
    sim.goal(10.0, 0.0)
    assert spin(executor, lambda: critic.goal is not None)
    blocked = np.full(12, 1.0)
    sim.observe(1, (0.0, 0.0, 0.0), blocked)
    contact = PointStamped()
    contact.header.stamp.sec, contact.header.stamp.nanosec = divmod(2 * DT_NS, 1_000_000_000)
    collision_pub.publish(contact)                 # a contact in step 1, stamped 2
    assert spin(executor, lambda: 2 * DT_NS in critic.events._events)
    sim.observe(2, (0.25, 0.0, 0.0), blocked)      # judged with the contact merged
    assert spin(executor, lambda: len(sim.awards) == 1)
    sim.observe(3, (0.5, 0.0, 0.0), blocked)       # the terminal observation (stamp 3)...
    assert spin(executor, lambda: len(sim.awards) == 2)
    episode_pub.publish(_episode_event(3, 'goal'))  # ...whose /episode goal comes after it
    assert spin(executor, lambda: len(sim.awards) == 3)
    got = [(stamp_key(a.header.stamp), a.vector.x) for a in sim.awards]
    assert got == [(1 * DT_NS, -1.0), (2 * DT_NS, 1.0), (2 * DT_NS, 10.0)]


def test_map_memory_is_shown_as_points_and_grows_at_an_episode_end(ros_context, spin, tmp_path):
    """The map memory on uhlm/cluster_markers: a loaded memory at start, the episode's marks
    added at the episode gap, and saved beside the learner's state."""
    from uhlm_ros import learners
    from uhlm_ros.navigation.map_memory import MapMemory, memory_arrays, read_memory
    from visualization_msgs.msg import MarkerArray
    path = str(tmp_path / 'memory.npz')
    start = MapMemory()
    start.learn(np.array([[1.0, 1.0], [1.0, 2.0], [1.0, 3.0]]))
    learners.make('uhlm').save(path, memory_arrays(start))
    executor, sim, ctrl = make(ros_context, ControllerNode, model_file=path, learner='uhlm',
                               award_timeout=0.0, map_memory=True)
    shown = []
    sim.create_subscription(MarkerArray, '/uhlm/cluster_markers', shown.append, LATCHED_1)

    def memory():
        marks = [m for a in shown[-1:] for m in a.markers if m.ns == 'uhlm_map_memory']
        return len(marks[0].points) if marks else 0
    assert spin(executor, lambda: memory() == 3)
    connected(executor, sim, ctrl, spin)
    sim.goal(8.0, 5.0)
    assert spin(executor, lambda: ctrl.goal is not None)
    walls = np.full(12, 3.0)              # every beam returns at 3 m: 12 marks per step
    for k in (1, 2):
        sim.observe(k, (5.0, 5.0, 0.0), ranges=walls)
        assert spin(executor, lambda: len(sim.cmds) == k)
    sim.observe(5, (5.0, 5.0, 0.0), ranges=walls)      # a gap: the episode has ended
    assert spin(executor, lambda: memory() >= 3 + 12)
    assert ctrl.agent.memory.n_points_ == memory()
    assert ctrl.save_model()[0]
    saved = MapMemory()
    assert read_memory(path, saved) == memory()
