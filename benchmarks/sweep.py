"""Scaling of harness sweep on Dask: 2 workers against 1 on the same cells, Dask's overhead per task, and the
peak memory of a worker.

Usage::

    python benchmarks/sweep.py                      # a built-in spec: 6 tiny C1 cells, c1_best
    python benchmarks/sweep.py --spec SPEC.toml     # any spec (its cells, cold caches each time)

In one process, after one cell run untimed (what only a first run pays: the libraries read from disk, the
first compilations), the spec's cells run in rounds (``--rounds``, 3) through the engine's own task
(:func:`harness.sweep.cells.run_cell`), ``client.submit`` and ``as_completed``, each time on a new
``LocalCluster`` with a fresh contest cache (every cell synthesised, its references computed, its entrants
run in the sandbox and scored):

1. 1 worker, single-threaded cells (``threads = 1``: encoder, decoders, OpenCV, BLAS, the runs' ``threads``
   limit; what ``harness sweep`` gives each cell when a node runs several workers);
2. 2 workers, single-threaded cells: the **speed-up** 1 / 2 is the engine's scaling on the same work
   (target >= 1.7 on 2 cores);
3. 1 worker with the cells' own threads (what ``harness sweep -j 1`` does): the speed-up 3 / 2 is what
   ``-j 2`` gains over ``-j 1`` on this machine.

And, for the machine's own ceiling, the same cells without Dask: one after the other in one plain process,
then in two plain processes at once (``concurrent.futures.ProcessPoolExecutor``, a measuring stick only: the
sweep itself never uses it). Two single-threaded processes on 2 cores are not twice as fast as one when the
cores share their caches, memory bandwidth or a physical core (virtual CPUs): the ratio of the plain runs is
the most any engine can reach on this machine, and the engine's **efficiency** is its speed-up over that one.
A pure-arithmetic probe (an FFT, an OpenCV blur, a Python loop, alone then two copies at once) shows how much
each kind of work slows when both cores are busy.

Two runs of the same cells on an idle 2-core machine differ by up to 20 % in wall time, so each ratio is taken
within a round (1 then 2 workers on odd rounds, 2 then 1 on even ones) and the median over the rounds is printed.
It prints each run's wall time from the first submission to the last record and the sum of the cells' own
times (``cell_s``, measured inside the task), and

- Dask's overhead per task, measured on the client's side of the 1-worker run (its cells run one after
  the other): (wall time - the sum of the cells' own times) / cells, i.e. scheduling, sending the task and
  its arguments, the worker's bookkeeping and the record's way back; and, for comparison, the round trip
  of an empty task (target < 0.3 s);
- each worker's peak resident memory (the sandboxed solvers are separate processes, in their own cgroups:
  their peaks are the rows' ``peak_mem_mb``);
- the load average at the start and the end of each run (``/proc/loadavg``): other jobs on the machine
  change every figure, the speed-up most.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import multiprocessing
import os
import resource
import statistics
import subprocess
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
duration_s = 8.0
entrants = ["c1_best"]
[axes]
noise_std_dn = [2, 3, 4, 5, 6, 7, 8, 9]
"""


def peak_rss_mb() -> float:
    """This process' peak resident memory, MB (run on each worker by ``client.run``)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def load_average() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def timed_run(spec: specs.Spec, workers: int, threads: int | None) -> dict:
    """The spec's cells on a local cluster of ``workers`` with each cell's thread budget ``threads``: wall time,
    the cells' own times, the empty task's round trip, worker peaks, the load before and after."""
    from distributed import as_completed

    todo = cells.cells_of(spec)
    entrants = [cells.entrant_of(e) for e in spec.entrants]
    load0 = load_average()
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as cache, engine.client_for(workers, None) as client:
        t0 = time.perf_counter()
        futures = [client.submit(cells.run_cell, c, entrants, cache, threads=threads, pure=False) for c in todo]
        records = [f.result() for f in as_completed(futures)]
        wall = time.perf_counter() - t0
        t1 = time.perf_counter()
        client.gather([client.submit(int, k, pure=False) for k in range(100)])
        empty = (time.perf_counter() - t1) / 100
        peaks = client.run(peak_rss_mb)
    return {"wall_s": wall, "cells_s": sum(r.get("cell_s", 0.0) for r in records), "n": len(records),
            "failed": sum(r["status"] != "ok" for r in records), "empty_task_s": empty, "peaks_mb": peaks,
            "load": (load0, load_average())}


def warm_up(spec: specs.Spec) -> None:
    """One cell, untimed, before the timed runs: the first run would otherwise also pay what any first run
    pays once (the page cache's reads of the libraries, the solvers' and the harness' first compilation)."""
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as cache:
        cells.run_cell(cells.cells_of(spec)[0], [cells.entrant_of(e) for e in spec.entrants], cache, threads=1)


def plain_run(spec: specs.Spec, processes: int) -> dict:
    """The spec's cells without Dask, on ``processes`` plain worker processes (fresh contest cache, cells
    single-threaded): wall time and the cells' own times. The processes are spawned, as Dask's workers are,
    so that each imports the harness itself, as a worker does (forked ones would inherit this process'
    imports)."""
    todo = cells.cells_of(spec)
    entrants = [cells.entrant_of(e) for e in spec.entrants]
    load0 = load_average()
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as cache, \
            concurrent.futures.ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn")) as pool:
        t0 = time.perf_counter()
        records = list(pool.map(_cell, todo, [entrants] * len(todo), [cache] * len(todo)))
        wall = time.perf_counter() - t0
    return {"wall_s": wall, "cells_s": sum(r.get("cell_s", 0.0) for r in records), "n": len(records),
            "failed": sum(r["status"] != "ok" for r in records), "load": (load0, load_average())}


def _cell(cell, entrants, cache):
    return cells.run_cell(cell, entrants, cache, threads=1)


PROBE = """
import os, sys, time
import numpy as np, cv2
cv2.setNumThreads(1)
rng = np.random.default_rng(0)
a, img = rng.random((2000, 2000)), (rng.random((540, 960)) * 255).astype(np.uint8)
def timed(f):
    t = time.process_time(); f(); return time.process_time() - t
def loop():
    s = 0
    for i in range(3_000_000):
        s += i * i
print(timed(lambda: [np.fft.rfft(a, axis=0) for _ in range(20)]),
      timed(lambda: [cv2.GaussianBlur(img, (9, 9), 2) for _ in range(800)]), timed(loop))
"""


def contention_probe() -> dict[str, float]:
    """CPU seconds of an FFT, an OpenCV blur and a Python loop (single-threaded), two copies at once over one
    copy alone, best of 2: how much each kind of work slows when both cores are busy."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

    def copies(n: int) -> list[float]:
        procs = [subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdout=subprocess.PIPE, text=True)
                 for _ in range(n)]
        out = [list(map(float, p.communicate()[0].split())) for p in procs]
        return [max(col) for col in zip(*out)]

    alone = [min(col) for col in zip(copies(1), copies(1))]
    together = [min(col) for col in zip(copies(2), copies(2))]
    return {name: t / a for name, a, t in zip(("fft", "opencv blur", "python loop"), alone, together)}


ONE, TWO, OWN = "1 worker,  1 thread/cell ", "2 workers, 1 thread/cell ", "1 worker,  own threads   "
PLAIN1, PLAIN2 = "1 plain process (no Dask) ", "2 plain processes at once "


def _round(spec: specs.Spec, k: int, no_ceiling: bool) -> dict[str, dict]:
    """One round of the timed runs, in the order 1, 2 on even rounds and 2, 1 on odd ones (so that a drift of
    the machine's speed over the rounds does not favour either), the plain processes likewise."""
    order = (1, 2) if k % 2 == 0 else (2, 1)
    runs = {(ONE, TWO)[w - 1]: timed_run(spec, w, 1) for w in order}
    if not no_ceiling:
        runs.update({(PLAIN1, PLAIN2)[w - 1]: plain_run(spec, w) for w in order})
    return runs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spec", type=Path, help="a sweep spec (default: the built-in one)")
    parser.add_argument("--no-default-threads", action="store_true",
                        help="skip run 3 (1 worker, the cells' own threads)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of the 1- and 2-worker runs (and the plain ones); the median ratio is printed")
    parser.add_argument("--no-ceiling", action="store_true",
                        help="skip the plain-process runs and the contention probe (the machine's ceiling)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, not {args.rounds}")
    if args.spec:
        spec = specs.load(args.spec)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp, "scaling.toml")
            path.write_text(SPEC)
            spec = specs.load(path)
    warm_up(spec)
    rounds = [_round(spec, k, args.no_ceiling) for k in range(args.rounds)]
    n = len(cells.cells_of(spec))
    print(f"{n} cells ({spec.name}); failed: "
          + ", ".join(f"{run['failed']}" for r in rounds for run in r.values()))
    for k, r in enumerate(rounds):
        for label, run in r.items():
            print(f"round {k + 1}, {label}: {run['wall_s']:7.1f} s (cells' own time {run['cells_s']:6.1f} s; "
                  f"load {run['load'][0]} -> {run['load'][1]})")
    speed_ups = [r[ONE]["wall_s"] / r[TWO]["wall_s"] for r in rounds]
    speed_up = statistics.median(speed_ups)
    print(f"speed-up 2 workers / 1, single-threaded cells: {speed_up:.2f}, median of "
          + ", ".join(f"{x:.2f}" for x in speed_ups) + " (target >= 1.7 on 2 cores)")
    if not args.no_ceiling:
        ceilings = [r[PLAIN1]["wall_s"] / r[PLAIN2]["wall_s"] for r in rounds]
        ceiling = statistics.median(ceilings)
        print(f"the machine's ceiling, 2 plain processes / 1 on the same cells: {ceiling:.2f}, median of "
              + ", ".join(f"{x:.2f}" for x in ceilings))
        print(f"the engine's efficiency (speed-up / ceiling): {speed_up / ceiling:.2f}")
        probe = contention_probe()
        print("CPU time of two copies at once / one alone: "
              + ", ".join(f"{name} {ratio:.2f}" for name, ratio in probe.items()))
    runs = {label: run for label, run in rounds[0].items() if label in (ONE, TWO)}
    one = runs[ONE]
    if not args.no_default_threads:
        runs[OWN] = timed_run(spec, 1, None)
        print(f"{OWN}: {runs[OWN]['wall_s']:7.1f} s; speed-up -j 2 / -j 1 (1 worker with the cells' own "
              f"threads): {runs[OWN]['wall_s'] / statistics.median(r[TWO]['wall_s'] for r in rounds):.2f}")
    overhead = statistics.median((r[ONE]["wall_s"] - r[ONE]["cells_s"]) / r[ONE]["n"] for r in rounds)
    print(f"Dask overhead per task (1 worker, median of the rounds of (wall - cells' own time) / cells): "
          f"{overhead:.3f} s")
    print(f"an empty task's round trip: {one['empty_task_s'] * 1e3:.1f} ms (target for the overhead: < 0.3 s)")
    for label, run in runs.items():
        print(f"worker peak RSS, {label.strip()}: " + ", ".join(f"{mb:.0f} MB" for mb in run["peaks_mb"].values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
