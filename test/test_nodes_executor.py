"""The executor switch (sim_node.executors): what rclpy's EventsExecutor lacks, found here and
worked round in Spinner only, and each node run and stopped with either executor."""
from concurrent.futures import ThreadPoolExecutor
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import executable
from sim_node.executors import create_executor, EVENTS_SPIN_S, EXECUTORS

NODES = ('sim_node', 'critic_node', 'controller_node')


def _probe(code, timeout=20):
    """Run ``code`` in a fresh interpreter (a hang cannot take the test run with it)."""
    proc = subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ))
    return proc.returncode, proc.stdout + proc.stderr


_SETUP = '''
    import threading, time
    import rclpy
    from rclpy.experimental import EventsExecutor
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    ex = EventsExecutor(context=ctx)
    node = rclpy.create_node('probe', context=ctx)
    ex.add_node(node)
'''


def test_the_events_executor_refuses_guard_conditions():
    """Why Spinner.wake has no guard condition with 'events' (and the stop waits for the
    bounded spin_once instead)."""
    code, out = _probe(_SETUP + '''
    node.create_guard_condition(lambda: None)
    try:
        ex.spin_once(timeout_sec=0.1)
        print('spun')
    except RuntimeError as exc:
        print('refused:', exc)
    ''')
    assert code == 0, out
    assert 'refused: Guard conditions not supported' in out, out


@pytest.mark.parametrize('call', ['spin()', 'spin_once()'])
def test_the_events_executor_untimed_runs_no_timer_and_busy_waits(call):
    """Why Spinner never calls the EventsExecutor's spin() and always gives its spin_once a
    timeout: untimed, neither fires a 10 ms timer in 1 s (the lockstep and award timeouts never
    would), and spin() keeps a core busy meanwhile. Spinner's own bounded spin_once runs timers
    (test_a_stop_request_ends_an_idle_spin_within_its_bound)."""
    code, out = _probe(_SETUP + '''
    fired = []
    node.create_timer(0.01, lambda: fired.append(1))
    def work():
        while True:
            ex.%s
    threading.Thread(target=work, daemon=True).start()
    c0 = time.process_time()
    time.sleep(1.0)
    print('fired', len(fired), 'cpu %%.2f' %% (time.process_time() - c0), flush=True)
    import os
    os._exit(0)          # the untimed call would block for good
    ''' % call)
    assert code == 0, out
    line = [ln.split() for ln in out.splitlines() if ln.startswith('fired ')]
    assert line and line[0][1] == '0', out
    if call == 'spin()':
        assert float(line[0][3]) > 0.5, out          # busy, not waiting


@pytest.mark.parametrize('kind', EXECUTORS)
def test_a_stop_request_ends_an_idle_spin_within_its_bound(ros_context, kind):
    """Spinner.wake from another thread ends an idle spin_once: at once with 'single' (its guard
    condition), within EVENTS_SPIN_S with 'events'; timers still run with both."""
    import threading
    import rclpy
    ctx, _ = ros_context
    spinner = create_executor(kind, ctx)
    node = rclpy.create_node('spinner_probe', context=ctx)
    try:
        spinner.add_node(node)
        fired = []
        timer = node.create_timer(0.02, lambda: fired.append(1))
        t0 = time.monotonic()
        while len(fired) < 3 and time.monotonic() - t0 < 5.0:
            spinner.spin_once()
        assert len(fired) >= 3
        timer.cancel()
        threading.Timer(0.2, spinner.wake).start()
        t0 = time.monotonic()
        spinner.spin_once()
        waited = time.monotonic() - t0
        assert waited < (0.2 + 0.5 if kind == 'single' else EVENTS_SPIN_S + 0.5), waited
    finally:
        spinner.shutdown()
        node.destroy_node()


def test_a_bad_executor_is_one_line_and_exit_2():
    proc = subprocess.run([executable('critic_node'), '--executor', 'threads'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines == ["[critic_node] cannot start: --executor must be one of events|single, "
                     "got 'threads'"], proc.stderr


def _run_and_stop(name, kind, sig, tmp):
    model = os.path.join(str(tmp), '%s-%s-%s.npz' % (name, kind, sig))
    args = {'sim_node': ['-p', 'mode:=realtime', '-p', 'real_time_factor:=200.0'],
            'critic_node': [],
            'controller_node': ['-p', 'model_file:=%s' % model]}[name]
    proc = subprocess.Popen([executable(name), '--executor', kind, '--ros-args'] + args,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, env=dict(os.environ))
    out = []
    deadline = time.monotonic() + 60
    for line in proc.stdout:
        out.append(line)
        if 'running (SIGINT or SIGTERM' in line or time.monotonic() > deadline:
            break
    time.sleep(0.5)
    t0 = time.monotonic()
    proc.send_signal(getattr(signal, sig))
    try:
        rest, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        rest, _ = proc.communicate()
    return proc.returncode, ''.join(out) + rest, time.monotonic() - t0, os.path.isfile(model)


@pytest.mark.multiprocess
def test_each_node_runs_and_stops_cleanly_with_either_executor(tmp_path):
    """Every node x executor x signal once (the repeated-signal tests run the default)."""
    cases = [(n, k, s) for n in NODES for k in EXECUTORS for s in ('SIGINT', 'SIGTERM')]
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda c: _run_and_stop(*c, tmp_path), cases))
    for (name, kind, sig), (code, text, took, saved) in zip(cases, results):
        assert code == 0 and 'Traceback' not in text, (name, kind, sig, text)
        assert took < 5.0, (name, kind, sig, took)
        if name == 'controller_node':
            assert saved and 'saved' in text, (name, kind, sig, text)
