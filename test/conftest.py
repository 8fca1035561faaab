"""Test harness: DDS isolation per test process and an isolated rclpy Context per test.

Every pytest process gets its own ROS_DOMAIN_ID (set before rclpy is imported anywhere), stays on
localhost and uses UDP only (sim_node.dds_env: LOCALHOST alone would map /dev/shm), so no stale
/dev/shm segments survive a killed run.
"""
import os
import sys
import time

import pytest

from sim_node.dds_env import udp_localhost

# Set at import, before any test imports rclpy. UHLM_TEST_DOMAIN_ID pins it (for parallel agents).
# The graph tests use up to DOMAIN_SPAN ids above it, and Fast DDS refuses ids above 232 with an
# error about port numbers: refuse a pinned id that would run into that, in one line.
DOMAIN_SPAN = 6
_pinned = os.environ.get('UHLM_TEST_DOMAIN_ID', '').strip()
if _pinned and not (_pinned.isdigit() and int(_pinned) + DOMAIN_SPAN <= 232):
    raise pytest.UsageError('UHLM_TEST_DOMAIN_ID must be an integer 0..%d (the graph tests use '
                            'up to %d ids above it; Fast DDS refuses ids above 232), got %r'
                            % (232 - DOMAIN_SPAN, DOMAIN_SPAN, _pinned))
os.environ['ROS_DOMAIN_ID'] = _pinned or str(1 + os.getpid() % 100)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
os.environ.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
udp_localhost(os.environ)     # LOCALHOST would map /dev/shm anyway: see sim_node.dds_env
os.environ.setdefault('MPLBACKEND', 'Agg')

# Tries of each clean-shutdown case (every node and signal, and uhlm-graph per signal). The
# default is one round of each test's thread pool: 4 for the node tests, 2 for the graph test
# (2 workers; each try is a whole uhlm-graph run, one with the live view and one without);
# `make stress` runs the same tests (marker `repeats`) with UHLM_SHUTDOWN_TRIES=20 for both.
SHUTDOWN_TRIES = int(os.environ.get('UHLM_SHUTDOWN_TRIES', '4'))
GRAPH_SHUTDOWN_TRIES = int(os.environ.get('UHLM_SHUTDOWN_TRIES', '2'))


def package_prefix():
    """The install prefix of uhlm_ros that `ros2 run` would use, in either layout.

    The first prefix of AMENT_PREFIX_PATH that indexes uhlm_ros (a colcon workspace's
    install/uhlm_ros, as `colcon test` or a sourced setup.sh sets it), else sys.prefix (the venv
    of a pip install: `make test`). The same order as uhlm-graph's node lookup.
    """
    prefixes = os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) + [sys.prefix]
    for prefix in prefixes:
        if prefix and os.path.isfile(os.path.join(
                prefix, 'share', 'ament_index', 'resource_index', 'packages', 'uhlm_ros')):
            return prefix
    pytest.fail('uhlm_ros is installed in no prefix of AMENT_PREFIX_PATH nor in %s '
                '(make install)' % sys.prefix)


def executable(name):
    """<prefix>/lib/uhlm_ros/NAME, what `ros2 run uhlm_ros NAME` runs (see package_prefix)."""
    return os.path.join(package_prefix(), 'lib', 'uhlm_ros', name)


@pytest.fixture
def ros_context():
    """An isolated, initialised rclpy Context and the nodes' executor bound to it (the default,
    sim_node.executors.DEFAULT_EXECUTOR; UHLM_TEST_EXECUTOR=single|events picks one)."""
    rclpy = pytest.importorskip('rclpy')
    from sim_node.executors import create_executor, DEFAULT_EXECUTOR

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    executor = create_executor(os.environ.get('UHLM_TEST_EXECUTOR', DEFAULT_EXECUTOR), ctx)
    try:
        yield ctx, executor
    finally:
        nodes = list(executor.get_nodes())     # shutdown() forgets them
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, condition, timeout=5.0, step=0.02):
    """Spin `executor` until `condition()` is true or `timeout` seconds pass; return the result."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(condition())


@pytest.fixture(scope='session')
def graph_run(tmp_path_factory):
    """(process, run folder, world) of one two-episode uhlm-graph run on test_graph's TINY
    world, with its MCAP bag: the run folder that test_graph's and test_graph_bag's tests read,
    started once for both."""
    from test_graph import _run_graph
    return _run_graph(tmp_path_factory.mktemp('graph'), bag=True)


@pytest.fixture
def spin():
    """The spin_until helper as a fixture."""
    return spin_until
