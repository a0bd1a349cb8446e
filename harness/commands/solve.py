"""``harness solve``: run one baseline solver of ``solvers/`` on one video, through the sandbox."""

from __future__ import annotations

from pathlib import Path

from harness import challenges, runner
from harness.commands.run import add_sandbox_arguments, check_sandbox
from harness.contest import load_contest
from harness.errors import EXIT_OK, EXIT_REJECTED
from harness.sandbox import Limits
from harness.status import RunStatus

HELP = "run one baseline solver of solvers/ on one video, sandboxed; writes its results and run.json into --out"


def add_arguments(parser) -> None:
    parser.add_argument("name", help="the baseline's module name in solvers/")
    parser.add_argument("--challenge", required=True, choices=challenges.names())
    parser.add_argument("--video", required=True, type=Path, help="the (mute) video")
    parser.add_argument("--out", required=True, type=Path, help="folder receiving the results")
    parser.add_argument("--contest", type=Path, help="take the limits from this contest's [limits] table, and let the "
                        "run see its other challenges' mute videos (contest.json)")
    add_sandbox_arguments(parser)


def run(args) -> int:
    entry = runner.baseline_entry(args.name)
    limits, videos = Limits(), None
    if args.contest is not None:
        contest = load_contest(args.contest)
        limits = Limits.from_table(contest.limits, contest.root / "contest.toml")
        videos = runner.contest_videos(contest, args.challenge) if args.challenge in contest.challenges else None
    check_sandbox(args)
    with runner.sigterm_as_interrupt():
        record = runner.solve_to(entry, args.challenge, args.video, args.out, limits, no_sandbox=args.no_sandbox,
                                 allow_weak_limits=args.allow_weak_limits, contest=videos)
    print(runner.format_records([record]))
    return EXIT_OK if record.status == RunStatus.OK else EXIT_REJECTED
