"""``harness demo [DIR]``: what ``make demo`` runs, on the embedded synthetic contest.

1. generates the default contest (``survishno2019`` at ``--scale 0.5``) into
   ``DIR/contest``, unless it is already there;
2. computes its references from the soundtracks (``harness references``);
3. runs the baselines of ``solvers/`` and the demo submissions of
   ``submissions/`` in the sandbox, and scores them against the references
   and the exact truth (``harness score``): both leaderboards, Table 2 and the
   path of ``report.html``.

Each step is the command of the same name, so ``make demo`` shows exactly what
a user would type.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from harness import progress
from harness.commands.synth import print_summary
from harness.synth.contest import PRESETS, synthesize

HELP = "generate the embedded synthetic contest (if needed), compute its references, run and score the solvers"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", nargs="?", default="demo", metavar="DIR", help="working folder (default: demo/)")
    parser.add_argument("--scale", type=float, default=0.5, help="image scale of the contest (default 0.5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="survishno2019", choices=PRESETS,
                        help="contest preset (default survishno2019; docs/variants.md for the others)")
    parser.add_argument("--submissions", default="submissions", help="team folders to score (default submissions/)")
    parser.add_argument("-j", "--jobs", type=int, default=2, help="solver runs in parallel (default 2)")
    parser.add_argument("--no-sandbox", action="store_true", help="UNSAFE: run the solvers without bubblewrap")


def _step(title: str, argv: list[str]) -> int:
    from harness.cli import main

    print(f"\n$ harness {' '.join(argv)}    # {title}", flush=True)
    return main(argv)


def run(args: argparse.Namespace) -> int:
    root = Path(args.dir)
    contest_dir = root / "contest"
    start = time.perf_counter()
    if (contest_dir / "contest.toml").is_file():
        print(f"using the existing contest in {contest_dir} (delete it to regenerate)")
        elapsed = None
    else:
        print(f"generating the {args.preset} synthetic contest at scale {args.scale:g} into {contest_dir} ...")
        synthesize(contest_dir, args.preset, seed=args.seed, scale=args.scale, progress=progress.bar)
        elapsed = time.perf_counter() - start
    print_summary(contest_dir, elapsed)
    code = _step("references from the soundtracks", ["references", str(contest_dir)])
    if code:
        return code
    score = ["score", args.submissions, "--contest", str(contest_dir), "--runs", str(root / "runs"),
             "--out", str(root / "results"), "-j", str(args.jobs)] + (["--no-sandbox"] if args.no_sandbox else [])
    code = _step("run the baselines and the submissions in the sandbox, then score", score)
    # 1 means some team was rejected: the demo's own broken teams are there on purpose
    return 0 if code in (0, 1) else code
