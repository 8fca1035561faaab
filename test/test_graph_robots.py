"""uhlm-graph with several robots in one sim: one sim process, a critic and a controller per
robot in its namespace; per-robot run folders; every process stops cleanly on Ctrl-C."""
import csv
import json
import os
import signal
import subprocess
import time

import pytest

from conftest import executable

pytestmark = [pytest.mark.multiprocess, pytest.mark.slow]

# Two robots whose straight ways cross at (4, 3): robot1 east, robot2 north.
LANES = """\
name: lanes
size: [8.0, 6.0]
robots:
  - {name: robot1, radius: 0.2, start: [1.0, 3.0, 0.0], start_jitter: [0.2, 0.2, 0.3],
     goal: {position: [7.0, 3.0], radius: 0.5}}
  - {name: robot2, radius: 0.2, start: [4.0, 0.8, 1.5708], start_jitter: [0.2, 0.2, 0.3],
     goal: {position: [4.0, 5.2], radius: 0.5}}
obstacles:
  - {type: circle, center: [2.5, 4.8], radius: 0.4}
"""
GRAPH = executable('uhlm_graph')


def _lanes(tmp_path):
    world = tmp_path / 'lanes.yaml'
    world.write_text(LANES)
    return world


@pytest.mark.flaky(reruns=1)    # the start-up loss test_graph's parity test allows for
def test_two_robots_in_one_sim_reach_their_goals_with_a_folder_each(tmp_path):
    out = tmp_path / 'run'
    proc = subprocess.run(
        [GRAPH, '--world', str(_lanes(tmp_path)), '--episodes', '2', '--seed', '5', '--out',
         str(out), '--set', 'sim_node.episode_timeout=30.0'],
        capture_output=True, text=True, timeout=240, env=dict(os.environ))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'robots robot1, robot2' in proc.stdout
    summary = json.loads((out / 'summary.json').read_text())
    assert sorted(summary['robots']) == ['robot1', 'robot2']
    assert set(summary['exit_codes']) == {'sim_node', 'robot1/critic_node',
                                          'robot1/controller_node', 'robot2/critic_node',
                                          'robot2/controller_node'}
    assert set(summary['exit_codes'].values()) == {0} and summary['orphans'] == []
    assert summary['warnings'] == {}, summary['warnings']
    assert summary['episodes'] == 4                 # robot-episodes: 2 robots x 2 episodes
    for name in ('robot1', 'robot2'):
        folder = out / name
        for item in ('steps.csv', 'episodes.csv', 'summary.json', 'model.npz',
                     'trajectories.png'):
            assert (folder / item).is_file(), (name, item)
        for log in ('critic_node.log', 'controller_node.log'):
            assert (out / 'logs' / name / log).is_file()
        episodes = list(csv.DictReader(open(folder / 'episodes.csv')))
        assert [e['episode'] for e in episodes] == ['0', '1']
        assert any(e['outcome'] == 'goal' for e in episodes), (name, episodes)
        steps = list(csv.DictReader(open(folder / 'steps.csv')))
        for e in episodes:     # every step of the robot's episode recorded, its terminal one too
            assert len([s for s in steps if s['episode'] == e['episode']]) == int(e['steps']) + 1
        assert summary['robots'][name]['model_file'] == str(folder / 'model.npz')
    # The two robots' step records are their own: robot1 starts near x = 1, robot2 near y = 0.8.
    first = {name: next(csv.DictReader(open(out / name / 'steps.csv'))) for name in
             ('robot1', 'robot2')}
    assert abs(float(first['robot1']['x']) - 1.0) <= 0.2 + 1e-9
    assert abs(float(first['robot2']['y']) - 0.8) <= 0.2 + 1e-9
    assert (out / 'trajectories.png').is_file()
    # Each robot's run is its headless run step for step (the same seeds: robot i's controller
    # seed + i), so no controller ever heard another robot's topics.
    from test_graph import _same_steps
    from uhlm_ros.experiments.headless import run_fleet, RunConfig
    fleet = run_fleet(RunConfig(world=str(tmp_path / 'lanes.yaml'), episodes=2, seed=5,
                                sim={'episode_timeout': 30.0}))
    for name, rec, _ in fleet:
        rec.write(str(tmp_path / 'headless' / name), plots=False)
        headless = list(csv.DictReader(open(tmp_path / 'headless' / name / 'steps.csv')))
        _same_steps(list(csv.DictReader(open(out / name / 'steps.csv'))), headless,
                    late_start=True)
    # The bag holds each robot's topics under its namespace.
    from mcap.reader import make_reader
    with open(out / 'run.mcap', 'rb') as f:
        stats = make_reader(f).get_summary()
    counts = {c.topic: stats.statistics.channel_message_counts.get(i, 0)
              for i, c in stats.channels.items()}
    for name in ('robot1', 'robot2'):
        assert counts['/%s/scan' % name] > 20 and counts['/%s/cmd_vel' % name] > 20


def test_ctrl_c_stops_every_process_of_a_multi_robot_graph(tmp_path):
    out = tmp_path / 'run'
    proc = subprocess.Popen(
        [GRAPH, '--world', str(_lanes(tmp_path)), '--episodes', '50', '--out', str(out),
         '--no-bag'], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=dict(os.environ))
    try:
        from sim_node.run import RUNNING_LINE
        logs = [out / 'logs' / 'sim_node.log'] + [
            out / 'logs' / robot / node for robot in ('robot1', 'robot2')
            for node in ('critic_node.log', 'controller_node.log')]
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not all(
                log.is_file() and RUNNING_LINE in log.read_text() for log in logs):
            time.sleep(0.2)
        time.sleep(3.0)                                 # under way: the loop is stepping
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stdout + stderr
    assert 'interrupted' in stdout
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['interrupted'] is True and summary['orphans'] == []
    assert len(summary['exit_codes']) == 5 and set(summary['exit_codes'].values()) == {0}
    for name in ('robot1', 'robot2'):
        assert (out / name / 'model.npz').is_file()


def test_a_robots_killed_controller_is_restarted_and_every_robot_goes_on(tmp_path):
    """--respawn under several robots: robot2's controller SIGKILLed after its first save comes
    back from robot2/model.npz; the shared episode under way ends as aborted for both robots."""
    from test_graph import _processes_mentioning
    out = tmp_path / 'run'
    proc = subprocess.Popen(
        [GRAPH, '--world', str(_lanes(tmp_path)), '--episodes', '3', '--out', str(out),
         '--no-bag', '--set', 'sim_node.episode_timeout=30.0'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        deadline = time.monotonic() + 120
        model = out / 'robot2' / 'model.npz'
        while not model.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        found = [int(pid) for pid, cmd in _processes_mentioning(str(out / 'params.yaml'))
                 if '/controller_node ' in cmd and '__ns:=/robot2' in cmd]
        assert len(found) == 1 and proc.poll() is None
        os.kill(found[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=60)
    assert proc.returncode == 0, stdout + stderr
    assert 'robot2/controller_node exited with code -9: restarting it (1 of 3)' in stdout
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['respawns'] == {'robot2/controller_node': 1}, summary
    for name in ('robot1', 'robot2'):
        outcomes = summary['robots'][name]['outcomes']
        assert len(outcomes) == 3 and outcomes.count('aborted') == 1, (name, outcomes)
    log = (out / 'logs' / 'robot2' / 'controller_node.log').read_text()
    assert 'restarting robot2/controller_node' in log and 'resumed' in log
