"""GraphMonitor.wait_until_ready's settle time, on a fake clock (no rclpy, no processes)."""
import pytest

from uhlm_ros.graph import monitor as monitor_module
from uhlm_ros.graph.monitor import GraphMonitor, SETTLE


class _FakeMonitor(GraphMonitor):
    """wait_until_ready's loop alone: missing() is non-empty for `ready_after` clock seconds and
    spin(s) advances the clock by only 0.01 s: a spin that finds work at once (a latched goal)
    returns early."""

    def __init__(self, clock, ready_after, cancel_at=None):    # no super(): no rclpy
        self.clock, self.ready_after, self.cancel_at = clock, ready_after, cancel_at
        self.cancelled = False
        self.spins = []

    def missing(self):
        return [] if self.clock[0] >= self.ready_after else ['scan: 0/1 publishers']

    def spin(self, seconds):
        self.spins.append(seconds)
        self.clock[0] += 0.01
        if self.cancel_at is not None and self.clock[0] >= self.cancel_at:
            self.cancelled = True


@pytest.fixture
def clock(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(monitor_module.time, 'monotonic', lambda: now[0])
    return now


@pytest.mark.parametrize('ready_after', [0.0, 4.0, 20.0])
def test_ready_returns_only_after_the_whole_settle_time(clock, ready_after):
    fake = _FakeMonitor(clock, 100.0 + ready_after)
    assert fake.wait_until_ready(timeout=60.0) == []
    ready_at = 100.0 + ready_after
    # the settle is waited for in full, whatever the spins return early for
    assert ready_at + SETTLE - 1e-9 <= clock[0] <= ready_at + SETTLE + 0.2


def test_a_cancel_during_the_settle_is_reported(clock):
    fake = _FakeMonitor(clock, 101.0, cancel_at=101.2)
    assert fake.wait_until_ready(timeout=60.0) == ['cancelled']


def test_never_ready_gives_what_is_missing_at_the_timeout(clock):
    fake = _FakeMonitor(clock, 1e9)
    assert fake.wait_until_ready(timeout=2.0) == ['scan: 0/1 publishers']


class _Key:
    def __init__(self, key, event='goal'):
        self.key, self.event = key, event


class _SettleMonitor(GraphMonitor):
    """settle()'s loop alone: every decision record is there (3 and 6 end episodes); the award
    of step 5, the last judged step of the run, arrives only at clock `award_at` (a loaded
    critic); spin(s) advances the clock by s."""
    decisions = awards = None        # plain attributes here, not the base's properties

    def __init__(self, clock, award_at):    # no super(): no rclpy
        self.clock, self.award_at = clock, award_at
        self.decisions = [_Key(k) for k in (1, 2, 3, 5, 6)]
        self.awards = [_Key(1), _Key(2)]

    def ended(self):
        return [_Key(3), _Key(6)]

    def spin(self, seconds):
        self.clock[0] += seconds
        if self.clock[0] >= self.award_at and len(self.awards) == 2:
            self.awards.append(_Key(5))


@pytest.mark.parametrize('late', [0.0, 1.5])
def test_settle_waits_for_the_award_of_the_last_step(clock, late):
    fake = _SettleMonitor(clock, 100.0 + late)
    fake.settle(timeout=5.0)
    assert [a.key for a in fake.awards] == [1, 2, 5]
    assert 100.0 + late <= clock[0] <= 100.0 + late + 0.3     # not the whole timeout


def test_settle_gives_up_at_its_timeout(clock):
    fake = _SettleMonitor(clock, 1e9)
    fake.settle(timeout=2.0)
    assert 102.0 <= clock[0] <= 102.3


def test_settle_does_not_wait_for_an_aborted_episodes_last_decision(clock):
    """An episode aborted because its controller died (uhlm-graph --respawn) may end at an
    observation nobody decided: settle() waits for the other ends only."""
    fake = _SettleMonitor(clock, 100.0)
    fake.ended = lambda: [_Key(3), _Key(6), _Key(9, 'aborted')]     # no decision of 9
    fake.settle(timeout=5.0)
    assert clock[0] <= 100.3                                        # not the whole timeout


def test_node_warnings_are_collected_from_the_logs(tmp_path):
    """NodeProcesses.warnings: each node's WARN/ERROR lines (the first ``limit``, then a count),
    nothing for a node that logged none, and it reads closed logs too (after stop())."""
    from uhlm_ros.graph.supervision import NodeProcesses
    procs = NodeProcesses.__new__(NodeProcesses)       # the log table alone, no processes
    procs.logs = {}
    for name, text in (('sim_node', '[INFO] [1.0] [sim_node]: running\n'
                                    + ''.join('[WARN] [%d.0] [sim_node]: no cmd_vel within '
                                              'lockstep_timeout 2 s: holding still\n' % i
                                              for i in range(12))),
                       ('critic_node', '[INFO] [1.0] [critic_node]: running\n'),
                       ('controller_node', '[ERROR] [2.0] [controller_node]: boom\n')):
        path = tmp_path / ('%s.log' % name)
        log = open(path, 'w')
        log.write(text)
        procs.logs[name] = (log, str(path))
    found = procs.warnings(limit=10)
    assert set(found) == {'sim_node', 'controller_node'}
    assert len(found['sim_node']) == 11 and found['sim_node'][-1] == '... 2 more'
    assert 'holding still' in found['sim_node'][0]
    assert found['controller_node'] == ['[ERROR] [2.0] [controller_node]: boom']
    for log, _ in procs.logs.values():
        log.close()
    assert procs.warnings(limit=10) == found


@pytest.mark.ros
def test_an_outsiders_writer_on_award_is_not_taken_for_the_critic():
    """missing() counts an endpoint of the loop only under its own node's name: an idle
    writer on award (a `ros2 topic pub`, a second tool) leaves the critic missing; a node
    named critic_node publishing award is what satisfies it."""
    import os
    import time

    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from sim_node.qos import RECORDS
    monitor = GraphMonitor(domain_id=int(os.environ['ROS_DOMAIN_ID']), node_name='ready_probe',
                           namespace='/outsider_test')
    nodes = []
    try:
        def node(name):
            n = rclpy.create_node(name, namespace='/outsider_test', context=monitor.context)
            monitor.executor.add_node(n)
            nodes.append(n)
            return n

        def critic_missing():
            return [m for m in monitor.missing()
                    if m.startswith('/outsider_test/award: no publisher of '
                                    '/outsider_test/critic_node')]
        node('idle_probe').create_publisher(Vector3Stamped, 'award', RECORDS)
        deadline = time.monotonic() + 10
        while monitor.node.count_publishers('/outsider_test/award') < 1:
            assert time.monotonic() < deadline
            monitor.spin(0.05)
        assert not any(m.startswith('/outsider_test/award: 0/1') for m in monitor.missing())
        assert critic_missing()                       # counted, but not the critic's
        node('critic_node').create_publisher(Vector3Stamped, 'award', RECORDS)
        while critic_missing():
            assert time.monotonic() < deadline
            monitor.spin(0.05)
    finally:
        for n in nodes:
            n.destroy_node()
        monitor.close()
