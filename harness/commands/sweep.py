"""``harness sweep``: every entrant across a grid of synthetic conditions, on Dask (``docs/sweep.md``)."""

from __future__ import annotations

from pathlib import Path

from harness import progress
from harness.commands.run import add_sandbox_arguments, check_sandbox

HELP = "run every entrant across a grid of synthetic conditions, on Dask; find where each breaks (docs/sweep.md)"


def add_arguments(parser) -> None:
    parser.add_argument("spec", nargs="?", type=Path, help="the sweep's spec (TOML); or --preset")
    parser.add_argument("--preset", help="an embedded spec instead: robustness")
    parser.add_argument("--out", type=Path, required=True, help="the sweep's folder (cells/, sweep.csv, "
                                                                "sweep.json, report.html)")
    parser.add_argument("-j", "--jobs", type=int, help="worker processes of the local cluster (default: the cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler (tcp://host:8786) "
                                                               "instead of a local cluster")
    parser.add_argument("--resume", action="store_true", help="complete the sweep in --out: skip its finished cells")
    parser.add_argument("--cache", type=Path, help="where workers keep the contests they make (default: OUT/cache "
                                                   "locally, each worker's temporary folder on a cluster)")
    parser.add_argument("--threads", type=int, help="each cell's thread budget: encoder, decoders, OpenCV, BLAS "
                                                    "(default: 1 when a node runs several workers)")
    add_sandbox_arguments(parser)


def run(args) -> int:
    from harness import api
    from harness.sweep import report

    if args.scheduler is None:  # a cluster's workers check their own (a run without it: sandbox_unavailable)
        check_sandbox(args)
    bar = None

    def start(todo: int, skipped: int) -> None:
        nonlocal bar
        bar = progress.tally(todo + skipped, desc="sweep", unit="cell", initial=skipped)

    def cell_done(record, result) -> None:
        bar.update(1)
        bar.set_postfix(failed=result.failed)

    try:
        result = api.run_sweep(args.spec, args.out, preset=args.preset, jobs=args.jobs, scheduler=args.scheduler,
                               resume=args.resume, cache_dir=args.cache, threads=args.threads,
                               no_sandbox=args.no_sandbox,
                               allow_weak_limits=args.allow_weak_limits, on_cell=cell_done, on_start=start)
    finally:
        if bar is not None:
            bar.close()
    print(f"{len(result.records)} cells: {result.ran} run now ({result.failed} failed), {result.skipped} already "
          f"done; {result.wall_s:.0f} s")
    for bp in report.breaking_points(result.spec, result.records):
        print(f"  {bp['challenge']} {bp['entrant']:<20} {bp['axis']:<22} {bp['text']}")
    print(f"wrote {args.out}/sweep.csv, sweep.json, report.html")
    return 0
