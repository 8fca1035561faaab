"""uhlm-graph --respawn under random kills: N runs, each with one node SIGKILLed at a random
moment of its run; how many complete their episodes, the episodes lost, the learned state kept.

    .venv/bin/python benchmarks/bench_respawn.py [--runs 20] [--episodes 12] [--seed 0]

Each run is `uhlm-graph --world one_obstacle --episodes E` (the default respawn cap, 3). Once
every node has logged that it runs, the benchmark waits a random 1-7 s (the start-up takes a
few seconds, 12 episodes about 15 s more here: the kill lands in either) and SIGKILLs one of
the nodes uhlm-graph restarts, the critic or the controller, drawn at random (a dead sim ends
a run by design: a new sim would start at sim time 0 under the records kept). It reports:

* runs that completed (exit 0, E episodes in summary.json, the killed node restarted once);
* episodes lost: those recorded as ``aborted`` (the one under way at the kill);
* the learned state kept, for a killed controller: the clusters of the model.npz on disk at
  the kill (the controller saves it at each new episode's first decision; none before the first
  episode has ended) against those the restarted controller logs it resumed with.
"""
import argparse
import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time

GRAPH = os.path.join(sys.prefix, 'bin', 'uhlm-graph')


def _pid_of(params, node):
    """The pid of the process whose command line names ``params`` and runs ``node``."""
    from uhlm_ros.graph.supervision import processes_mentioning
    found = [int(pid) for pid, cmd in processes_mentioning(params) if '/%s ' % node in cmd]
    return found[0] if len(found) == 1 else None


def _says_running(log):
    from sim_node.run import RUNNING_LINE
    try:
        with open(log) as f:
            return RUNNING_LINE in f.read()
    except OSError:
        return False


def _clusters(path):
    """Clusters of the learner saved at ``path`` (the default learner)."""
    from uhlm_ros import learners
    from uhlm_ros.params import DEFAULT_LEARNER
    return learners.load(path, DEFAULT_LEARNER).n_clusters


def one_run(rng, episodes, seed, domain_id):
    node = rng.choice(['critic_node', 'controller_node'])
    wait = rng.uniform(1.0, 7.0)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, 'run')
        proc = subprocess.Popen([GRAPH, '--world', 'one_obstacle', '--episodes', str(episodes),
                                 '--seed', str(seed), '--out', out, '--no-bag',
                                 '--domain-id', str(domain_id)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        model = os.path.join(out, 'model.npz')
        logs = [os.path.join(out, 'logs', n + '.log')
                for n in ('sim_node', 'critic_node', 'controller_node')]
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline and not all(
                _says_running(log) for log in logs):
            time.sleep(0.02)
        time.sleep(wait)
        killed, before = False, None
        pid = None
        until = time.monotonic() + 1.0
        while pid is None and proc.poll() is None and time.monotonic() < until:
            pid = _pid_of(os.path.join(out, 'params.yaml'), node)
        ended_first = proc.poll() is not None
        if pid is not None and proc.poll() is None:
            try:
                before = _clusters(model) if node == 'controller_node' and \
                    os.path.exists(model) else None
            except (OSError, ValueError, KeyError):       # caught mid-write: unknown
                before = None
            try:
                os.kill(pid, signal.SIGKILL)
                killed = True
            except ProcessLookupError:      # it exited in between: the run is ending
                pass
        output, _ = proc.communicate(timeout=300)
        summary = {}
        if os.path.exists(os.path.join(out, 'summary.json')):
            with open(os.path.join(out, 'summary.json')) as f:
                summary = json.load(f)
        after = None
        log = os.path.join(out, 'logs', node + '.log')
        if node == 'controller_node' and os.path.exists(log):
            with open(log) as f:
                text = f.read()
            found = re.findall(r'resumed \S+ from \S+ \((\d+) clusters\)', text)
            after = int(found[-1]) if found else None
    outcomes = summary.get('outcomes', [])
    # A kill that lands once the run has its episodes (as uhlm-graph stops the nodes) needs no
    # restart: not a mid-run kill.
    late = killed and summary.get('episodes') == episodes and \
        not summary.get('respawns', {}).get(node)
    return dict(node=node, wait=wait, killed=killed and not late, late=late,
                why='the run had ended' if ended_first else 'its process was not found'
                if pid is None else 'the run had its episodes',
                code=proc.returncode,
                completed=(proc.returncode == 0 and summary.get('episodes') == episodes
                           and summary.get('respawns', {}).get(node) == 1),
                aborted=outcomes.count('aborted'), before=before, after=after,
                output=output[-400:])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--runs', type=int, default=20)
    p.add_argument('--episodes', type=int, default=12)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 160)))
    args = p.parse_args(argv)
    rng = random.Random(args.seed)
    rows = []
    for i in range(args.runs):
        row = one_run(rng, args.episodes, args.seed + i, args.domain_id)
        rows.append(row)
        if not row['killed']:
            print('run %2d: %-15s not killed mid-run: %s' % (i, row['node'], row['why']))
            continue
        print('run %2d: %-15s killed after %.1f s: %s, %d aborted%s' % (
            i, row['node'], row['wait'], 'completed' if row['completed'] else
            'NOT completed (exit %s)' % row['code'], row['aborted'],
            '' if row['node'] != 'controller_node' else ', clusters %s at the kill, %s resumed'
            % (row['before'], row['after'])), flush=True)
        if not row['completed']:
            print('  ' + row['output'].replace('\n', '\n  '))
    killed = [r for r in rows if r['killed']]
    ctrl = [r for r in killed if r['node'] == 'controller_node']
    saved = [r for r in ctrl if r['before'] is not None]
    kept = [r for r in saved if r['after'] == r['before']]
    print('\n%d runs, %d with a kill while the run went on (%d critic, %d controller): %d '
          'completed their %d episodes; episodes lost (aborted): %d in all, %s per run; learned '
          'state kept in %d of the %d controller kills after a model was saved (clusters on '
          'disk at the kill = clusters resumed; the other %d came before the first save)'
          % (len(rows), len(killed), len(killed) - len(ctrl), len(ctrl),
             sum(r['completed'] for r in killed), args.episodes,
             sum(r['aborted'] for r in killed), sorted({r['aborted'] for r in killed}),
             len(kept), len(saved), len(ctrl) - len(saved)))


if __name__ == '__main__':
    main()
