"""The sweep's cells on a Dask distributed cluster (``uhlm-experiments --scheduler``).

Imported only when ``--scheduler`` is given, so the default local pool works without Dask
installed (``pip install .[dask]`` adds it). ``--scheduler local:N`` starts a ``LocalCluster``
of N single-threaded worker *processes* (no dashboard; the first ones forked from this process,
so they start with everything imported); any other value is the address of a running scheduler
(``dask scheduler`` / ``dask worker tcp://host:8786``, see the README).

- Before any cell runs, every connected worker reports its code fingerprint
  (:func:`~uhlm_ros.experiments.cells.code_fingerprint`); a worker at another fingerprint
  refuses the sweep with a clear message. A worker joining later is checked by the cell task
  itself, which refuses to compute a cell under another fingerprint.
- A cell that raises is retried once (Dask ``retries=1``); a cell whose worker dies is
  rescheduled once on ``local:N`` (``allowed-failures`` 1; a remote scheduler uses its own
  setting, default 3). Then it is reported with its traceback; the other cells still land.
- Results flow back to the submitting process, which writes the cell files as soon as each
  cell completes: a worker killed mid-sweep loses only its in-flight cells.
"""
import contextlib
import logging
import multiprocessing
import os
import sys
import traceback
import uuid

from uhlm_ros.experiments.cells import code_fingerprint, compute_cell, SweepError

LOCAL_PREFIX = 'local:'
CONNECT_TIMEOUT = '20s'
WAIT_FOR_WORKERS = 60.0           # seconds to wait for a first worker on a remote scheduler
# Dask settings of a ``local:N`` cluster (a remote cluster keeps its own; docs/distributed.md
# gives the environment variables that do the same for `dask worker`): LOCAL_CONFIG.
LOCAL_RULES = {
    # Only the executing cell sits on a worker (saturation 1.0), so a killed worker loses only
    # that cell; a dead worker's cell is rescheduled once, like a raised one.
    'distributed.scheduler.allowed-failures': 1,
    'distributed.scheduler.worker-saturation': 1.0,
}
QUIET_WORKERS = {
    # Quiet workers. A worker's background threads share the cores
    # and the GIL with the cell it computes: by default the statistical profiler samples every
    # 10 ms, the event-loop tick runs every 20 ms and the memory and system monitors every
    # 100 and 500 ms. Together they cost 1.3-2 s of CPU per 40 bench_sweep cells here (4-7 %
    # of the cells' own CPU); with these settings 0.35 s (1 %). See docs/distributed.md.
    'distributed.worker.profile.enabled': False,
    'distributed.admin.tick.interval': '1s',
    'distributed.admin.system-monitor.interval': '5s',
    'distributed.worker.memory.monitor-interval': '1s',
    # No queued tasks sit on workers (saturation 1.0), no data is replicated: nothing to
    # steal or to rebalance. No HTTP routes either: the dashboard is off already.
    'distributed.scheduler.work-stealing': False,
    'distributed.scheduler.active-memory-manager.start': False,
    'distributed.scheduler.http.routes': [],
    'distributed.worker.http.routes': [],
    # The workers' environment as the local pool's, one BLAS thread per worker process, but
    # without MALLOC_TRIM_THRESHOLD_ (Dask's default sets it, which changes how glibc malloc
    # returns memory and would make a cell's speed differ between the two engines). The BLAS
    # variables take effect in a spawned (restarted) worker only: a forked one has numpy's
    # BLAS loaded already, with this process's thread count, as a local pool worker has.
    'distributed.nanny.pre-spawn-environ': {'OMP_NUM_THREADS': 1, 'MKL_NUM_THREADS': 1,
                                            'OPENBLAS_NUM_THREADS': 1},
}
LOCAL_CONFIG = dict(LOCAL_RULES, **QUIET_WORKERS)
# How a ``local:N`` cluster starts its worker processes: the first ones by fork, a restarted
# one by spawn (see _connect; 'fork' exists on Linux and macOS, else spawn everywhere).
FIRST_START = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else 'spawn'
RESTART = 'spawn'


def first_start_method():
    """FIRST_START, but spawn in a process that has imported rclpy: a ROS context runs Fast
    DDS's native threads, and a fork of a process with threads that hold locks can hang in the
    child (seen once in CI: a forked worker never reported back to its nanny, in a pytest process
    that had run in-process ROS tests). ``uhlm-experiments`` never imports rclpy, so its
    clusters still fork (the start-up figures of docs/distributed.md)."""
    return 'spawn' if 'rclpy' in sys.modules else FIRST_START


class FingerprintMismatch(SweepError):
    """A worker has the package installed at another code fingerprint."""


def parse_scheduler(value):
    """``'local:N'`` -> ('local', N); an address -> ('remote', address); else ValueError."""
    value = (value or '').strip()
    if value.startswith(LOCAL_PREFIX):
        try:
            n = int(value[len(LOCAL_PREFIX):])
        except ValueError:
            n = 0
        if n < 1:
            raise ValueError('--scheduler local:N needs N >= 1 worker processes, got %r'
                             % value)
        return 'local', n
    if not value or ' ' in value:
        raise ValueError('--scheduler needs local:N or a scheduler address such as '
                         'tcp://host:8786, got %r' % value)
    return 'remote', value


def worker_fingerprint():
    """What a worker reports before any cell runs: its code fingerprint and package path."""
    import uhlm_ros
    return dict(code=code_fingerprint(), package=uhlm_ros.__path__[0])


def check_fingerprints(client, code):
    """Refuse the sweep unless every connected worker reports fingerprint ``code``."""
    try:
        reports = client.run(worker_fingerprint, on_error='return')
    except Exception as exc:       # e.g. a worker cannot unpickle the check: no uhlm_ros there
        raise FingerprintMismatch('refusing to run: a Dask worker cannot report its code '
                                  'fingerprint (%s: %s); install uhlm_ros at fingerprint %s on '
                                  'every worker' % (type(exc).__name__, exc, code))
    if not reports:
        raise SweepError('no Dask worker is connected to the scheduler; start some with '
                         '`dask worker %s`' % client.scheduler.address)
    bad = []
    for address, report in sorted(reports.items()):
        if isinstance(report, BaseException):
            bad.append('%s cannot report a fingerprint (%s: %s; is uhlm_ros installed there?)'
                       % (address, type(report).__name__, report))
        elif report['code'] != code:
            bad.append('%s has %s (uhlm_ros at %s)' % (address, report['code'],
                                                       report['package']))
    if bad:
        raise FingerprintMismatch(
            'refusing to run: this sweep has code fingerprint %s but worker %s; install the '
            'same uhlm_ros code on every worker (pip install .[dask] from the same commit)'
            % (code, '; worker '.join(bad)))
    return reports


def cell_task(config, condition, world, seed, cell_fn=None):
    """The task a worker runs: refuse another code fingerprint, then compute the cell."""
    here = code_fingerprint()
    if here != config.code:
        raise FingerprintMismatch('worker has code fingerprint %s, the sweep %s: cell %s/%s/%d '
                                  'refused' % (here, config.code, condition, world, seed))
    return compute_cell(config, condition, world, seed, cell_fn)


def _restore_environ(saved):
    for key in set(os.environ) - set(saved):
        del os.environ[key]
    os.environ.update(saved)


def _connect(scheduler, stack):
    """A client of ``scheduler`` (and its LocalCluster), both closed by ``stack``."""
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise SweepError('--scheduler needs Dask: pip install .[dask] (%s)' % exc)
    kind, target = parse_scheduler(scheduler)
    if kind == 'local':
        # A Nanny sets its pre-spawn environment (OMP_NUM_THREADS=1, PYTHONHASHSEED, ...) in
        # this process's os.environ before it starts a worker, and leaves it there: put the
        # environment back when the cluster is gone, so a later local pool (or anything else
        # this process starts) does not inherit Dask's settings.
        stack.callback(_restore_environ, dict(os.environ))
        # The first workers are forks of this process: they start with
        # distributed, numpy and uhlm_ros already imported, so a cluster's start-up costs
        # about one import of distributed here (0.25 s of CPU) instead of a forkserver and
        # workers that import everything again (1 s and more). Only the first workers fork,
        # while the calling thread waits in LocalCluster(): no other thread of ours writes
        # then. A worker the nanny restarts later (killed mid-sweep) is spawned: a fork at
        # that moment could copy a lock another thread holds (the progress bar's stderr).
        stack.enter_context(dask.config.set(dict(LOCAL_CONFIG, **{
            'distributed.worker.multiprocessing-method': first_start_method()})))
        cluster = LocalCluster(n_workers=target, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL)
        stack.callback(cluster.close)
        stack.enter_context(dask.config.set({
            'distributed.worker.multiprocessing-method': RESTART}))
        client = Client(cluster)
        stack.callback(client.close)
        return client
    try:
        client = Client(target, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise SweepError('cannot reach the Dask scheduler at %s: %s' % (target, exc))
    stack.callback(client.close)
    try:
        client.wait_for_workers(1, timeout=WAIT_FOR_WORKERS)
    except Exception:                   # distributed raises TimeoutError
        raise SweepError('no Dask worker joined the scheduler at %s within %.0f s; start one '
                         'with `dask worker %s`' % (target, WAIT_FOR_WORKERS, target))
    return client


def _error_text(future):
    exc = future.exception()
    return ''.join(traceback.format_exception(type(exc), exc, future.traceback()))


def dask_results(config, todo, scheduler, cell_fn=None, note=None):
    """Yield (cell, record, None) or (cell, None, traceback) for every cell of ``todo``."""
    with contextlib.ExitStack() as stack:
        client = _connect(scheduler, stack)        # a clear SweepError without Dask
        from dask.distributed import as_completed
        reports = check_fingerprints(client, config.code)
        if note is not None:
            note('dask: %d worker(s) at %s, all at code fingerprint %s'
                 % (len(reports), client.scheduler.address, config.code))
        run = uuid.uuid4().hex[:8]
        # All cells in one graph (client.map): the scheduler sees a group of len(todo) tasks
        # at once, so for more than 2 x threads cells it treats them as root tasks and queues
        # them, handing a worker its next cell only when it is free (worker-saturation 1.0).
        # Cells submitted one by one were not queued until the group had grown past 2 x
        # threads: the first ones went straight to the workers, two to a worker, and a killed
        # worker took a waiting cell's reschedule with it.
        keys = ['uhlm-cell-%s-%s-%s-%03d-%s' % (config.code, c, w, s, run) for c, w, s in todo]
        n = len(todo)
        cells = list(todo)
        futures = dict(zip(client.map(cell_task, [config] * n, *zip(*cells), [cell_fn] * n,
                                      key=keys, retries=1, pure=False), cells))
        for future in as_completed(futures):
            cell = futures.pop(future)
            if future.status == 'finished':
                yield cell, future.result(), None
            else:
                yield cell, None, _error_text(future)
            future.release()
