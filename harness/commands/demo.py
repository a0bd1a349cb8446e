"""``harness demo [DIR]``: what ``make demo`` runs, on the embedded synthetic contest.

1. generates the default contest (``survishno2019`` at ``--scale 0.5``) into
   ``DIR/contest``, unless it is already there;
2. computes its references from the soundtracks (``harness references``);
3. runs the baselines of ``solvers/`` and the demo submissions of
   ``submissions/`` in the sandbox, and scores them against the references
   and the exact truth (``harness score``): both leaderboards, Table 2 and the
   path of ``report.html``.

Each step is the command of the same name, so ``make demo`` shows exactly what
a user would type. Without bubblewrap it stops before step 1 (exit 2), unless
``--no-sandbox``; it exits 1 when a baseline does not score ``ok`` (the demo
teams' rejections are on purpose and do not count).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import textwrap
import time
from pathlib import Path

from harness import progress, sandbox
from harness.commands.synth import print_summary
from harness.commands.synth import check_arguments
from harness.leaderboard import CONSOLE_WIDTH
from harness.synth.contest import PRESETS, synthesize

#: The scale of the default demo contest: 540x960, the paper's 1080x1920 halved.
DEMO_SCALE = 0.5
#: Exit code of a demo in which a baseline did not score ``ok``.
EXIT_BASELINE_NOT_OK = 1

HELP = "generate the embedded synthetic contest (if needed), compute its references, run and score the solvers"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", nargs="?", default="demo", metavar="DIR", help="working folder (default: demo/)")
    parser.add_argument("--scale", type=float, default=None,
                        help="image scale of the contest (default 0.5 for survishno2019, else the preset's own)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="survishno2019", choices=PRESETS,
                        help="contest preset (default survishno2019; docs/variants.md for the others)")
    parser.add_argument("--submissions", default=None,
                        help="team folders to score (default: the repository's submissions/, with its demo teams)")
    parser.add_argument("-j", "--jobs", type=int, default=2, help="solver runs in parallel (default 2)")
    parser.add_argument("--no-sandbox", action="store_true", help="UNSAFE: run the solvers without bubblewrap")
    parser.add_argument("--allow-weak-limits", action="store_true",
                        help="without a cgroup, run the solvers with per-process rlimits only (`rlimit (weak)`)")
    parser.add_argument("--wide", action="store_true",
                        help="print every column of the leaderboards (default: what fits in 120 columns)")


def default_submissions() -> Path:
    """The repository's ``submissions/`` (demo teams) when the harness runs from its checkout, else ``./submissions``."""
    repo = Path(__file__).resolve().parents[2] / "submissions"
    return repo if repo.is_dir() else Path("submissions")


def baselines_not_ok(scores_json: Path) -> list[str]:
    """``"name (challenge): reason"`` for each challenge of each baseline of ``solvers/`` not scored ``ok``.

    Parameters
    ----------
    scores_json : Path
        The ``scores.json`` of ``harness score`` (``docs/scoring.md``); baselines are its records whose
        ``info.kind`` is ``baseline``.
    """
    from harness import runner  # here: the command line imports every command to build its parser

    records = json.loads(scores_json.read_text(encoding="utf-8"))["records"]
    baseline = [r for r in records if (r.get("info") or {}).get("kind") == "baseline"]
    ok = {(r["team"], r["challenge"]) for r in baseline if r["status"] == "ok"}
    reasons = {(r["team"], r["challenge"]): r.get("reason") for r in baseline}
    return [f"{e.name} ({c}): {reasons.get((e.name, c)) or reasons.get((e.name, None)) or 'not scored'}"
            for e in runner.baseline_entries() for c in e.challenges if (e.name, c) not in ok]


def command_lines(argv: list[str], width: int = CONSOLE_WIDTH) -> str:
    """``$ harness ARGV`` as a shell would take it, continued with `` \\`` on further lines to fit ``width``.

    An option stays on the line of its value; only a single word longer than the width overflows.
    """
    words = [shlex.quote(a) for a in argv]
    units = []
    for word in words:
        if units and units[-1].startswith("-") and " " not in units[-1] and not word.startswith("-"):
            units[-1] += f" {word}"
        else:
            units.append(word)
    lines = ["$ harness"]
    for unit in units:
        if len(lines[-1]) + len(unit) + 3 > width:  # " unit \\"
            lines[-1] += " \\"
            lines.append(f"    {unit}")
        else:
            lines[-1] += f" {unit}"
    return "\n".join(lines)


def _step(title: str, argv: list[str]) -> int:
    from harness.cli import main

    print(f"\n# {title}\n{command_lines(argv)}", flush=True)
    return main(argv)


def run(args: argparse.Namespace) -> int:
    check_arguments(argparse.Namespace(scale=args.scale, duration_s=None, seed=args.seed))
    if not args.no_sandbox:
        sandbox.require_bwrap()  # now, not after the synthesis: without it every run would be rejected
    root = Path(args.dir)
    scale = args.scale if args.scale is not None else (DEMO_SCALE if args.preset == "survishno2019" else None)
    contest_dir = root / "contest"
    start = time.perf_counter()
    if (contest_dir / "contest.toml").is_file():
        print(f"using the existing contest (delete it to regenerate): {contest_dir}")
        elapsed = None
    else:
        at = f" at scale {scale:g}" if scale is not None else ""
        print(f"generating the {args.preset} synthetic contest{at} into {contest_dir}")
        synthesize(contest_dir, args.preset, seed=args.seed, scale=scale, progress=progress.bar)
        elapsed = time.perf_counter() - start
    print_summary(contest_dir, elapsed)
    code = _step("references from the soundtracks", ["references", str(contest_dir)])
    if code:
        return code
    score = ["score", str(args.submissions or default_submissions()), "--contest", str(contest_dir), "--runs", str(root / "runs"),
             "--out", str(root / "results"), "-j", str(args.jobs)]
    score += [flag for flag, on in (("--no-sandbox", args.no_sandbox), ("--allow-weak-limits", args.allow_weak_limits),
                                    ("--wide", args.wide)) if on]
    code = _step("run the baselines and the submissions in the sandbox, then score", score)
    if code not in (0, 1):
        return code
    # 1 means some team was rejected: the demo's own broken teams are there on purpose, the baselines are not
    failed = baselines_not_ok(root / "results" / "scores.json")
    for line in failed:
        print(textwrap.fill(f"harness demo: baseline {line}", CONSOLE_WIDTH, subsequent_indent="  "), file=sys.stderr)
    return EXIT_BASELINE_NOT_OK if failed else 0
