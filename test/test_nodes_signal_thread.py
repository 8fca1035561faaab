"""A signal that the kernel delivers to one of a node's DDS threads, not to its main thread,
still stops the node cleanly (an audit: a sim hung after SIGINT in 1 of 20 tries; with a
blocking join() in run_node the handler never ran when a DDS thread took the signal).

tgkill(2) aims the signal at one thread, so this is deterministic, unlike the repeated tries of
test_nodes_shutdown.py. Linux only.
"""
import ctypes
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import executable

pytestmark = [pytest.mark.multiprocess, pytest.mark.slow]


def _tgkill(pid, tid, sig):
    libc = ctypes.CDLL(None, use_errno=True)
    if hasattr(libc, 'tgkill'):
        return libc.tgkill(pid, tid, sig)
    return libc.syscall({'x86_64': 234, 'aarch64': 131}[os.uname().machine], pid, tid, sig)


def _dds_threads(pid):
    tids = []
    for tid in os.listdir('/proc/%d/task' % pid):
        try:
            with open('/proc/%d/task/%s/comm' % (pid, tid)) as f:
                if f.read().startswith('dds.'):
                    tids.append(int(tid))
        except OSError:
            pass
    return tids


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='tgkill and /proc are Linux')
@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('name', ['sim_node', 'critic_node', 'controller_node'])
def test_a_signal_taken_by_a_dds_thread_stops_the_node(name, sig, tmp_path):
    args = {'sim_node': ['-p', 'paused:=true'], 'critic_node': [],
            'controller_node': ['-p', 'model_file:=%s' % (tmp_path / 'm.npz')]}[name]
    proc = subprocess.Popen([executable(name), '--ros-args'] + args, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            env=dict(os.environ))
    out = []
    for line in proc.stdout:
        out.append(line)
        if 'running (SIGINT or SIGTERM' in line:
            break
    tids = _dds_threads(proc.pid)
    assert tids, 'no dds.* thread in %d: %s' % (proc.pid, ''.join(out))
    assert _tgkill(proc.pid, tids[0], getattr(signal, sig)) == 0
    try:
        rest, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        rest, _ = proc.communicate()
        pytest.fail('%s did not stop within 20 s of a %s taken by thread %d'
                    % (name, sig, tids[0]))
    text = ''.join(out) + rest
    assert proc.returncode == 0 and 'Traceback' not in text, text


STUCK_NODE = '''
import time
from rclpy.node import Node
from sim_node.run import run_node


class Stuck(Node):
    def __init__(self):
        super().__init__('stuck_node')
        self.timer = self.create_timer(0.05, self.tick)

    def tick(self):
        print('stuck in a callback', flush=True)
        time.sleep(1000)


run_node(Stuck, 'stuck_node')
'''


def test_a_callback_stuck_at_the_signal_does_not_keep_the_node_from_stopping(tmp_path):
    """The executor is given EXECUTOR_STOP_S to leave its callback; one stuck for good is
    abandoned (its stack logged) and the node still stops cleanly, well inside uhlm-graph's
    10 s grace."""
    script = tmp_path / 'stuck.py'
    script.write_text(STUCK_NODE)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        for line in proc.stdout:
            if 'stuck in a callback' in line:
                break
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, rest
    assert 'the executor did not stop within 3 s' in rest and ' in tick' in rest, rest
    assert 'Traceback' not in rest
    assert took < 9.0, took
