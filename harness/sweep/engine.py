"""A sweep's cells on Dask distributed: a ``LocalCluster`` of worker processes, or an existing scheduler.

Each cell is one task (:func:`harness.sweep.cells.run_cell`), submitted with Dask's ``retries`` and gathered
with ``as_completed``; a worker lost mid-task has its task run again elsewhere by the scheduler (the task is
idempotent: same parameters, same record). Every finished cell is written at once, atomically, to
``OUT/cells/<cell_id>.json``, so an interruption loses only the cells under way, and ``resume`` skips the
cells whose record is complete. Nothing but the task's arguments goes to a worker and nothing but the
record comes back: no shared file system is needed.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.atomic import write_json
from harness.errors import HarnessError
from harness.sweep import outputs
from harness.sweep.cells import CELL_FAILED, CELL_OK, NOT_RUN, Cell, cells_of, entrant_of, run_cell
from harness.sweep.spec import Spec

#: Times Dask runs a cell again after it raised (the cell catches what its synthesis and runs raise, so
#: this is for the machinery: a worker's disk full, a killed sandbox...); a lost worker's tasks are
#: rescheduled by the scheduler itself (``distributed.scheduler.allowed-failures``).
RETRIES = 2
#: How long a sweep on a scheduler waits for its first worker (the cells' thread budget is set from the
#: workers there, and a worker started with the scheduler registers a second or so after it).
WORKER_WAIT_S = 60.0


@dataclass
class SweepResult:
    """What :func:`run` did.

    Attributes
    ----------
    out_dir : Path
    spec : Spec
    records : list of dict
        Every cell's record (those of earlier runs too, with ``resume``), in the grid's order.
    ran, skipped, failed : int
        Cells run now, cells skipped as complete (``resume``), cells that failed (of those run now).
    wall_s : float
    workers : list of dict
        The workers the scheduler had (address, host, threads, memory limit).
    threads : int or None
        Each cell's thread budget (:func:`cell_threads`); None: the contest's and the libraries' own.
    """

    out_dir: Path
    spec: Spec | None = None
    records: list[dict[str, Any]] = field(default_factory=list)
    ran: int = 0
    skipped: int = 0
    failed: int = 0
    wall_s: float = 0.0
    workers: list[dict[str, Any]] = field(default_factory=list)
    threads: int | None = None


def cell_path(out_dir: Path, cell_id: str) -> Path:
    return Path(out_dir) / "cells" / f"{cell_id}.json"


def load_record(path: Path) -> dict[str, Any] | None:
    """A cell's record, or None where there is none or it cannot be read."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def is_complete(record: dict[str, Any] | None) -> bool:
    """Whether a cell's record needs no new run: it was made and every entrant's row is there."""
    return bool(record) and record.get("status") == CELL_OK and all(r.get("status") != NOT_RUN
                                                                    for r in record.get("rows", []))


def failed_record(cell: Cell, entrants, reason: str) -> dict[str, Any]:
    """The record of a cell whose task could not finish (the worker lost too often, the task raised)."""
    return {"cell_id": cell.cell_id, "challenge": cell.challenge, "point": cell.point, "seed": cell.seed,
            "status": CELL_FAILED, "reason": reason[:500],
            "rows": [{"entrant": e.name, "entrant_kind": e.kind, "status": NOT_RUN, "reason": "the cell failed",
                      "metrics": {}, "submitted": {}} for e in entrants]}


#: Dask settings of the local cluster's workers. A cell is seconds to minutes of one core's work, and on a
#: node whose every core runs a cell, whatever a worker does besides (its statistical profiler sampling every
#: thread's stack each 10 ms, its system monitor every 0.5 s, its memory monitor every 0.1 s) preempts a
#: cell and takes the GIL from it. None of it serves a sweep (no dashboard is watched; the memory limit stays
#: checked, each second), so the profiler is off and the monitors poll less often.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                       "distributed.admin.system-monitor.interval": "2s",
                       "distributed.worker.memory.monitor-interval": "1s"}


@contextlib.contextmanager
def client_for(jobs: int | None, scheduler: str | None):
    """A Dask client: of the cluster at ``scheduler`` once a worker has joined it (:data:`WORKER_WAIT_S`), or of a
    new ``LocalCluster`` of ``jobs`` worker processes (one thread each: a cell's runs use the cores themselves)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise HarnessError(f"cannot reach the Dask scheduler at {scheduler} ({exc})",
                               hint="start one (dask scheduler; dask worker ADDRESS) or leave --scheduler out")
        with client:
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                raise HarnessError(f"no worker joined the Dask scheduler at {scheduler} in {WORKER_WAIT_S:g} s",
                                   hint=f"start one: dask worker {scheduler}") from None
            yield client
        return
    import dask

    n = jobs or os.cpu_count() or 1
    with dask.config.set(LOCAL_WORKER_CONFIG), LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def cell_threads(workers: list[dict[str, Any]], threads: int | None = None) -> int | None:
    """Each cell's thread budget: ``threads`` when given; else 1 when some node runs more than one worker
    thread (so that N workers use N cores, not N times all of them), else None (a lone worker's cell may
    use every core of its node)."""
    if threads is not None:
        return int(threads)
    per_host: dict[Any, int] = {}
    for w in workers:
        per_host[w.get("host")] = per_host.get(w.get("host"), 0) + int(w.get("nthreads") or 1)
    return 1 if any(n > 1 for n in per_host.values()) else None


def _workers(client) -> list[dict[str, Any]]:
    info = client.scheduler_info().get("workers", {})
    return [{"address": a, "host": w.get("host"), "nthreads": w.get("nthreads"), "memory_limit": w.get("memory_limit")}
            for a, w in info.items()]


def prepare(spec: Spec, out_dir: Path, resume: bool) -> tuple[list[Cell], dict[str, dict]]:
    """The cells of ``spec`` and the complete records already in ``out_dir`` (``resume``).

    Raises
    ------
    HarnessError
        ``out_dir`` holds cells of a sweep and ``resume`` is not given; or it holds another spec's sweep.
    """
    cells = cells_of(spec)
    found = sorted((Path(out_dir) / "cells").glob("*.json"))
    if found and not resume:
        raise HarnessError(f"holds the cells of a sweep ({len(found)})", path=out_dir,
                           hint="give --resume to complete it, or another --out folder")
    ids = {c.cell_id for c in cells}
    done = {}
    for path in found:
        record = load_record(path)
        if record is not None and record.get("cell_id") in ids and is_complete(record):
            done[record["cell_id"]] = record
    return cells, done


def run(spec: Spec, out_dir: str | os.PathLike, *, jobs: int | None = None, scheduler: str | None = None,
        resume: bool = False, cache_dir: str | os.PathLike | None = None, threads: int | None = None,
        no_sandbox: bool = False, allow_weak_limits: bool = False, on_cell: Callable[[dict, SweepResult], None] | None = None,
        on_start: Callable[[int, int], None] | None = None) -> SweepResult:
    """Run a sweep and write its outputs (``sweep.csv``, ``sweep.json``, ``report.html``) into ``out_dir``.

    Parameters
    ----------
    spec : Spec
    out_dir : path-like
        The sweep's folder: ``cells/`` (a record per cell), then the outputs.
    jobs : int, optional
        Worker processes of the local cluster (default: the core count); ignored with ``scheduler``.
    scheduler : str, optional
        The address of an existing Dask scheduler (``tcp://host:8786``).
    resume : bool
        Skip the cells of ``out_dir`` whose records are complete.
    cache_dir : path-like, optional
        Where workers keep the contests they synthesise (default: ``OUT/cache`` on a local cluster, each
        worker's :func:`harness.sweep.cells.default_cache_dir` on a scheduler's).
    threads : int, optional
        Each cell's thread budget (:func:`harness.io.threads.limited`; default :func:`cell_threads`: 1 when
        a node runs more than one worker).
    no_sandbox, allow_weak_limits : bool
        As ``harness run``'s.
    on_cell : callable, optional
        Called with each finished cell's record and the result so far (the command's progress bar).
    on_start : callable, optional
        Called with (cells to run, cells skipped) before the first task.

    Returns
    -------
    SweepResult
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    cells, done = prepare(spec, out_dir, resume)
    entrants = [entrant_of(e) for e in spec.entrants]
    todo = [c for c in cells if c.cell_id not in done]
    result = SweepResult(out_dir, spec, skipped=len(done))
    records = dict(done)
    if cache_dir is None and scheduler is None:
        cache_dir = out_dir / "cache"
    outputs.write_meta(out_dir, spec, result, started=True)
    if on_start is not None:
        on_start(len(todo), len(done))
    try:
        if todo:
            with client_for(jobs, scheduler) as client:
                result.workers = _workers(client)
                result.threads = cell_threads(result.workers, threads)
                _gather(client, todo, entrants, cache_dir, records, result, no_sandbox, allow_weak_limits, on_cell)
    finally:
        result.records = [records[c.cell_id] for c in cells if c.cell_id in records]
        result.wall_s = time.perf_counter() - t0
        outputs.write_csv(out_dir, spec, result.records)
    outputs.write_meta(out_dir, spec, result)
    from harness.sweep import report

    report.write(out_dir, spec, result.records)
    return result


def _gather(client, todo, entrants, cache_dir, records, result, no_sandbox, allow_weak_limits, on_cell) -> None:
    """Submit every cell, write each record as it comes (any order), cancel what is left on an interruption."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    futures = {client.submit(run_cell, cell, entrants, None if cache_dir is None else str(cache_dir),
                             threads=result.threads, no_sandbox=no_sandbox, allow_weak_limits=allow_weak_limits, retries=RETRIES,
                             key=f"harness-cell-{cell.cell_id}-{token}", pure=False): cell for cell in todo}
    try:
        for future in as_completed(futures):
            cell = futures[future]
            try:
                record = future.result()
            except Exception as exc:  # noqa: BLE001 -- KilledWorker, a task that raised RETRIES + 1 times
                record = failed_record(cell, entrants, f"the task failed: {type(exc).__name__}: {exc}")
            record = outputs.finite(record)
            write_json(cell_path(result.out_dir, cell.cell_id), record)
            records[cell.cell_id] = record
            result.ran += 1
            result.failed += record.get("status") != CELL_OK
            if on_cell is not None:
                on_cell(record, result)
    finally:
        client.cancel(list(futures), force=True)
