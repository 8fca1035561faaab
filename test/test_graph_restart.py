"""A sim restart resumes the lockstep loop at full rate while an extra idle writer (a
``ros2 topic pub`` that has not published yet, a second tool) sits on ``award`` and
``current_goal``: the pairing and the start gates do not depend on who else is on a topic."""
import os
import signal
import time

import pytest
import yaml

from uhlm_ros.graph.cli import build_params, parse_args
from uhlm_ros.graph.supervision import GraphLayout, node_environment, NodeProcesses

pytestmark = [pytest.mark.multiprocess, pytest.mark.slow]

WINDOW = 1.5        # wall seconds each rate is measured over (the bound is 10 steps/s)


def _rate(monitor, seconds):
    before = len(monitor.decisions)
    monitor.spin_for(seconds)
    return (len(monitor.decisions) - before) / seconds


def test_a_sim_restart_resumes_at_full_rate_beside_idle_writers(tmp_path):
    from geometry_msgs.msg import PoseStamped, Vector3Stamped
    import rclpy

    from sim_node.qos import LATCHED_1, RECORDS
    from uhlm_ros.graph.monitor import GraphMonitor
    domain = int(os.environ['ROS_DOMAIN_ID']) + 2
    args = parse_args(['--episodes', '1000', '--out', str(tmp_path), '--no-bag',
                       '--set', 'sim_node.episode_timeout=30.0'])
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump(build_params(args, str(tmp_path / 'model.npz'),
                                                  GraphLayout())))
    procs = NodeProcesses(str(tmp_path), str(params), node_environment(domain), GraphLayout())
    monitor = GraphMonitor(domain_id=domain)
    # The outsider: a node of its own with writers that never publish, of the QoS the
    # graph's readers take (so they match and count), there before the graph starts.
    probe = rclpy.create_node('idle_probe', context=monitor.context)
    monitor.executor.add_node(probe)
    probe.create_publisher(Vector3Stamped, 'award', RECORDS)
    probe.create_publisher(PoseStamped, 'current_goal', LATCHED_1)
    procs.start()
    try:
        assert monitor.wait_until_ready(60.0, pending=procs.not_running) == []
        assert monitor.set_paused(False)
        before = _rate(monitor, WINDOW)
        sim = procs.procs['sim_node']
        os.killpg(sim.pid, signal.SIGINT)
        assert sim.wait(timeout=30) == 0
        procs.restart('sim_node', 1)           # a new sim process: its time starts at 0 again
        assert monitor.wait_until_ready(60.0, pending=procs.not_running) == []
        restarted = time.monotonic()
        assert monitor.set_paused(False)       # it starts paused, as the params file says
        after = _rate(monitor, WINDOW)
    finally:
        probe.destroy_node()
        monitor.close()
        codes = procs.stop()
    log = (tmp_path / 'logs' / 'controller_node.log').read_text()
    assert 'stamps jumped back' in log                      # it was a restart of the time base
    # Full rate: a loop that waits award_timeout (5 s) for an award that never comes makes
    # less than one decision a second, while the loop runs at 100-300 steps/s here; the rates
    # of a loaded host vary by 3x between windows (a fresh-clone CI run: 259 before, 89 after).
    # The bounds sit a decade from both.
    assert before > 10.0, (before, log[-3000:])
    assert after > max(10.0, 0.1 * before), (before, after, restarted, log[-3000:])
    assert set(codes.values()) == {0}, codes
