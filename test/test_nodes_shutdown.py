"""Node executables as a user starts them: --help, one-line refusals of bad start-up parameters,
and clean shutdown on SIGINT / SIGTERM, repeated (every try: exit 0, no traceback, the model
saved).

UHLM_SHUTDOWN_TRIES sets the repetitions (conftest.SHUTDOWN_TRIES: 4 in `make test`, 20 in
`make stress`); the tries run a few at a time.
"""
from concurrent.futures import ThreadPoolExecutor
import os
import random
import signal
import subprocess
import time

import pytest

from conftest import executable, SHUTDOWN_TRIES

pytestmark = [pytest.mark.multiprocess]

NODES = ('sim_node', 'critic_node', 'controller_node')
TRIES = SHUTDOWN_TRIES
PARALLEL = 4


def _exe(name):
    return executable(name)           # `ros2 run uhlm_ros NAME`, either layout


@pytest.mark.parametrize('name', NODES)
def test_help_lists_the_parameters_and_exits_0(name):
    proc = subprocess.run([_exe(name), '--help'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'usage: ros2 run uhlm_ros %s' % name in proc.stdout
    expected = {'sim_node': ('range_max', 'n_beams', 'lockstep_timeout'),
                'critic_node': ('visibility', 'max_step_distance'),
                # the default learner's own parameters are listed too (rnn_rl: n_hidden)
                'controller_node': ('epsilon', 'n_hidden', 'award_timeout')}[name]
    for param in expected:
        assert '\n  %s ' % param in proc.stdout, param
    assert 'running' not in proc.stdout + proc.stderr          # it did not start


@pytest.mark.parametrize('name,param,expect', [
    ('sim_node', 'range_max:=8', 'range_max must be a double'),
    ('sim_node', 'n_beams:=0', 'n_beams out of range [1, 4096], got 0'),
    ('sim_node', 'world:=no_such_world', 'no_such_world'),
    ('controller_node', 'epsilon:=1.5', 'epsilon out of range [0, 1], got 1.5'),
    # `hidden` belongs to the MLP learners (the default rnn_rl has n_hidden)
    ('controller_node', 'learner:=mlp_art_rl hidden:=[]',
     'hidden must be a non-empty list of integers'),
    ('controller_node', 'learner:=mlp_art_rl hidden:=[100000000]', 'hidden must be <= 1024'),
    ('controller_node', 'n_hidden:=100000000', 'n_hidden'),
    ('controller_node', 'seed:=abc', 'seed must be an integer'),
    ('critic_node', 'visibility:=sometimes', 'visibility must be one of'),
    ('controller_node', 'model_file:=/nonexistent/dir/model.npz',
     'model_file: folder /nonexistent/dir does not exist'),
])
def test_a_bad_start_up_parameter_is_one_line_and_exit_2(name, param, expect):
    line = _refusal(name, [a for p in param.split() for a in ('-p', p)])
    assert expect in line, line


@pytest.mark.parametrize('name', NODES)
def test_ros_args_rcl_cannot_parse_are_one_line_and_exit_2(name):
    """rcl logs its own '[ERROR] [rcl]: Failed to parse global arguments' before rclpy.init
    raises (a YAML mapping as a value; found by the long -p fuzz): still one line."""
    line = _refusal(name, ['-p', 'seed:={a: 1}'])
    assert "Couldn't parse parameter override rule" in line, line


def _refusal(name, ros_args):
    """Start ``name`` with ``ros_args``: it must refuse to start (exit 2, no traceback, one
    stderr line '[name] cannot start: ...'); return that line."""
    proc = subprocess.run([_exe(name), '--ros-args'] + ros_args, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'Traceback' not in proc.stderr + proc.stdout, proc.stderr
    assert lines[0].startswith('[%s] cannot start: ' % name), lines
    return lines[0]


def _one_try(name, sig, tmp, i):
    """Start ``name``, signal it once it runs (at a random moment), return what happened."""
    model = os.path.join(str(tmp), '%s-%s-%d.npz' % (name, sig, i))
    args = {'sim_node': ['-p', 'mode:=realtime', '-p', 'real_time_factor:=200.0'],
            'critic_node': [],
            'controller_node': ['-p', 'model_file:=%s' % model]}[name]
    proc = subprocess.Popen([_exe(name), '--ros-args'] + args, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            env=dict(os.environ))
    out = []
    deadline = time.monotonic() + 60
    for line in proc.stdout:                      # wait for the node to say it runs
        out.append(line)
        if 'running (SIGINT or SIGTERM' in line or time.monotonic() > deadline:
            break
    time.sleep(random.Random(i).uniform(0.0, 0.4))
    proc.send_signal(getattr(signal, sig))
    try:
        rest, _ = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        # Hung: its stacks (sim_node.run registers faulthandler on SIGUSR1) go into the report.
        proc.send_signal(signal.SIGUSR1)
        time.sleep(2.0)
        proc.kill()
        rest, _ = proc.communicate()
        rest += '\n[test] no exit within 60 s of the signal; stacks above (SIGUSR1), then killed'
    text = ''.join(out) + rest
    return proc.returncode, text, os.path.isfile(model)


@pytest.mark.slow
@pytest.mark.repeats
@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('name', NODES)
def test_repeated_signals_always_stop_a_node_cleanly(name, sig, tmp_path):
    with ThreadPoolExecutor(PARALLEL) as pool:
        results = list(pool.map(lambda i: _one_try(name, sig, tmp_path, i), range(TRIES)))
    bad = [(code, text) for code, text, _ in results if code != 0 or 'Traceback' in text]
    assert not bad, '%d/%d tries failed; first:\n%s' % (len(bad), TRIES, bad[0])
    if name == 'controller_node':                 # the model is saved every time
        assert all(saved for _, _, saved in results)
        assert all('saved' in text for _, text, _ in results)


_PROBE = '''
from rclpy.node import Node
from sim_node.run import run_node


def last_words(node):
    node.get_logger().info('last words before destroy')
    print('printed before destroy')


run_node(lambda: Node('exit_probe'), 'exit_probe', before_destroy=last_words)
'''


@pytest.mark.parametrize('stream', ['stderr', 'stdout'])
def test_a_clean_stop_keeps_the_last_log_lines(stream, tmp_path):
    """run_node ends with os._exit after a clean stop: what before_destroy logged (rcutils, on
    stderr or RCUTILS_LOGGING_USE_STDOUT's stdout, written to files, and the ROS log file) and
    printed must still be there."""
    import sys
    script = tmp_path / 'exit_probe.py'
    script.write_text(_PROBE)
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path / 'log'))
    env.pop('RCUTILS_LOGGING_USE_STDOUT', None)
    if stream == 'stdout':
        env['RCUTILS_LOGGING_USE_STDOUT'] = '1'
    with open(tmp_path / 'out', 'w') as out, open(tmp_path / 'err', 'w') as err:
        proc = subprocess.Popen([sys.executable, str(script)], stdout=out, stderr=err, env=env)
        try:
            deadline = time.monotonic() + 60
            while 'running (SIGINT' not in (tmp_path / stream.replace('std', '')).read_text():
                assert time.monotonic() < deadline and proc.poll() is None, 'did not start'
                time.sleep(0.05)
        finally:
            proc.send_signal(signal.SIGINT)
            code = proc.wait(timeout=30)
    text = {name: (tmp_path / name).read_text() for name in ('out', 'err')}
    assert code == 0, text
    logged = text[stream.replace('std', '')]
    assert 'last words before destroy' in logged, text
    assert 'printed before destroy' in text['out'], text
    files = [p for p in (tmp_path / 'log').rglob('*.log')]
    assert any('last words before destroy' in p.read_text() for p in files), files


def test_sigusr1_prints_the_stacks_and_the_node_runs_on():
    """`kill -USR1 PID` on a node that seems hung prints every thread's stack; the node goes on
    and still stops cleanly (exit 0) on SIGINT."""
    proc = subprocess.Popen([_exe('critic_node')], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    seen = []
    try:
        for line in proc.stdout:
            seen.append(line)
            if 'running (SIGINT or SIGTERM' in line:
                break
        proc.send_signal(signal.SIGUSR1)
        time.sleep(1.5)
        if proc.poll() is not None:                # it must run on: say what it printed
            rest, _ = proc.communicate(timeout=10)
            raise AssertionError('the node exited with %r after SIGUSR1; its output:\n%s'
                                 % (proc.returncode, ''.join(seen) + rest))
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, rest
    assert 'Traceback' not in rest
    # every thread: at least the main one (in run_node) and the executor's (in _spin)
    threads = [ln for ln in rest.splitlines() if ln.startswith(('Thread 0x', 'Current thread'))]
    assert len(threads) >= 2 and ' in _spin' in rest and ' in run_node' in rest, rest
