"""Where the plan's cells run: one after another in this process (`local`), several at once in
worker processes pinned to their own cores (`local` with jobs > 1), or as Ray tasks (`ray`).

With `seeds_together` (local backend), the cells that differ only by seed first train in one vmapped
program per group (`cells.train_together`, as `train --num-seeds`), the groups dealt out to the workers
like cells; each cell then finds its run finished and is evaluated as any other.

All run the same function per cell (`run_cell`: train or reuse, then evaluate) with the same retry
(`with_retry`: a failed cell is tried once more, then reported with its error), and write the same
run directories and raw records. With jobs > 1 the cores this process may use are dealt out to the
workers (worker i gets cores i, i + jobs, ...) before JAX starts in them; on this 2-core machine
two pinned trainings give more steps per second together than one training on both cores
(`benchmarks/pinned_jobs.py`). Under Ray each cell is a task holding `cpus_per_cell` CPUs, on a
running cluster (`address`, e.g. "auto" or "ray://head:10001") or, without one, on a local instance
started for the plan; the run and output directories must then be on a filesystem every node sees,
and every node needs this package installed (`pip install 'uavsearch[ray]'`).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import pathlib
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from uavsearch.experiments.reproduce import plan
from uavsearch.compiled import release_if_crowded
from uavsearch.experiments.reproduce.cells import (Budget, evaluate_cell, evaluate_table4, keep_checkpoint,
                                                   kept_elsewhere, recorded, train_cell, train_together)
from uavsearch.algorithms.common.rundir import RunDir

BACKENDS = ("local", "ray")


def finished(run_dir: pathlib.Path) -> bool:
    """Whether run_dir holds a finished training."""
    return RunDir(run_dir).finished


def run_cell(cell: plan.Cell, runs: pathlib.Path, raw: pathlib.Path, budget: Budget, table4: bool,
             progress: bool, train: bool, commit: str) -> dict:  # fmt: skip
    """Train (or reuse) and evaluate one cell; returns its status. With train=False a cell whose run
    is not finished is left alone and reported "missing", or "done" while its earlier raw records stand (a
    cell trained again, its run started afresh in an empty run directory). A cell whose run is not on this machine but
    whose raw records were made on this budget is done: its records are kept as they are (a committed
    reproduction on a fresh clone). An evaluated cell's chosen checkpoint is kept beside the raw records
    (`cells.keep_checkpoint`). `commit` (the plan's) goes in the raw records."""
    t0 = time.perf_counter()
    if (record := kept_elsewhere(cell, runs, raw, budget, table4)) is not None:
        return {"cell": cell.name, "status": "done", "train_steps": record["identity"]["train_steps"],
                "wall_clock_s": 0.0, "run": "not on this machine: its raw records are reused"}  # fmt: skip
    if not train and not finished(runs / cell.name):
        if (record := recorded(cell, raw, budget, table4)) is not None:  # trained again: its records stand till then
            return {"cell": cell.name, "status": "done", "train_steps": record["identity"]["train_steps"], "wall_clock_s": 0.0,
                    "run": "training again here: its earlier records stand until it has finished"}  # fmt: skip
        return {"cell": cell.name, "status": "missing"}
    last = train_cell(cell, runs, budget, progress)
    keep_checkpoint(evaluate_cell(cell, runs, raw, budget, commit), raw.parent)
    if table4:
        evaluate_table4(cell, runs, raw, budget, commit)
    return {"cell": cell.name, "status": "done", "train_steps": last["step"], "wall_clock_s": round(time.perf_counter() - t0, 1)}


def failed(cell: plan.Cell, attempts: int, e: BaseException, **detail) -> dict:
    """The status of a cell that failed `attempts` times, the last time with `e`."""
    return {"cell": cell.name, "status": "failed", "attempts": attempts, "error": f"{type(e).__name__}: {e}", **detail}


def with_retry(fn, *args, attempts: int = 2) -> dict:
    """fn(*args), tried up to `attempts` times; the last error becomes a failed status."""
    for _ in range(attempts):
        try:
            return fn(*args)
        except Exception as e:  # noqa: BLE001 - a failed cell must not stop the plan; its error is reported
            error, detail = e, traceback.format_exc()
    return failed(args[0], attempts, error, traceback=detail)


def _task(*args) -> dict:
    """One cell with its retry (what every backend runs), then the process's compiled programs dropped
    if they crowd its memory mappings (`compiled.release_if_crowded`: a worker runs many cells)."""
    try:
        return with_retry(run_cell, *args)
    finally:
        release_if_crowded()


def _group_task(*args) -> dict:
    """One seed group's training (`cells.train_together`) with the cells' retry and memory release."""
    try:
        return with_retry(train_together, *args)
    finally:
        release_if_crowded()


def run_groups(tasks: list[tuple], jobs: int = 1) -> list[dict]:
    """Each (group, runs, budget, progress) task's training in turn here, or in `jobs` pinned workers."""
    return [_group_task(*t) for t in tasks] if jobs == 1 else run_pinned(_group_task, tasks, jobs, announce=True)


def run_local(tasks: list[tuple], jobs: int = 1) -> list[dict]:
    """Each task's cell in turn in this process, or with jobs > 1 in `jobs` pinned worker processes
    (a line on stderr as each cell ends, in place of the progress bars)."""
    return [_task(*t) for t in tasks] if jobs == 1 else run_pinned(_task, tasks, jobs, announce=True)


def core_groups(jobs: int) -> list[list[int]]:
    """The cores this process may use, dealt out to `jobs` workers."""
    cores = sorted(os.sched_getaffinity(0))
    if not 1 <= jobs <= len(cores):
        raise ValueError(f"jobs={jobs!r} must be between 1 and the {len(cores)} cores this process may use")
    return [cores[i::jobs] for i in range(jobs)]


def _pin(slots) -> None:
    """A worker's initializer: take one group of cores and keep to it (before JAX's first computation
    sizes its thread pool)."""
    os.sched_setaffinity(0, slots.get())


def _pinned(fn, *args) -> dict:
    """fn(*args) in a pinned worker, its status naming the worker's cores."""
    return {**fn(*args), "cores": sorted(os.sched_getaffinity(0))}


def run_pinned(fn, tasks: list[tuple], jobs: int, announce: bool = False) -> list[dict]:
    """fn(*task) for every task in `jobs` spawned worker processes, each pinned to its own cores;
    returns the statuses in the tasks' order (`announce`: a line on stderr as each one ends). A
    worker that dies fails its task and those still queued."""
    groups = core_groups(jobs)
    ctx = multiprocessing.get_context("spawn")  # JAX's threads do not survive a fork
    slots = ctx.Queue()
    for g in groups:
        slots.put(g)
    statuses = {}
    with ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_pin, initargs=(slots,)) as pool:
        futures = {pool.submit(_pinned, fn, *t): i for i, t in enumerate(tasks)}
        for f in as_completed(futures):
            i = futures[f]
            try:
                statuses[i] = f.result()
            except BrokenProcessPool as e:
                statuses[i] = failed(tasks[i][0], 1, e)
            if announce:
                print(f"{statuses[i]['cell']}: {statuses[i]['status']} ({len(statuses)}/{len(tasks)})", file=sys.stderr, flush=True)
    return [statuses[i] for i in range(len(tasks))]


def run_ray(tasks: list[tuple], address: str | None = None, cpus_per_cell: float = 1.0) -> list[dict]:
    """Each task's cell as a Ray task; returns the statuses in the tasks' order. A task lost to the
    cluster itself (a dead worker or node) is reported failed with Ray's error."""
    try:
        import ray
    except ImportError:
        raise ValueError("backend='ray' needs Ray: pip install 'uavsearch[ray]'") from None
    if cpus_per_cell <= 0:
        raise ValueError(f"cpus_per_cell={cpus_per_cell!r} must be > 0")
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    remote = ray.remote(num_cpus=cpus_per_cell, max_retries=1)(_task)
    refs = [remote.remote(*t) for t in tasks]
    statuses = []
    for t, ref in zip(tasks, refs):
        try:
            statuses.append(ray.get(ref))
        except ray.exceptions.RayError as e:
            statuses.append(failed(t[0], 2, e))
    return statuses
