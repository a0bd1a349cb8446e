"""``harness run``: run code submissions and baseline solvers on a contest, sandboxed."""

from __future__ import annotations

import sys
from pathlib import Path

from harness import challenges, progress, runner, sandbox
from harness.contest import load_contest
from harness.errors import EXIT_REJECTED
from harness.status import RunStatus
from harness.submissions import config_problem, folder_problem

HELP = "run code submissions and baseline solvers on a contest, in the sandbox (docs/sandbox.md)"


def add_arguments(parser) -> None:
    parser.add_argument("targets", nargs="+", metavar="SUBMISSION_OR_SOLVER",
                        help="a team folder, a folder of team folders (e.g. submissions/), solvers/, "
                             "or a baseline's name")
    parser.add_argument("--contest", required=True, type=Path, help="the contest folder")
    parser.add_argument("--challenge", choices=challenges.names(), action="append",
                        help="only this challenge (repeatable; default: every challenge of the contest)")
    parser.add_argument("-j", "--jobs", type=int, default=1, help="runs in parallel (default 1)")
    parser.add_argument("--out", type=Path, help="runs folder (default: runs/<contest name>)")
    parser.add_argument("--rerun", action="store_true", help="run again even when a cached run matches")
    add_sandbox_arguments(parser)
    parser.epilog = ("exit code: 0 every run ok, 1 a run not ok or a team folder rejected (its team.toml or "
                     "solver.toml), 2 user error, 3 internal error of the harness, 130 interrupted")


def add_sandbox_arguments(parser) -> None:
    """``--no-sandbox`` and ``--allow-weak-limits``, shared with ``harness solve``, ``score`` and ``demo``."""
    parser.add_argument("--no-sandbox", action="store_true",
                        help="UNSAFE: run the code unconfined by bubblewrap (it can read and write what you can); "
                             "cgroup limits still apply. Only for code you trust")
    parser.add_argument("--allow-weak-limits", action="store_true",
                        help="where no cgroup can limit memory and processes for a whole run, run it with "
                             "per-process rlimits only (enforcement `rlimit (weak)`) instead of refusing it")


def check_sandbox(args) -> None:
    """Refuse to run code when bubblewrap cannot run, unless --no-sandbox; warn when it is given."""
    if args.no_sandbox:
        print("warning: --no-sandbox: running untrusted code without isolation", file=sys.stderr)
    else:
        sandbox.require_bwrap()


def run(args) -> int:
    contest = load_contest(args.contest)
    entries, results_only = runner.resolve_entries(args.targets)
    rejected = 0
    for folder in results_only:
        folder = Path(folder)
        why = "a symbolic link" if folder.is_symlink() else folder_problem(folder) or config_problem(folder)
        rejected += why is not None
        print(f"{folder}: rejected: {why}" if why else f"{folder}: results only, nothing to run (scored as it is)",
              file=sys.stderr)
    if entries:
        check_sandbox(args)
    out = args.out or Path("runs") / contest.name
    with runner.sigterm_as_interrupt():
        records = runner.run_all(entries, contest, out, challenges=args.challenge, jobs=args.jobs, rerun=args.rerun,
                                 no_sandbox=args.no_sandbox, progress=progress.bar,
                                 allow_weak_limits=args.allow_weak_limits)
    if records:
        print(runner.format_records(records))
    if records:
        print(f"runs in {out} (run.json, stdout.log, stderr.log per team and challenge)", file=sys.stderr)
    not_ok = sum(r.status != RunStatus.OK for r in records)
    said = ([f"{not_ok} of {len(records)} runs not ok"] if not_ok else []) + \
        ([f"{rejected} team folders rejected"] if rejected else [])
    if said:
        print(f"harness run: {', '.join(said)}", file=sys.stderr)
        return EXIT_REJECTED
    return 0
