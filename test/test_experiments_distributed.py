"""The sweep engine: retries and resumption on the local pool and on Dask (a LocalCluster here).

Cells are tiny (1-2 episodes). Faults are injected with ``run_sweep(cell_fn=...)``: the functions
below are module-level, so Dask workers (spawned processes, same ``sys.path``) import them.
"""
import csv
import functools
import json
import os
import signal
import subprocess
import sys

import pytest

from uhlm_ros.experiments import cli, distributed
from uhlm_ros.experiments.cells import (cell_path, code_fingerprint, run_cell, SweepConfig,
                                        SweepError, SweepFailed)
from uhlm_ros.experiments.distributed import cell_task, FingerprintMismatch, parse_scheduler
from uhlm_ros.experiments.sweep import run_sweep
from uhlm_ros.graph.supervision import stop_process

pytest.importorskip('distributed')     # the [dask] extra (make test installs it)
pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]
TARGET = ('rules_map', 'one_obstacle', 1)


def _config(**kw):
    # One learning episode and no frozen one: what these tests check is where cells run, not
    # what they compute (the end-to-end equality test runs the full phases).
    args = dict(conditions=('rules_map', 'random_simple'), worlds=('one_obstacle',), seeds=2,
                episodes=1, repeat=0)
    args.update(kw)
    return SweepConfig(**args)


def _attempt(log_dir, condition, world, seed):
    """Count one attempt of a cell in a file; return how many came before this one."""
    path = os.path.join(log_dir, 'attempts__%s__%s__%d' % (condition, world, seed))
    before = os.path.getsize(path) if os.path.exists(path) else 0
    with open(path, 'a') as f:
        f.write('x')
    return before


def always_fails(log_dir, config, condition, world, seed):
    if (condition, world, seed) == TARGET:
        _attempt(log_dir, condition, world, seed)
        raise ValueError('injected failure in %s/%s/%d' % TARGET)
    return run_cell(config, condition, world, seed)


def fails_once(log_dir, config, condition, world, seed):
    if (condition, world, seed) == TARGET and _attempt(log_dir, condition, world, seed) == 0:
        raise ValueError('injected first-attempt failure')
    return run_cell(config, condition, world, seed)


def kills_worker(log_dir, config, condition, world, seed):
    """Kill the worker process running TARGET (as SIGKILL would), until a 'fixed' file exists."""
    if (condition, world, seed) == TARGET and not os.path.exists(os.path.join(log_dir, 'fixed')):
        _attempt(log_dir, condition, world, seed)
        os.kill(os.getpid(), signal.SIGKILL)
    return run_cell(config, condition, world, seed)


def _held():
    from distributed import get_worker
    return len([ts for ts in list(get_worker().state.tasks.values())
                if ts.state in ('waiting', 'ready', 'constrained', 'executing')])


def counts_held(log_dir, config, condition, world, seed):
    """Record how many cells the running worker holds (waiting, ready or executing), the most
    of before and after computing this one."""
    before = _held()
    record = run_cell(config, condition, world, seed)
    with open(os.path.join(log_dir, 'held__%s__%s__%d' % (condition, world, seed)), 'w') as f:
        f.write('%d' % max(before, _held()))
    return record


def _strip(value):
    """A record without its wall times (the only field that depends on where a cell ran)."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k != 'wall_time'}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _stored(out, config):
    return {cell: os.path.exists(cell_path(out, *cell)) for cell in config.cells()}


def _csv_rows(path, drop_metric=None, drop_column=None):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if k != drop_column} for r in rows
            if drop_metric is None or r.get('metric') != drop_metric]


def test_dask_sweep_end_to_end_same_results_as_local_pool(tmp_path):
    args = ['--conditions', 'rules_map,mlp_art_rl_1', '--worlds', 'one_obstacle', '--seeds', '2',
            '--episodes', '2', '--repeat', '1', '--no-progress']
    local, dask = str(tmp_path / 'local'), str(tmp_path / 'dask')
    assert cli.main(args + ['--workers', '1', '--out', local]) == 0
    assert cli.main(args + ['--scheduler', 'local:2', '--out', dask]) == 0
    for cell in (('rules_map', 'one_obstacle', 0), ('mlp_art_rl_1', 'one_obstacle', 1)):
        a = json.load(open(cell_path(local, *cell)))
        b = json.load(open(cell_path(dask, *cell)))
        assert b['phases']['learn']['episodes'], cell
        assert _strip(a) == _strip(b), cell
    # Identical tables, wall times aside (summary.csv has a wall_time metric).
    assert _csv_rows(os.path.join(local, 'summary.csv'), drop_metric='wall_time') == \
        _csv_rows(os.path.join(dask, 'summary.csv'), drop_metric='wall_time')
    assert _csv_rows(os.path.join(local, 'episodes.csv'), drop_column='wall_time') == \
        _csv_rows(os.path.join(dask, 'episodes.csv'), drop_column='wall_time')
    # A rerun on Dask computes nothing.
    records, computed = run_sweep(SweepConfig(
        conditions=('rules_map', 'mlp_art_rl_1'), worlds=('one_obstacle',), seeds=2, episodes=2,
        repeat=1), dask, progress=False, scheduler='local:1')
    assert computed == 0 and len(records) == 4


def test_a_cell_computed_in_process_equals_one_from_a_dask_worker():
    from dask.distributed import Client, LocalCluster
    config = _config(conditions=('mlp_art_rl_1',), seeds=1)
    here = _strip(run_cell(config, 'mlp_art_rl_1', 'one_obstacle', 0))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=50) as cluster, \
            Client(cluster) as client:
        there = client.submit(cell_task, config, 'mlp_art_rl_1', 'one_obstacle', 0).result()
    assert here['phases']['learn']['episodes']
    assert _strip(there) == json.loads(json.dumps(here))


@pytest.mark.parametrize('scheduler,workers', [('local:2', 2), (None, 2), (None, 1)])
def test_failing_cell_is_retried_once_then_reported(tmp_path, scheduler, workers):
    out, log = str(tmp_path / 'out'), str(tmp_path)
    config = _config()
    with pytest.raises(SweepFailed) as info:
        run_sweep(config, out, workers=workers, progress=False, scheduler=scheduler,
                  cell_fn=functools.partial(always_fails, log))
    failures = info.value.failures
    assert [cell for cell, _ in failures] == [TARGET]
    assert 'ValueError: injected failure in rules_map/one_obstacle/1' in failures[0][1]
    assert 'always_fails' in failures[0][1]           # the traceback names the frame
    assert 'rules_map/one_obstacle/seed 1' in str(info.value)
    assert os.path.getsize(os.path.join(log, 'attempts__rules_map__one_obstacle__1')) == 2
    stored = _stored(out, config)
    assert not stored.pop(TARGET) and all(stored.values())     # every other cell landed
    # A cell failing only once lands; the rerun computes only the missing cell.
    again = tmp_path / 'again'
    again.mkdir()
    records, computed = run_sweep(config, out, workers=workers, progress=False,
                                  scheduler=scheduler,
                                  cell_fn=functools.partial(fails_once, str(again)))
    assert computed == 1 and len(records) == len(config.cells())


def test_killed_worker_loses_only_its_cell_and_a_rerun_resumes(tmp_path):
    out, log = str(tmp_path / 'out'), str(tmp_path)
    config = _config(seeds=3)
    with pytest.raises(SweepFailed) as info:
        run_sweep(config, out, progress=False, scheduler='local:2',
                  cell_fn=functools.partial(kills_worker, log))
    failed = [cell for cell, _ in info.value.failures]
    assert failed == [TARGET]
    assert 'KilledWorker' in info.value.failures[0][1]
    # killed once, rescheduled once on a restarted worker, killed again
    assert os.path.getsize(os.path.join(log, 'attempts__rules_map__one_obstacle__1')) == 2
    stored = _stored(out, config)
    assert not stored.pop(TARGET) and all(stored.values())
    before = {c: os.path.getmtime(cell_path(out, *c)) for c in stored}
    open(os.path.join(log, 'fixed'), 'w').close()
    records, computed = run_sweep(config, out, progress=False, scheduler='local:2',
                                  cell_fn=functools.partial(kills_worker, log))
    assert computed == 1 and len(records) == len(config.cells())
    assert before == {c: os.path.getmtime(cell_path(out, *c)) for c in stored}


def test_a_local_cluster_worker_holds_only_the_cell_it_runs(tmp_path):
    """Cells wait on the scheduler, not on a worker (so a killed worker takes no waiting cell
    and no cell's reschedule with it): from the first cell on, each worker holds one."""
    config = _config(seeds=4)          # 8 cells on 2 workers
    records, computed = run_sweep(config, str(tmp_path / 'out'), progress=False,
                                  scheduler='local:2',
                                  cell_fn=functools.partial(counts_held, str(tmp_path)))
    assert computed == 8
    held = {f: open(str(tmp_path / f)).read() for f in os.listdir(str(tmp_path))
            if f.startswith('held__')}
    assert len(held) == 8 and set(held.values()) == {'1'}, held


def test_killed_local_pool_worker_is_retried_on_a_new_pool(tmp_path):
    out, log = str(tmp_path / 'out'), str(tmp_path)
    config = _config()
    with pytest.raises(SweepFailed) as info:
        run_sweep(config, out, workers=2, progress=False,
                  cell_fn=functools.partial(kills_worker, log))
    assert TARGET in [cell for cell, _ in info.value.failures]
    assert 'worker process died' in info.value.failures[0][1]
    open(os.path.join(log, 'fixed'), 'w').close()
    records, computed = run_sweep(config, out, workers=2, progress=False,
                                  cell_fn=functools.partial(kills_worker, log))
    assert computed == len(info.value.failures) and len(records) == len(config.cells())


def test_fingerprint_mismatch_is_refused_before_any_cell_runs(tmp_path):
    from dask.distributed import LocalCluster
    out = str(tmp_path / 'out')
    config = _config(code='0' * 12)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=50) as cluster:
        # the address of a running scheduler, as `dask scheduler` would give
        with pytest.raises(FingerprintMismatch) as info:
            run_sweep(config, out, progress=False, scheduler=cluster.scheduler_address)
    message = str(info.value)
    assert 'fingerprint 000000000000' in message and code_fingerprint() in message
    assert 'but worker tcp://' in message and 'install the same uhlm_ros code' in message
    assert not os.listdir(os.path.join(out, 'cells'))
    with pytest.raises(FingerprintMismatch, match='refused'):
        cell_task(config, 'rules_map', 'one_obstacle', 0)      # a worker joining later refuses
    assert isinstance(info.value, SweepError)


def test_cli_reports_setup_errors_and_failed_cells(tmp_path, capsys, monkeypatch):
    base = ['--conditions', 'rules_map', '--worlds', 'one_obstacle', '--seeds', '1', '--out',
            str(tmp_path), '--no-progress']
    assert cli.main(base + ['--scheduler', 'local:0']) == 2
    assert 'N >= 1' in capsys.readouterr().err
    monkeypatch.setattr(distributed, 'CONNECT_TIMEOUT', '2s')
    assert cli.main(base + ['--scheduler', 'tcp://127.0.0.1:9', '--episodes', '1']) == 2
    assert 'cannot reach the Dask scheduler at tcp://127.0.0.1:9' in capsys.readouterr().err

    def fail(config, out, **kw):
        raise SweepFailed([(TARGET, 'Traceback...\nValueError: boom\n')], 0, 1, out)
    monkeypatch.setattr(cli, 'run_sweep', fail)
    assert cli.main(base) == 1
    err = capsys.readouterr().err
    assert ('cell rules_map/one_obstacle/seed 1 failed twice:\nTraceback...\nValueError: boom'
            in err)
    assert 'rerun of the same command computes only the missing ones' in err
    assert not os.path.exists(os.path.join(str(tmp_path), 'report.md'))


def test_parse_scheduler():
    assert parse_scheduler('local:3') == ('local', 3)
    assert parse_scheduler('tcp://10.0.0.2:8786') == ('remote', 'tcp://10.0.0.2:8786')
    for bad in ('local:', 'local:x', 'local:-1', '', 'tcp://a b'):
        with pytest.raises(ValueError):
            parse_scheduler(bad)


def test_default_path_needs_no_dask(tmp_path):
    """The local pool runs a cell with dask unimportable (as if the extra were not installed)."""
    code = ('import sys; sys.modules["dask"] = sys.modules["distributed"] = None\n'
            'from uhlm_ros.experiments import cli\n'
            'rc = cli.main(["--conditions", "rules_map", "--worlds", "one_obstacle",'
            ' "--seeds", "1", "--episodes", "1", "--repeat", "0", "--workers", "1",'
            ' "--no-progress", "--out", sys.argv[1]])\n'
            'assert rc == 0, rc\n'
            'rc = cli.main(["--scheduler", "local:1", "--out", sys.argv[1], "--no-progress"])\n'
            'assert rc == 2, rc\n')
    proc = subprocess.run([sys.executable, '-c', code, str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert '--scheduler needs Dask: pip install .[dask]' in proc.stderr


@pytest.mark.parametrize('scheduler', [None, 'local:1'])
def test_progress_is_the_same_tqdm_bar_on_both_paths(tmp_path, capsys, scheduler):
    config = _config(conditions=('rules_map',), seeds=2)
    run_sweep(config, str(tmp_path), workers=1, scheduler=scheduler)
    err = capsys.readouterr().err
    assert 'cells: 100%' in err and '2/2' in err and 'rules_map/one_obstacle/seed' in err
    run_sweep(config, str(tmp_path), workers=1, scheduler=scheduler)
    assert '2 of 2 cells already stored, not recomputed' in capsys.readouterr().err


def test_tuning_progress_uses_the_same_bar(tmp_path, capsys, monkeypatch):
    from uhlm_ros.experiments import tune
    monkeypatch.setattr(tune, 'LEARNER_GRID', [('random', {}, {})])
    monkeypatch.setattr(tune, 'TUNING_SEEDS', (100,))
    monkeypatch.setattr(tune, 'tuning_worlds', lambda: ('one_obstacle',))
    assert tune.main(['--out', str(tmp_path / 't.json'), '--workers', '1',
                      '--grid', 'learners']) == 0
    captured = capsys.readouterr()
    assert 'candidates: 100%' in captured.err and '1/1' in captured.err
    assert 'random' in captured.out
    assert json.load(open(str(tmp_path / 't.json')))['results'][0]['learner'] == 'random'


def test_sweep_on_a_cluster_started_with_the_dask_cli(tmp_path):
    """`dask scheduler` + `dask worker` processes (as on several machines): a sweep runs; a
    worker that joins with changed code makes the next sweep refuse, naming that worker."""
    import shutil
    import time
    import uhlm_ros
    bin_dir = os.path.dirname(sys.executable)
    info = str(tmp_path / 'scheduler.json')
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([os.path.join(bin_dir, 'dask'), 'scheduler', '--host',
                               '127.0.0.1', '--port', '0', '--no-dashboard',
                               '--scheduler-file', info], **quiet)]
    try:
        deadline = time.monotonic() + 60
        while not os.path.exists(info) and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(0.5)                      # the file is complete once it parses
        address = json.load(open(info))['address']
        worker = [os.path.join(bin_dir, 'dask'), 'worker', address, '--nthreads', '1',
                  '--no-dashboard']
        procs.append(subprocess.Popen(worker, cwd=str(tmp_path), **quiet))
        out = str(tmp_path / 'out')
        args = ['--conditions', 'rules_map', '--worlds', 'one_obstacle', '--episodes', '1',
                '--repeat', '0', '--scheduler', address, '--out', out, '--no-progress']
        assert cli.main(args + ['--seeds', '2']) == 0
        assert all(_stored(out, _config(conditions=('rules_map',))).values())
        # A second machine with other code: a copy of uhlm_ros with one changed line.
        other = tmp_path / 'other'
        shutil.copytree(uhlm_ros.__path__[0], str(other / 'uhlm_ros'),
                        ignore=shutil.ignore_patterns('__pycache__'))
        with open(str(other / 'uhlm_ros' / 'navigation' / 'policy.py'), 'a') as f:
            f.write('\n# another version\n')
        # other/ first; the rest of the path stays (a colcon workspace brings sim_node there)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(other)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
        procs.append(subprocess.Popen(worker, cwd=str(tmp_path), env=env, **quiet))
        from dask.distributed import Client
        with Client(address, timeout='20s') as client:
            client.wait_for_workers(2, timeout=60)
        with pytest.raises(FingerprintMismatch) as refused:
            run_sweep(_config(conditions=('rules_map',), seeds=3), out,
                      progress=False, scheduler=address)
        message = str(refused.value)
        assert message.count('tcp://') == 1 and str(other / 'uhlm_ros') in message
        assert not os.path.exists(cell_path(out, 'rules_map', 'one_obstacle', 2))
    finally:
        for proc in reversed(procs):
            stop_process(proc)


def _worker_settings():
    import os
    import dask
    return dict(profile=dask.config.get('distributed.worker.profile.enabled'),
                tick=dask.config.get('distributed.admin.tick.interval'),
                monitor=dask.config.get('distributed.worker.memory.monitor-interval'),
                trim=os.environ.get('MALLOC_TRIM_THRESHOLD_'),
                omp=os.environ.get('OMP_NUM_THREADS'))


MARK = []       # set in this process only: a forked worker has it, a spawned one does not


def _marked():
    return bool(MARK)


def test_local_cluster_workers_are_quiet(monkeypatch):
    """local:N workers run without the profiler and with slow monitors (distributed.LOCAL_CONFIG),
    a restarted worker too; the scheduler steals no work. The Dask defaults are untouched."""
    import contextlib
    import dask
    # A worker's environment is this process's (as a local pool worker's), plus Dask's BLAS
    # settings. Earlier LocalClusters with Dask's defaults may have left MALLOC_TRIM_THRESHOLD_
    # in it (a nanny sets its pre-spawn environment in the parent): not ours to test.
    monkeypatch.delenv('MALLOC_TRIM_THRESHOLD_', raising=False)
    monkeypatch.delenv('OMP_NUM_THREADS', raising=False)
    environ = dict(os.environ)
    monkeypatch.setattr(sys.modules[__name__], 'MARK', ['set here'])
    with contextlib.ExitStack() as stack:
        client = distributed._connect('local:1', stack)
        quiet = dict(profile=False, tick='1s', monitor='1s', trim=None, omp='1')
        assert list(client.run(_worker_settings).values()) == [quiet]
        assert client.run_on_scheduler(
            lambda dask_scheduler: 'stealing' in dask_scheduler.extensions) is False
        # The first worker is a fork of this process (it has MARK set), unless this process has
        # imported rclpy (first_start_method: then spawned), ...
        forked = distributed.first_start_method() == 'fork'
        assert list(client.run(_marked).values()) == [forked]
        client.restart()              # as the nanny restarts a killed worker
        assert list(client.run(_worker_settings).values()) == [quiet]
        # ... a restarted one is spawned (a fresh interpreter).
        assert list(client.run(_marked).values()) == [False]
    assert dask.config.get('distributed.worker.profile.enabled') is True
    assert dask.config.get('distributed.worker.multiprocessing-method') == 'spawn'
    # The nanny's environment (OMP_NUM_THREADS=1, PYTHONHASHSEED) does not stay in this process.
    assert dict(os.environ) == environ


def test_a_process_with_rclpy_spawns_its_first_local_workers(monkeypatch):
    """A fork of a process running Fast DDS's native threads can hang in the child: local:N
    forks its first workers only from a process that has not imported rclpy."""
    monkeypatch.delitem(sys.modules, 'rclpy', raising=False)
    assert distributed.first_start_method() == distributed.FIRST_START
    monkeypatch.setitem(sys.modules, 'rclpy', object())
    assert distributed.first_start_method() == 'spawn'
