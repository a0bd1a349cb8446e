"""``harness demo [DIR]``: what ``make demo`` runs, on the embedded synthetic contest.

Generates the default contest (``survishno2019`` at ``--scale 0.5``) into
``DIR/contest`` unless it is already there, then prints its summary.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from harness import progress
from harness.commands.synth import print_summary
from harness.synth.contest import synthesize

HELP = "generate the embedded synthetic contest (if needed) and run the main job on it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", nargs="?", default="demo", metavar="DIR", help="working folder (default: demo/)")
    parser.add_argument("--scale", type=float, default=0.5, help="image scale of the contest (default 0.5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="survishno2019", choices=("survishno2019", "tiny"))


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
    return 0
