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
