"""Where cells run: a local process pool (the default), in-process (one worker) or a Dask
cluster (``scheduler``, :mod:`.distributed`), with one retry per cell and a progress bar.
Every path yields results to the submitting process, which alone writes the cell files: workers
need no shared file system.
"""
from dataclasses import replace
import multiprocessing
import os
import time

from uhlm_ros.experiments.cells import (cell_name, compute_cell, load_cell, run_cell,
                                        store_cell, SweepFailed)
from uhlm_ros.experiments.headless import run_fleet, RunConfig
from uhlm_ros.experiments.registry import CONDITIONS, GYM_LEARNERS

# Seconds a worker process takes to start and import the models (spawn), measured on 2 cores.
WORKER_START = 1.5


def estimate(config, out_dir, workers=2):
    """(seconds, cells to compute) of the cells of ``config`` not yet stored in ``out_dir``:
    one learning episode of each condition in each world (seed 0) is timed in this process and
    scaled to the cells' episodes (learning, frozen and unfrozen), over ``workers``."""
    todo = [(c, w, s) for c, w, s in config.cells()
            if load_cell(out_dir, config, c, w, s) is None]
    per_cell = {}
    for c, w in sorted({(c, w) for c, w, _ in todo}):
        per_cell[(c, w)] = _time_cell(config, c, w)
    total = sum(per_cell[(c, w)] for c, w, _ in todo)
    workers = max(1, min(workers, len(todo)))
    return (total / workers + (WORKER_START * workers if todo else 0.0)), len(todo)


def _time_cell(config, condition, world):
    """Seconds one cell of ``condition`` in ``world`` takes, from one timed learning episode
    (seed 0) scaled to the cell's episodes, or to its steps under a step budget; a deep-RL
    condition is timed over a short training run of its own (its updates dominate)."""
    cond = CONDITIONS[condition]
    frozen = config.repeat * (2 + len(config.held_out))        # frozen, unfrozen, held out
    t0 = time.perf_counter()
    if cond.learner in GYM_LEARNERS:
        probe = replace(config, budget=min(config.budget or 1000, 1000), repeat=0,
                        held_out=())
        rec = run_cell(probe, condition, world, 0)
        steps = sum(r['steps'] for r in rec['phases']['learn']['episodes'])
        per_step = (time.perf_counter() - t0) / max(1, steps)
        per_episode = per_step * steps / max(1, len(rec['phases']['learn']['episodes']))
    else:
        fleet = run_fleet(RunConfig(world=world, episodes=1, seed=0, learner=cond.learner,
                                    controller=config.controller(condition),
                                    critic=dict(cond.critic)))
        per_episode = time.perf_counter() - t0
        # the episode's control periods: its longest-running robot's steps
        per_step = per_episode / max(1, max(rec.episodes[-1].steps for _, rec, _ in fleet))
    if config.budget:
        return per_step * config.budget + per_episode * frozen
    return per_episode * (config.episodes + frozen)


def _guarded(args):
    """Pool task: ('ok', record) or ('error', traceback text), so a failure is a result."""
    import traceback
    try:
        return 'ok', compute_cell(*args)
    except Exception:
        return 'error', traceback.format_exc()


def _local_results(config, todo, workers, cell_fn, note):
    """Yield (cell, record, None) or (cell, None, traceback) per cell, each tried twice."""
    attempts = {cell: 0 for cell in todo}
    if workers <= 1 or len(todo) <= 1:
        for cell in todo:
            while True:
                attempts[cell] += 1
                status, value = _guarded((config,) + cell + (cell_fn,))
                if status == 'ok' or attempts[cell] >= 2:
                    break
                note('cell %s failed, retrying once' % cell_name(*cell))
            yield (cell, value, None) if status == 'ok' else (cell, None, value)
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool
    ctx = multiprocessing.get_context('spawn')
    pending = list(todo)
    while pending:       # a pool broken by a killed worker is replaced (once per cell attempt)
        pool = ProcessPoolExecutor(workers, mp_context=ctx)
        try:
            futures = {}
            for cell in pending:
                attempts[cell] += 1
                futures[pool.submit(_guarded, (config,) + cell + (cell_fn,))] = cell
            pending, broken = [], False
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    cell = futures.pop(fut)
                    try:
                        status, value = fut.result()
                    except BrokenProcessPool:
                        # Every queued cell fails with the pool, not only the in-flight ones.
                        status, value, broken = 'error', 'a local worker process died', True
                    if status == 'ok':
                        yield cell, value, None
                    elif attempts[cell] >= 2:
                        yield cell, None, value
                    elif broken:
                        pending.append(cell)
                    else:
                        note('cell %s failed, retrying once' % cell_name(*cell))
                        attempts[cell] += 1
                        futures[pool.submit(_guarded, (config,) + cell + (cell_fn,))] = cell
            if pending:
                note('a local worker process died: %d unfinished cells go to a new pool'
                     % len(pending))
        finally:       # on an interrupt, queued cells are dropped instead of waited for
            pool.shutdown(wait=True, cancel_futures=True)


def run_sweep(config, out_dir, workers=2, progress=True, scheduler=None, cell_fn=None):
    """Run every cell not yet stored in ``out_dir/cells``; return (records, n_computed).

    ``scheduler``: None (local processes, ``workers`` of them), ``'local:N'`` (a Dask
    ``LocalCluster`` of N worker processes) or a Dask scheduler address (``tcp://host:8786``).
    A failing cell is retried once; cells failing twice raise :class:`SweepFailed` after every
    other cell is stored. ``cell_fn(config, condition, world, seed)`` replaces :func:`run_cell`
    (tests inject failures with it; it must be importable on the workers).
    """
    from uhlm_ros.progress import progress as progress_bar
    os.makedirs(os.path.join(out_dir, 'cells'), exist_ok=True)
    cells = config.cells()
    todo = [(c, w, s) for c, w, s in cells if load_cell(out_dir, config, c, w, s) is None]
    failures = []
    computed = 0
    with progress_bar(len(todo), desc='cells', unit='cell', disable=not progress) as bar:

        def note(line):          # a line above the bar, on the bar's stream (quiet if disabled)
            if not bar.disable:
                bar.write(line, file=bar.fp)
        if len(todo) < len(cells):
            note('%d of %d cells already stored, not recomputed'
                 % (len(cells) - len(todo), len(cells)))
        if todo:
            if scheduler:
                from uhlm_ros.experiments.distributed import dask_results
                results = dask_results(config, todo, scheduler, cell_fn, note)
            else:
                results = _local_results(config, todo, workers, cell_fn, note)
            for cell, record, error in results:
                if record is not None:
                    store_cell(out_dir, record)
                    computed += 1
                else:
                    failures.append((cell, error))
                    note('cell %s failed twice' % cell_name(*cell))
                bar.set_postfix_str(cell_name(*cell), refresh=False)
                bar.update(1)
    if failures:
        raise SweepFailed(failures, computed, len(cells), out_dir)
    records = [load_cell(out_dir, config, c, w, s) for c, w, s in cells]
    if any(r is None for r in records):
        raise RuntimeError('some cells were not written to %s' % out_dir)
    return records, computed
