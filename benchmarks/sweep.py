"""Scaling of harness sweep on Dask: 2 workers against 1 on the same cells, Dask's overhead per task, and the
peak memory of a worker.

Usage::

    python benchmarks/sweep.py                      # a built-in spec: 6 tiny C1 cells, c1_best
    python benchmarks/sweep.py --spec SPEC.toml     # any spec (its cells, cold caches each time)

In one process: the spec's cells run on a ``LocalCluster`` of 1 worker, then of 2 (each with a fresh contest
cache, so both synthesise every cell), through the engine's own task (:func:`harness.sweep.cells.run_cell`),
``client.submit`` and ``as_completed``. It prints

- each run's wall time from the first submission to the last record, and the speed-up (target >= 1.7 on
  2 cores);
- Dask's overhead per task: (wall time of the 1-worker run - the sum of the cells' own times) / cells, and
  the round trip of an empty task (target < 0.3 s);
- each worker's peak resident memory (the sandboxed solvers are separate processes, in their own cgroups:
  their peaks are the rows' ``peak_mem_mb``);
- the load average, since other jobs on the machine change every figure but the ratio less.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.sweep import cells, engine, spec as specs  # noqa: E402

SPEC = """\
name = "scaling"
preset = "tiny"
challenges = ["c1"]
duration_s = 3.0
entrants = ["c1_best"]
[axes]
noise_std_dn = [2, 3, 4, 5, 6, 7]
"""


def peak_rss_mb() -> float:
    """This process' peak resident memory, MB (run on each worker by ``client.run``)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed_run(spec: specs.Spec, workers: int) -> dict:
    """The spec's cells on a local cluster of ``workers``: wall time, the cells' own times, worker peaks."""
    from distributed import as_completed

    todo = cells.cells_of(spec)
    entrants = [cells.entrant_of(e) for e in spec.entrants]
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as cache, engine.client_for(workers, None) as client:
        t0 = time.perf_counter()
        futures = [client.submit(cells.run_cell, c, entrants, cache, pure=False) for c in todo]
        records = [f.result() for f in as_completed(futures)]
        wall = time.perf_counter() - t0
        t1 = time.perf_counter()
        client.gather([client.submit(int, k, pure=False) for k in range(100)])
        empty = (time.perf_counter() - t1) / 100
        peaks = client.run(peak_rss_mb)
    return {"wall_s": wall, "cells_s": sum(r.get("cell_s", 0.0) for r in records), "n": len(records),
            "failed": sum(r["status"] != "ok" for r in records), "empty_task_s": empty, "peaks_mb": peaks}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spec", type=Path, help="a sweep spec (default: the built-in one)")
    args = parser.parse_args(argv)
    if args.spec:
        spec = specs.load(args.spec)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp, "scaling.toml")
            path.write_text(SPEC)
            spec = specs.load(path)
    one, two = timed_run(spec, 1), timed_run(spec, 2)
    print(f"{one['n']} cells ({spec.name}); failed: {one['failed']} (1 worker), {two['failed']} (2 workers)")
    print(f"1 worker : {one['wall_s']:7.1f} s (cells' own time {one['cells_s']:.1f} s)")
    print(f"2 workers: {two['wall_s']:7.1f} s (cells' own time {two['cells_s']:.1f} s)")
    print(f"speed-up 2 workers / 1: {one['wall_s'] / two['wall_s']:.2f} (target >= 1.7 on 2 cores)")
    print(f"Dask overhead per task (1 worker: wall - cells' own time, per cell): "
          f"{(one['wall_s'] - one['cells_s']) / one['n']:.3f} s; an empty task's round trip: "
          f"{one['empty_task_s'] * 1e3:.1f} ms (target < 0.3 s)")
    for label, run in (("1 worker", one), ("2 workers", two)):
        print(f"worker peak RSS, {label}: " + ", ".join(f"{mb:.0f} MB" for mb in run["peaks_mb"].values()))
    print(f"load average (1, 5, 15 min): {' '.join(Path('/proc/loadavg').read_text().split()[:3])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
