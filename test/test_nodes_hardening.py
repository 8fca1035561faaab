"""Issue 12 (node half), in-process: callbacks that never die, time jumps, oversized scans,
temporaries of interrupted saves, a save at every episode end.
"""
import math
import os

from geometry_msgs.msg import Twist
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from test_nodes_learning import connected, DT_NS, make

from uhlm_ros.navigation.wire import stamp_key
from uhlm_ros.nodes.controller_node import ControllerNode
from uhlm_ros.nodes.critic_node import CriticNode

pytestmark = pytest.mark.ros
FAR_FUTURE_K = (2 ** 31 - 1) * 2          # stamp sec = 2^31 - 1


def _ready(executor, sim, node, spin, goal=(6.0, 5.0)):
    connected(executor, sim, node, spin)
    sim.goal(*goal)
    assert spin(executor, lambda: node.goal is not None)


def _observe(executor, sim, node, spin, k, pose, **kwargs):
    """One observation, spun until paired (scan and odom travel on two topics: a burst of
    observations around a jump may interleave so that the jump's partner clears the next)."""
    sim.observe(k, pose, **kwargs)
    assert spin(executor, lambda: node.pairer.last_key == k * DT_NS), (k, node.pairer.last_key)


def _zero(cmd):
    return cmd.linear.x == 0.0 and cmd.angular.z == 0.0


def test_a_negative_clock_is_dropped_and_the_controller_goes_on(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode, use_sim_time=True)
    clock_pub = sim.create_publisher(Clock, '/clock', 10)
    _ready(executor, sim, ctrl, spin)
    assert spin(executor, lambda: clock_pub.get_subscription_count() >= 1)
    for sec in (5, -1, -(2 ** 31), 7):
        msg = Clock()
        msg.clock.sec = sec
        clock_pub.publish(msg)
        spin(executor, lambda: False, timeout=0.1)   # would raise here without the guard
    sim.observe(1, (5.0, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 1)
    assert ctrl.get_clock().now().nanoseconds == 7 * 10 ** 9


@pytest.mark.parametrize('cls', [ControllerNode, CriticNode])
def test_a_sim_restart_resumes_at_the_first_observation(ros_context, spin, cls):
    """Sim time starts again at 0 under a running node: the first new observation counts."""
    executor, sim, node = make(ros_context, cls, award_timeout=0.0)
    _ready(executor, sim, node, spin, goal=(10.0, 0.0))
    for k in range(100, 106):
        _observe(executor, sim, node, spin, k, (0.1 * (k - 100), 0.0, 0.0))
    if cls is ControllerNode:
        assert spin(executor, lambda: node.steps == 6), (node.steps, node.pairer.last_key)
    else:
        assert spin(executor, lambda: len(sim.awards) == 5)
    _observe(executor, sim, node, spin, 0, (0.0, 0.0, 0.0))    # the restarted sim's first
    _observe(executor, sim, node, spin, 1, (0.1, 0.0, 0.0))
    if cls is ControllerNode:
        assert spin(executor, lambda: node.steps == 8)
        assert node.pairer.jumps == 1 and node.pairer.last_key == DT_NS
    else:
        assert spin(executor, lambda: len(sim.awards) == 6)
        assert stamp_key(sim.awards[-1].header.stamp) == 0


@pytest.mark.parametrize('cls', [ControllerNode, CriticNode])
def test_one_far_future_observation_does_not_deafen_the_node(ros_context, spin, cls):
    executor, sim, node = make(ros_context, cls, award_timeout=0.0)
    _ready(executor, sim, node, spin, goal=(10.0, 0.0))
    _observe(executor, sim, node, spin, 1, (0.0, 0.0, 0.0))
    _observe(executor, sim, node, spin, FAR_FUTURE_K, (0.0, 0.0, 0.0))
    for k in range(2, 6):
        _observe(executor, sim, node, spin, k, (0.1 * k, 0.0, 0.0))
    if cls is ControllerNode:           # (cmd_vel keeps only the latest: count decisions)
        assert spin(executor, lambda: node.steps == 6), (node.steps, node.pairer.last_key)
        assert all(math.isfinite(c.linear.x) and math.isfinite(c.angular.z) for c in sim.cmds)
    else:
        assert spin(executor, lambda: len(sim.awards) >= 3)
        assert all(math.isfinite(a.vector.y) for a in sim.awards)
    assert node.pairer.jumps == 2


def test_an_exception_in_a_callback_stops_the_robot_and_the_node_goes_on(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode, award_timeout=0.0)
    _ready(executor, sim, ctrl, spin)
    decide = ctrl.agent.decide

    def broken(*args, **kwargs):
        raise RuntimeError('injected')

    ctrl.agent.decide = broken
    sim.observe(1, (5.0, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 1)    # spin_once did not raise
    assert _zero(sim.cmds[0])
    ctrl.agent.decide = decide
    sim.observe(2, (5.0, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 2)
    assert not _zero(sim.cmds[1])


def test_an_exception_in_the_critic_forgets_the_step(ros_context, spin):
    executor, sim, critic = make(ros_context, CriticNode)
    _ready(executor, sim, critic, spin, goal=(10.0, 0.0))
    observe = critic.critic.observe
    critic.critic.observe = lambda *a: 1 / 0
    sim.observe(1, (0.0, 0.0, 0.0))
    sim.observe(2, (0.1, 0.0, 0.0))
    spin(executor, lambda: False, timeout=0.3)
    assert sim.awards == []
    critic.critic.observe = observe
    sim.observe(3, (0.2, 0.0, 0.0))
    sim.observe(4, (0.3, 0.0, 0.0))
    assert spin(executor, lambda: len(sim.awards) == 1)
    assert stamp_key(sim.awards[0].header.stamp) == 3 * DT_NS


def _oversized_first_then_two(ros_context, spin, cls, **oversized):
    """Observation 1 carries ``oversized``; 2 and 3 are normal: only 2 is answered, 3 paired."""
    executor, sim, node = make(ros_context, cls, award_timeout=0.0)
    _ready(executor, sim, node, spin, goal=(10.0, 0.0))
    sim.observe(1, (0.0, 0.0, 0.0), **oversized)
    sim.observe(2, (0.1, 0.0, 0.0))
    sim.observe(3, (0.2, 0.0, 0.0))
    if cls is ControllerNode:
        assert spin(executor, lambda: node.steps == 2)
    else:
        assert spin(executor, lambda: len(sim.awards) == 1)
        assert stamp_key(sim.awards[0].header.stamp) == 2 * DT_NS
    assert node.pairer.last_key == 3 * DT_NS
    return executor, node


@pytest.mark.parametrize('cls', [ControllerNode, CriticNode])
def test_an_oversized_scan_is_dropped_and_the_next_one_answered(ros_context, spin, cls):
    _oversized_first_then_two(ros_context, spin, cls, ranges=np.full(5000, 2.0), n=5000)


@pytest.mark.parametrize('cls', [ControllerNode, CriticNode])
def test_an_oversized_odometry_is_dropped_and_the_next_one_answered(ros_context, spin, cls):
    """A 100 kB frame id (any input longer than MAX_MESSAGE_BYTES) is dropped undecoded."""
    executor, node = _oversized_first_then_two(ros_context, spin, cls,
                                               child_frame='x' * 100_000)
    spin(executor, lambda: False, timeout=0.3)
    assert node.pairer.last_key == 3 * DT_NS and not node.pairer._odoms


def test_temporaries_of_interrupted_saves_are_removed_at_start(ros_context, tmp_path):
    ctx, executor = ros_context
    ours = tmp_path / '.model.npz.ab3_x9zq.tmp'
    others = [tmp_path / '.other.npz.ab3_x9zq.tmp', tmp_path / '.model.npz.keep.tmp',
              tmp_path / 'model.npz.ab3_x9zq.tmp']
    for f in [ours] + others:
        f.write_bytes(b'partial')
    node = ControllerNode(context=ctx, parameter_overrides=[
        Parameter('model_file', value=str(tmp_path / 'model.npz'))])
    executor.add_node(node)
    assert not ours.exists()
    assert all(f.exists() for f in others)


def test_a_model_file_in_a_folder_that_cannot_be_written_is_refused(ros_context, tmp_path):
    ctx, _ = ros_context
    with pytest.raises(ValueError, match='model_file: folder .* does not exist'):
        ControllerNode(context=ctx, parameter_overrides=[
            Parameter('model_file', value=str(tmp_path / 'no' / 'model.npz'))])
    if os.geteuid() != 0:
        locked = tmp_path / 'locked'
        locked.mkdir()
        locked.chmod(0o500)
        with pytest.raises(ValueError, match='not writable'):
            ControllerNode(context=ctx, parameter_overrides=[
                Parameter('model_file', value=str(locked / 'model.npz'))])


def test_the_model_is_saved_at_every_episode_end(ros_context, spin, tmp_path):
    path = tmp_path / 'model.npz'
    executor, sim, ctrl = make(ros_context, ControllerNode, model_file=str(path),
                               award_timeout=0.0, save_period=0.0)
    _ready(executor, sim, ctrl, spin)
    for k in range(1, 4):
        sim.observe(k, (5.0 + 0.1 * k, 5.0, 0.0))
        assert spin(executor, lambda: len(sim.cmds) == k)
        sim.award(k, 1)
        assert spin(executor, lambda: ctrl.learned_steps == k)
    assert not path.exists()
    sim.observe(6, (5.0, 5.0, 0.0))                     # the sim's gap: a new episode
    assert spin(executor, lambda: len(sim.cmds) == 4)
    assert path.exists()


def test_stale_input_is_followed_by_a_zero_twist_with_the_default_timeout(ros_context, spin):
    executor, sim, ctrl = make(ros_context, ControllerNode)
    _ready(executor, sim, ctrl, spin)
    sim.observe(1, (5.0, 5.0, 0.0))
    assert spin(executor, lambda: len(sim.cmds) == 1)
    assert not _zero(sim.cmds[0])
    assert spin(executor, lambda: len(sim.cmds) == 2, timeout=3.0)
    assert isinstance(sim.cmds[1], Twist) and _zero(sim.cmds[1]) and ctrl.stale
