"""uhlm-graph --respawn: a node process that dies mid-run is started again (at most N times),
the controller from the run's model.npz, and the episode under way ends as aborted."""
import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from test_graph import _processes_mentioning, GRAPH, TINY

from uhlm_ros.graph.cli import parse_args
from uhlm_ros.graph.supervision import (NodeProcesses, respawn_decision, RESPAWNABLE,
                                        RESTART_LINE)


def test_respawn_decision_restarts_critic_and_controller_up_to_the_cap():
    for name in ('critic_node', 'controller_node'):
        assert respawn_decision(name, -9, 0, 3) == ''
        assert respawn_decision(name, 1, 2, 3) == ''
        reason = respawn_decision(name, -9, 3, 3)
        assert reason == '%s exited with code -9 after 3 restarts (--respawn 3)' % name
    assert respawn_decision('controller_node', -9, 1, 1).endswith('after 1 restart (--respawn 1)')
    assert set(RESPAWNABLE) == {'critic_node', 'controller_node'}


def test_respawn_0_keeps_a_dead_node_ending_the_run():
    assert parse_args([]).respawn == 3
    assert parse_args(['--respawn', '0']).respawn == 0
    for name in ('sim_node', 'critic_node', 'controller_node'):
        assert respawn_decision(name, -9, 0, 0) == '%s exited with code -9' % name


def test_a_dead_sim_ends_the_run_whatever_the_respawn():
    reason = respawn_decision('sim_node', 1, 0, 3)
    assert reason.startswith('sim_node exited with code 1 (the sim is not restarted')


class _FakeNodes(NodeProcesses):
    """Each 'node' prints its name and the running line, then exits with code 3."""

    def command(self, name):
        from sim_node.run import RUNNING_LINE
        return [sys.executable, '-c', 'print(%r); print(%r); raise SystemExit(3)'
                % (name + ' says hello', RUNNING_LINE)]


def _wait_dead(procs, name, timeout=20.0):
    deadline = time.monotonic() + timeout
    while procs.procs[name].poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert procs.procs[name].poll() == 3


def test_restart_appends_to_the_log_after_a_line_and_reuses_the_command(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('{}\n')
    procs = _FakeNodes(str(tmp_path), str(params), dict(os.environ))
    procs.start()
    try:
        _wait_dead(procs, 'critic_node')
        first = procs.procs['critic_node']
        procs.restart('critic_node', 3)
        assert procs.procs['critic_node'] is not first and procs.restarts['critic_node'] == 1
        assert procs.restarted_within(30.0) == ['critic_node']
        # the running line of the dead process does not count for the new one
        assert 'critic_node' in procs._starting()
        _wait_dead(procs, 'critic_node')
        assert 'critic_node' not in procs._starting()
    finally:
        procs.stop(startup=0.0)
    text = (tmp_path / 'logs' / 'critic_node.log').read_text()
    line = RESTART_LINE % ('critic_node', 3, 1, 3)
    assert text.count('critic_node says hello') == 2 and line in text
    assert text.index(line) > text.index('critic_node says hello')
    assert procs.restarts == {'sim_node': 0, 'critic_node': 1, 'controller_node': 0}


def _node_pid(params, node='controller_node'):
    found = [int(pid) for pid, cmd in _processes_mentioning(str(params))
             if '/%s ' % node in cmd]
    return found[0] if len(found) == 1 else None


def _wait_for_model(out, proc, seconds=120):
    """Wait until the run's model.npz exists (the first episode has ended) or the graph
    exits; return the deadline, for the waits that follow."""
    deadline = time.monotonic() + seconds
    while not (out / 'model.npz').exists() and proc.poll() is None and \
            time.monotonic() < deadline:
        time.sleep(0.01)
    return deadline


@pytest.mark.multiprocess
@pytest.mark.slow
def test_a_killed_controller_is_restarted_from_its_saved_model_and_the_run_completes(tmp_path):
    from uhlm_ros import learners
    from uhlm_ros.params import DEFAULT_LEARNER
    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    out = tmp_path / 'run'
    cmd = [GRAPH, '--world', str(world), '--episodes', '4', '--seed', '3', '--out', str(out),
           '--set', 'sim_node.episode_timeout=30.0', '--no-bag']
    with open(tmp_path / 'stdout', 'w') as so, open(tmp_path / 'stderr', 'w') as se:
        proc = subprocess.Popen(cmd, stdout=so, stderr=se, env=dict(os.environ))
        try:
            model = out / 'model.npz'
            # The controller saves at the first decision of each new episode: kill it then.
            _wait_for_model(out, proc)
            pid = _node_pid(out / 'params.yaml')
            assert pid is not None and proc.poll() is None
            os.kill(pid, signal.SIGKILL)
            saved = learners.load(str(model), DEFAULT_LEARNER).n_clusters
            proc.wait(timeout=240)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=60)
    report = (tmp_path / 'stdout').read_text() + (tmp_path / 'stderr').read_text()
    assert proc.returncode == 0, report
    assert 'controller_node exited with code -9: restarting it (1 of 3)' in report
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['respawns'] == {'controller_node': 1}, summary
    assert summary['failure'] is None
    assert summary['episodes'] == 4 and summary['orphans'] == []
    assert summary['outcomes'].count('aborted') == 1, summary['outcomes']
    episodes = list(csv.DictReader(open(out / 'episodes.csv')))
    assert [e['episode'] for e in episodes] == ['0', '1', '2', '3']
    aborted = next(int(e['episode']) for e in episodes if e['outcome'] == 'aborted')
    assert aborted < 3
    log = (out / 'logs' / 'controller_node.log').read_text()
    restart = log.index(RESTART_LINE % ('controller_node', -9, 1, 3))
    resumed = re.search(r'resumed \S+ from \S+ \((\d+) clusters\)', log[restart:])
    assert resumed and int(resumed.group(1)) == saved >= 1, log[restart:]
    steps = list(csv.DictReader(open(out / 'steps.csv')))
    first = next(r for r in steps if r['episode'] == str(aborted + 1) and r['step'] == '0')
    assert int(first['clusters']) >= saved
    assert _processes_mentioning(str(out / 'params.yaml')) == []


@pytest.mark.multiprocess
@pytest.mark.slow
def test_a_critic_killed_past_the_cap_ends_the_run_with_the_reason(tmp_path):
    """--respawn 1: the first SIGKILL of the critic is answered by a restart, the second (as
    the restarted critic comes up) ends the run, naming the node, its code and the restarts."""
    from sim_node.run import RUNNING_LINE
    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    out = tmp_path / 'run'
    cmd = [GRAPH, '--world', str(world), '--episodes', '4', '--seed', '3', '--out', str(out),
           '--set', 'sim_node.episode_timeout=30.0', '--respawn', '1', '--no-bag']
    log = out / 'logs' / 'critic_node.log'
    line = RESTART_LINE % ('critic_node', -9, 1, 1)
    with open(tmp_path / 'stdout', 'w') as so, open(tmp_path / 'stderr', 'w') as se:
        proc = subprocess.Popen(cmd, stdout=so, stderr=se, env=dict(os.environ))
        try:
            deadline = _wait_for_model(out, proc)
            first = _node_pid(out / 'params.yaml', 'critic_node')
            assert first is not None and proc.poll() is None
            os.kill(first, signal.SIGKILL)
            while proc.poll() is None and time.monotonic() < deadline:
                text = log.read_text()
                if line in text and RUNNING_LINE in text[text.index(line):]:
                    break
                time.sleep(0.01)
            second = _node_pid(out / 'params.yaml', 'critic_node')
            assert second not in (None, first) and proc.poll() is None
            os.kill(second, signal.SIGKILL)
            proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=60)
    report = (tmp_path / 'stdout').read_text() + (tmp_path / 'stderr').read_text()
    assert proc.returncode == 1, report
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['respawns'] == {'critic_node': 1}, summary
    assert summary['failure'].startswith(
        'critic_node exited with code -9 after 1 restart (--respawn 1); its last lines:'), summary
    assert 'critic_node exited with code -9 after 1 restart' in report
    assert _processes_mentioning(str(out / 'params.yaml')) == []


@pytest.mark.multiprocess
@pytest.mark.slow
def test_a_controller_killed_while_the_graph_starts_is_restarted_and_no_episode_is_lost(
        tmp_path):
    """SIGKILL during start-up (the sim still paused): the controller is restarted as one dying
    mid-run is, the run starts once the new process is connected, and no episode is aborted."""
    world = tmp_path / 'tiny.yaml'
    world.write_text(TINY)
    out = tmp_path / 'run'
    cmd = [GRAPH, '--world', str(world), '--episodes', '2', '--seed', '3', '--out', str(out),
           '--no-bag', '--set', 'sim_node.episode_timeout=30.0']
    with open(tmp_path / 'stdout', 'w') as so, open(tmp_path / 'stderr', 'w') as se:
        proc = subprocess.Popen(cmd, stdout=so, stderr=se, env=dict(os.environ))
        try:
            deadline = time.monotonic() + 60
            pid = None
            while pid is None and proc.poll() is None and time.monotonic() < deadline:
                pid = _node_pid(out / 'params.yaml')
                time.sleep(0.01)
            assert pid is not None
            os.kill(pid, signal.SIGKILL)        # before its node can have connected
            proc.wait(timeout=240)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=60)
    report = (tmp_path / 'stdout').read_text() + (tmp_path / 'stderr').read_text()
    assert proc.returncode == 0, report
    assert 'controller_node exited with code -9: restarting it (1 of 3)' in report
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['respawns'] == {'controller_node': 1}, summary
    assert summary['episodes'] == 2 and 'aborted' not in summary['outcomes'], summary
