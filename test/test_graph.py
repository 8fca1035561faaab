"""Multi-process: uhlm-graph starts the three node processes, runs episodes, writes a run folder,
stops everything; its run agrees with the headless runner step for step (lockstep parity)."""
import csv
import json
import os
import subprocess

import pytest

from conftest import executable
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
    found = []
    for pid in os.listdir('/proc'):
        if not pid.isdigit():
            continue
        try:
            with open('/proc/%s/cmdline' % pid, 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if text in cmd:
            found.append((pid, cmd))
    return found


def _run_graph(tmp_path, *extra, timeout=180):
    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    out = tmp_path / 'run'
    cmd = [GRAPH, '--world', str(world), '--episodes', '2', '--seed', '3', '--out', str(out),
           '--set', 'sim_node.episode_timeout=30.0', *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ))
    return proc, out, world


@pytest.fixture(scope='module')
def graph_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('graph')
    return _run_graph(tmp)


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
                                    sim={'episode_timeout': 30.0}))
    rec.write(str(out.parent / 'headless'), plots=False)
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
