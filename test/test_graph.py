"""Multi-process: uhlm-graph starts the three node processes, runs episodes, writes a run folder,
stops everything; its run agrees with the headless runner step for step (lockstep parity)."""
import csv
import json
import os
import subprocess
import time

import pytest

from conftest import executable, GRAPH_SHUTDOWN_TRIES
from uhlm_ros.experiments.headless import run_headless, RunConfig

pytestmark = [pytest.mark.multiprocess, pytest.mark.slow]

TINY = """\
name: tiny
size: [6.0, 6.0]
robot: {radius: 0.2, start: [1.0, 1.0, 0.0], start_jitter: [0.3, 0.3, 0.5]}
goal: {position: [5.0, 5.0], radius: 0.5}
obstacles:
  - {type: circle, center: [3.0, 3.2], radius: 0.7}
  - {type: box, center: [4.5, 2.0], size: [0.4, 1.5], angle: 0.2}
"""
GRAPH = executable('uhlm_graph')     # `ros2 run uhlm_ros uhlm_graph`, either layout


def _processes_mentioning(text):
    from uhlm_ros.graph.supervision import processes_mentioning
    return processes_mentioning(text)


def _run_graph(tmp_path, *extra, timeout=180, bag=False):
    """A two-episode uhlm-graph run on TINY; without its MCAP bag (--no-bag) unless ``bag``:
    recording every message costs the run time, and only the bag tests read it."""
    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    out = tmp_path / 'run'
    cmd = [GRAPH, '--world', str(world), '--episodes', '2', '--seed', '3', '--out', str(out),
           '--set', 'sim_node.episode_timeout=30.0', *extra] + ([] if bag else ['--no-bag'])
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ))
    return proc, out, world


def test_graph_runs_two_episodes_and_writes_a_complete_run(graph_run):
    proc, out, _ = graph_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert '2/2' in proc.stdout and 'run folder' in proc.stdout
    for name in ('steps.csv', 'episodes.csv', 'summary.json', 'model.npz', 'params.yaml',
                 'trajectories.png', 'learning_curve.png', 'logs/sim_node.log',
                 'logs/controller_node.log', 'logs/critic_node.log'):
        assert (out / name).is_file(), name
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['episodes'] == 2 and summary['orphans'] == []
    assert summary['warnings'] == {}, summary['warnings']
    assert set(summary['cpu_seconds']) == {'sim_node', 'critic_node', 'controller_node'}
    assert all(0.0 < v < summary['wall_time'] * 2 for v in summary['cpu_seconds'].values())
    assert summary['dev_shm_left'] == []
    assert set(summary['exit_codes'].values()) == {0}
    assert summary['model_saved'] is True
    episodes = list(csv.DictReader(open(out / 'episodes.csv')))
    assert [e['episode'] for e in episodes] == ['0', '1']
    assert all(e['outcome'] in ('goal', 'timeout', 'collision') for e in episodes)
    steps = list(csv.DictReader(open(out / 'steps.csv')))
    for e in episodes:
        rows = [r for r in steps if r['episode'] == e['episode']]
        assert len(rows) == int(e['steps']) + 1        # every observation, the terminal one too
        assert rows[-1]['mode'] == 'terminal'
        assert {r['mode'] for r in rows} <= {'rule', 'goal_seek', 'model', 'maneuver',
                                             'terminal'}
    assert sum(1 for r in steps if r['award'] in ('1', '-1')) > 0.9 * (len(steps) - 2 * 2)
    with open(out / 'model.npz', 'rb') as f:
        assert f.read(2) == b'PK'


def test_no_node_process_is_left_behind(graph_run):
    _, out, _ = graph_run
    assert _processes_mentioning(str(out / 'params.yaml')) == []


def test_headless_runner_matches_the_ros_graph_step_for_step(graph_run):
    proc, out, world = graph_run
    assert proc.returncode == 0, proc.stderr
    rec, _ = run_headless(RunConfig(world=str(world), episodes=2, seed=3,
                                    sim={'episode_timeout': 30.0}),
                          bag=str(out.parent / 'headless.mcap'))
    rec.write(str(out.parent / 'headless'), plots=False)
    _same_bag_content(out / 'run.mcap', out.parent / 'headless.mcap')
    ros = list(csv.DictReader(open(out / 'steps.csv')))
    headless = list(csv.DictReader(open(out.parent / 'headless' / 'steps.csv')))
    assert len(ros) == len(headless) > 20
    for r, h in zip(ros, headless):
        for k in ('episode', 'step', 'mode', 'action', 'award', 'clusters', 'created',
                  'branch'):
            assert r[k] == h[k], (k, r, h)
        for k in ('time', 'x', 'y', 'yaw', 'linear', 'angular', 'vigilance'):
            assert float(r[k]) == pytest.approx(float(h[k]), abs=1e-9, nan_ok=True), (k, r, h)
    assert any(r['mode'] == 'model' for r in ros)        # the learned model acted too
    # the award components: summed from the critic's award_components topic, as headless
    summary = json.loads((out / 'summary.json').read_text())
    assert set(summary['award_components']) == set(rec.award_components) == {
        'progress', 'no_progress', 'step_cost', 'goal', 'collision'}
    for name, v in rec.award_components.items():
        assert summary['award_components'][name] == pytest.approx(v), name
    assert summary['award_components']['progress'] == pytest.approx(
        sum(float(r['award']) for r in ros if r['award'] != ''))
    assert summary['award_parameters'] == rec.award_parameters
    import yaml
    critic = yaml.safe_load((out / 'params.yaml').read_text())['critic_node']['ros__parameters']
    for name in ('visibility', 'no_progress_award', 'step_cost', 'goal_award',
                 'collision_award'):
        assert critic[name] == rec.award_parameters[name], name


def _same_bag_content(graph_bag, headless_bag):
    """The headless runner's bag holds what the graph's holds: the observations, tf, awards
    and commands byte for byte (the graph's repeats a resent observation and the command
    answering it), the records decoded (rclpy leaves stale bytes in a payload's padding), the
    episode events but the sim's last, 'finished'."""
    from diagnostic_msgs.msg import DiagnosticArray
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    def load(path):
        out = {}
        with open(path, 'rb') as f:
            for _, channel, m in make_reader(f).iter_messages():
                out.setdefault(channel.topic, []).append(bytes(m.data))
        return out

    def decoded(datas):
        out = set()
        for data in datas:
            m = deserialize_message(data, DiagnosticArray)
            out.add((m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, tuple(
                (bytes(s.level), s.name, s.message, s.hardware_id,
                 tuple((kv.key, kv.value) for kv in s.values)) for s in m.status)))
        return out
    graph, headless = load(graph_bag), load(headless_bag)
    for topic in ('/scan', '/odom', '/tf', '/award', '/cmd_vel'):
        assert set(graph[topic]) == set(headless[topic]), topic
        assert len(headless[topic]) > 20
    assert set(headless['/current_goal']) <= set(graph['/current_goal'])
    for topic in ('/uhlm/steps', '/award_components'):
        assert decoded(graph[topic]) == decoded(headless[topic]), topic
    events = decoded(graph['/episode'])
    assert decoded(headless['/episode']) == {e for e in events if e[3][0][2] != 'finished'}


def test_a_node_that_dies_makes_the_graph_fail_with_its_log(tmp_path):
    proc, out, _ = _run_graph(tmp_path, '--set', 'sim_node.n_beams=-3', '--startup-timeout',
                              '30', timeout=120)
    assert proc.returncode != 0
    assert 'sim_node exited' in proc.stderr
    assert 'n_beams' in proc.stderr                     # its last log lines are printed
    assert _processes_mentioning(str(out / 'params.yaml')) == []


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_controller_process_exits_cleanly_and_saves_on_signal(tmp_path, sig):
    import signal
    import time
    path = tmp_path / 'model.npz'
    exe = executable('controller_node')
    proc = subprocess.Popen([exe, '--ros-args', '-p', 'model_file:=%s' % path],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, env=dict(os.environ))
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not _processes_mentioning(str(path)):
        time.sleep(0.1)
    time.sleep(1.5)                                     # let rclpy install its handlers
    proc.send_signal(getattr(signal, sig))
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert path.is_file() and 'saved' in out


def test_a_restarted_graph_resumes_the_learned_clusters(graph_run, tmp_path):
    _, out, world = graph_run
    first = json.loads((out / 'summary.json').read_text())
    assert first['clusters_total'] >= 1
    proc, out2, _ = _run_graph(tmp_path, '--load-model', str(out / 'model.npz'))
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(open(out2 / 'steps.csv')))
    assert int(rows[0]['clusters']) == first['clusters_total']


def _headless_steps(tmp, world, seed, episodes=2):
    rec, _ = run_headless(RunConfig(world=str(world), episodes=episodes, seed=seed,
                                    sim={'episode_timeout': 30.0}))
    out = tmp / ('headless-%d' % seed)
    rec.write(str(out), plots=False)
    return list(csv.DictReader(open(out / 'steps.csv')))


def _same_steps(ros, headless, late_start=False):
    """The graph's steps are the headless runner's, row by row. ``late_start``: the graph's
    sim time may be a whole number of control periods ahead all along (a start one period late,
    the start-up loss documented in docs/architecture.md), everything else identical."""
    assert len(ros) == len(headless) > 20
    offset = float(ros[0]['time']) - float(headless[0]['time']) if late_start else 0.0
    assert offset >= 0.0 and offset / 0.5 == pytest.approx(round(offset / 0.5), abs=1e-9)
    for r, h in zip(ros, headless):
        for k in ('episode', 'step', 'mode', 'action', 'award', 'clusters', 'created'):
            assert r[k] == h[k], (k, r, h)
        assert float(r['time']) - offset == pytest.approx(float(h['time']), abs=1e-9), (r, h)
        for k in ('x', 'y', 'yaw', 'linear', 'angular'):
            assert float(r[k]) == pytest.approx(float(h[k]), abs=1e-9, nan_ok=True), (k, r, h)


# Two graphs on 2 loaded cores: an observation sent before the controller's reader had matched
# is sent again after lockstep_resend (no loss); a first command sent before the sim's reader
# had matched the controller's writer is still lost now and then (docs/architecture.md, the
# start-up gates: the gap left open): the sim holds still for lockstep_timeout and the run
# starts one period late. Such a run is the headless one step for step, one period late: the
# comparison allows that shift and nothing else (and the test runs once more before it fails).
@pytest.mark.flaky(reruns=1)
def test_two_namespaced_graphs_share_a_domain_without_cross_talk(tmp_path):
    """/robot1 and /robot2 in one domain: each run is step for step its own headless run, so
    neither controller ever heard the other sim (a single foreign scan would break pairing)."""
    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    env = dict(os.environ, ROS_DOMAIN_ID=str(int(os.environ['ROS_DOMAIN_ID']) + 1))
    procs = {}
    for ns, seed in (('/robot1', 3), ('/robot2', 4)):
        out = tmp_path / ns.strip('/')
        procs[ns] = (subprocess.Popen(
            [GRAPH, '--world', str(world), '--episodes', '2', '--seed', str(seed), '--out',
             str(out), '--namespace', ns, '--set', 'sim_node.episode_timeout=30.0',
             '--no-bag'],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env), out, seed)
    outputs = {}
    try:
        for ns, (proc, out, seed) in procs.items():
            outputs[ns] = proc.communicate(timeout=240)
    finally:
        for proc, _, _ in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    for ns, (proc, out, seed) in procs.items():
        assert proc.returncode == 0, ''.join(outputs[ns])
        summary = json.loads((out / 'summary.json').read_text())
        assert summary['namespace'] == ns and summary['episodes'] == 2
        assert yaml_key(out, ns)
        try:
            _same_steps(list(csv.DictReader(open(out / 'steps.csv'))),
                        _headless_steps(tmp_path, world, seed), late_start=True)
        except AssertionError as exc:
            raise AssertionError('%s: %s\nthe nodes warned: %s'
                                 % (ns, exc, summary['warnings'])) from exc
        assert 'goal' in summary['outcomes'], summary['outcomes']      # reaches its goal


def yaml_key(out, ns):
    import yaml
    params = yaml.safe_load((out / 'params.yaml').read_text())
    names = ('sim_node', 'critic_node', 'controller_node')
    return set(params) == {'%s/%s' % (ns, n) for n in names}


# The remapped run is compared with the headless one step for step. On a loaded CI host it
# once ran 80 steps against 75 without a clue in the test's output (a stale-input stop taken
# for a command, since turned off in lockstep); the nodes' warnings now go into summary.json and
# the failure message. A stall longer than the loop's wall-clock waits still costs the parity
# (docs/architecture.md), so the test runs once more before it fails.
@pytest.mark.flaky(reruns=1)
def test_every_topic_of_every_node_can_be_remapped(tmp_path):
    remaps = []
    for topic in ('scan', 'odom', 'current_goal', 'award', 'award_components', 'episode',
                  'collision', 'goal_pose', 'uhlm/steps', 'uhlm/cluster_markers'):
        remaps += ['--remap', '%s:=moved/%s' % (topic, topic)]
    # one topic per node, the NODE: form (both ends of cmd_vel must agree)
    remaps += ['--remap', 'sim_node:cmd_vel:=moved/cmd', '--remap',
               'controller_node:cmd_vel:=moved/cmd']
    proc, out, world = _run_graph(tmp_path, *remaps)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / 'summary.json').read_text())
    try:
        _same_steps(list(csv.DictReader(open(out / 'steps.csv'))),
                    _headless_steps(tmp_path, world, 3))
    except AssertionError as exc:
        raise AssertionError('%s\nthe nodes warned: %s' % (exc, summary['warnings'])) from exc
    assert summary['warnings'] == {}
    log = (out / 'logs' / 'sim_node.log').read_text()
    assert 'Traceback' not in log
    # the monitor heard the critic's components on their moved name
    assert summary['award_components']['progress'] > 0, summary['award_components']


def test_a_volatile_goal_mid_run_is_honoured(tmp_path):
    """A goal published like `ros2 topic pub /g/goal_pose` (reliable, volatile) while episodes
    run: the sim's latched current_goal follows it and the robot ends an episode there."""
    from geometry_msgs.msg import PoseStamped

    from uhlm_ros.graph.monitor import GraphMonitor
    from uhlm_ros.graph.supervision import GraphLayout, node_environment, NodeProcesses

    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    import yaml
    layout = GraphLayout('/g')
    domain = int(os.environ['ROS_DOMAIN_ID']) + 2
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump({
        '/g/sim_node': {'ros__parameters': {'world': str(world), 'seed': 3, 'paused': True,
                                            'episode_timeout': 30.0}},
        '/g/critic_node': {'ros__parameters': {'use_sim_time': True}},
        '/g/controller_node': {'ros__parameters': {'use_sim_time': True}}}))
    procs = NodeProcesses(str(tmp_path), str(params), node_environment(domain), layout)
    procs.start()
    monitor = GraphMonitor(domain_id=domain, layout=layout, node_name='goal_test')
    try:
        assert monitor.wait_until_ready(60.0) == []
        assert monitor.goal == (5.0, 5.0)
        pub = monitor.node.create_publisher(PoseStamped, '/g/goal_pose', 10)  # default QoS
        assert monitor.set_paused(True) is not None
        monitor.set_paused(False)
        deadline = time.monotonic() + 30
        while len(monitor.decisions) < 5 and time.monotonic() < deadline:
            monitor.spin(0.05)
        msg = PoseStamped()
        msg.header.frame_id = 'odom'
        msg.pose.position.x, msg.pose.position.y = 1.0, 4.6
        deadline = time.monotonic() + 10
        while monitor.goal != (1.0, 4.6) and time.monotonic() < deadline:
            pub.publish(msg)
            monitor.spin(0.2)
        assert monitor.goal == (1.0, 4.6)             # latched goal in force followed it
        ends = [e for e in monitor.wait_for_episodes(3, timeout=120.0) if e.event == 'goal']
        assert ends, [(e.event, e.x, e.y) for e in monitor.ended()]
        assert all(abs(e.x - 1.0) < 0.8 and abs(e.y - 4.6) < 0.8 for e in ends)
    finally:
        monitor.close()
        codes = procs.stop()
    assert set(codes.values()) == {0}


def _interrupt_graph(tmp_path, sig, i, domain):
    import signal as signals
    import time as clock
    world = tmp_path / 'tiny.yaml'
    out = tmp_path / ('run-%s-%d' % (sig, i))
    live = i % 2 == 1                 # every other try also serves the live view (--foxglove)
    proc = subprocess.Popen(
        [GRAPH, '--world', str(world), '--episodes', '1000', '--seed', str(i), '--out',
         str(out), '--domain-id', str(domain)] + (['--foxglove', '0'] if live else []),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in proc.stdout:          # the progress bar shows once the episodes run
        lines.append(line)
        if 'episodes:' in line:
            break
    if live:                          # a client connected while the signal comes
        import re
        import websocket
        port = int(re.search(r'live view: ws://localhost:(\d+)', ''.join(lines)).group(1))
        client = websocket.create_connection('ws://127.0.0.1:%d' % port, timeout=10,
                                             subprotocols=['foxglove.sdk.v1'])
    clock.sleep(0.1 * (3 * i % 7))    # 0 to 0.6 s: a few tries already spread over the range
    proc.send_signal(getattr(signals, sig))
    rest, _ = proc.communicate(timeout=90)
    text = ''.join(lines) + rest
    if live:                          # the server closed the connection as it stopped
        try:
            while client.recv():
                pass
        except websocket.WebSocketConnectionClosedException:
            pass
        except Exception as exc:
            text += '\n[test] the live view did not close its client: %r' % exc
        client.close()
    for name in ('sim_node', 'critic_node', 'controller_node'):
        path = out / 'logs' / (name + '.log')
        text += path.read_text() if path.exists() else ''
    summary = json.loads((out / 'summary.json').read_text()) if (
        out / 'summary.json').exists() else {}
    return proc.returncode, text, summary


@pytest.mark.repeats
@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_repeated_signals_stop_the_graph_cleanly(tmp_path, sig):
    """uhlm-graph, signalled GRAPH_SHUTDOWN_TRIES times (2; `make stress`: 20) while episodes run:
    exit 0, no traceback anywhere, the model saved, every node exited 0; every other try with
    the live view (--foxglove) and a client connected, which the server disconnects."""
    from concurrent.futures import ThreadPoolExecutor
    (tmp_path / 'tiny.yaml').write_text(TINY)
    tries = GRAPH_SHUTDOWN_TRIES
    # One domain per worker thread, not per try: with `i % 2`, tries 6 and 8 could overlap on
    # one domain, and try 8's monitor then followed try 6's nodes while its own still imported.
    import queue
    domains = queue.Queue()
    for k in range(2):
        domains.put(int(os.environ['ROS_DOMAIN_ID']) + 3 + k)

    def one(i):
        domain = domains.get()
        try:
            return _interrupt_graph(tmp_path, sig, i, domain)
        finally:
            domains.put(domain)

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(one, range(tries)))

    def faults(r):
        rc, text, summary = r
        return [what for what, wrong in (
            ('exit code %r' % rc, rc != 0),
            ('a traceback', 'Traceback' in text),
            ('the live view', '[test] the live view' in text),
            ('model not saved', not summary.get('model_saved')),
            ('node exit codes %r' % summary.get('exit_codes'),
             set(summary.get('exit_codes', {}).values()) != {0}),
            ('not marked interrupted', not summary.get('interrupted'))) if wrong]

    bad = [(faults(r), r) for r in results if faults(r)]
    assert not bad, '%d/%d tries failed; first: %s; failure %r\n%s' % (
        len(bad), tries, '; '.join(bad[0][0]), bad[0][1][2].get('failure'),
        bad[0][1][1][-3000:])


def test_two_graphs_on_one_domain_never_run_mixed_silently(tmp_path):
    """Two graphs on one domain and namespace would count each other's episodes. The second is
    refused before its nodes start, or, when discovery is slower than its look (up to ~3 s on a
    busy host), one of the two stops once the twins show up: never both running mixed, never a
    hang, no orphans."""
    import signal as signals
    (tmp_path / 'tiny.yaml').write_text(TINY)
    domain = str(int(os.environ['ROS_DOMAIN_ID']) + 5)

    def graph(name):
        return [GRAPH, '--world', str(tmp_path / 'tiny.yaml'), '--episodes', '1000', '--out',
                str(tmp_path / name), '--domain-id', domain, '--timeout', '40', '--no-bag']

    first = subprocess.Popen(graph('first'), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True)
    try:
        for line in first.stdout:
            if 'episodes:' in line:
                break
        second = subprocess.run(graph('second'), capture_output=True, text=True, timeout=120)
    finally:
        if first.poll() is None:
            first.send_signal(signals.SIGINT)
        first_out, _ = first.communicate(timeout=90)
    summaries = {name: json.loads((tmp_path / name / 'summary.json').read_text())
                 for name in ('first', 'second')}
    refused = [name for name, s in summaries.items()
               if 'another graph runs on ROS_DOMAIN_ID %s' % domain in (s['failure'] or '')]
    assert refused, (first_out[-2000:], second.stderr)
    if 'second' in refused:
        assert second.returncode == 1 and 'another graph runs' in second.stderr
        assert any('/' + n in second.stderr for n in ('sim_node', 'critic_node',
                                                      'controller_node')), second.stderr
    else:
        assert first.returncode == 1
    for s in summaries.values():
        assert set(s['exit_codes'].values()) <= {0} and not s['orphans'], s


def test_nodes_stopped_while_they_start_exit_cleanly(tmp_path):
    """NodeProcesses.stop() right after start(): each node is still importing. The supervisor
    lets it get to its clean stop (exit 0, no traceback) instead of signalling it mid-import."""
    import yaml

    from uhlm_ros.graph.supervision import GraphLayout, node_environment, NodeProcesses
    (tmp_path / 'tiny.yaml').write_text(TINY)
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump({
        '/sim_node': {'ros__parameters': {'world': str(tmp_path / 'tiny.yaml'), 'paused': True}},
        '/controller_node': {'ros__parameters': {
            'model_file': str(tmp_path / 'model.npz')}}}))
    procs = NodeProcesses(str(tmp_path), str(params),
                          node_environment(int(os.environ['ROS_DOMAIN_ID']) + 6), GraphLayout())
    procs.start()
    codes = procs.stop()
    logs = ''.join((tmp_path / 'logs' / (n + '.log')).read_text()
                   for n in ('sim_node', 'critic_node', 'controller_node'))
    assert codes == {'sim_node': 0, 'critic_node': 0, 'controller_node': 0}, (codes, logs)
    assert 'Traceback' not in logs and 'Fatal Python error' not in logs, logs
