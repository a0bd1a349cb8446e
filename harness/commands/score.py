"""``harness score``: score the teams' result folders against the references (and a synthetic contest's truth)."""

from __future__ import annotations

import argparse
import sys

from harness.errors import EXIT_OK, EXIT_REJECTED
from harness.references import DEFAULT_FOLDER as DEFAULT_REFERENCES

# The scoring modules (pandas, matplotlib, harness.api) are imported where they are used: the
# command line imports every command to build its parser, and should start fast. The work is
# harness.api.score's (harness.scorer); this module reads the arguments and prints.

HELP = "score team result folders: leaderboards, scores.json, Table 2 and report.html"

#: The paper's Table 2 band edges, in % (harness.table2.PAPER_EDGES_PCT).
DEFAULT_EDGES_PCT = (2.0, 10.0, 50.0)
#: The bootstrap's default seed and resamples (harness.bootstrap.DEFAULT_SEED, DEFAULT_SAMPLES).
DEFAULT_SEED, DEFAULT_SAMPLES = 20190101, 1000


def parse_edges(text: str) -> tuple[float, ...]:
    """``"2,10,50"`` -> ``(2.0, 10.0, 50.0)``."""
    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"band edges must be numbers in %, like 2,10,50 (not {text!r})") from None


def add_basis_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments saying what to score against (shared with ``harness table2``)."""
    parser.add_argument("--references", metavar="DIR", default=None,
                        help=f"folder of reference files from `harness references` (default: {DEFAULT_REFERENCES}/, "
                             "else CONTEST/references/ when --contest is given)")
    parser.add_argument("--contest", metavar="DIR", default=None,
                        help="contest folder: its declared C2 modes, and truth/ when synthetic "
                             "(every score is then also computed against the truth)")
    parser.add_argument("--closeup-s", type=float, default=1.0, metavar="S",
                        help="duration of the C1 close-up window (default 1 s)")
    parser.add_argument("--closeup-start-s", type=float, default=None, metavar="T",
                        help="start of the close-up window (default: centred on the highest reference speed)")
    parser.add_argument("--max-lag-s", type=float, default=0.3, metavar="S",
                        help="half-range of the C1 lag diagnostic (default 0.3 s; 0 disables it)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("submissions", nargs="+", metavar="SUBMISSIONS",
                        help="a folder of team folders (or team folders themselves)")
    add_basis_arguments(parser)
    parser.add_argument("--out", metavar="DIR", default="results", help="output folder (default results/)")
    parser.add_argument("--edges", type=parse_edges, default=DEFAULT_EDGES_PCT, metavar="A,B,C",
                        help="Table 2 band edges in %% (default 2,10,50)")
    parser.add_argument("--best", type=int, default=8, metavar="N", help="teams drawn in the C1 figure (default 8)")
    parser.add_argument("--team-plots", type=int, default=None, metavar="N",
                        help="draw per-team plots for the N best teams of each challenge (default: 20; every team "
                             "is listed)")
    parser.add_argument("--include-baselines", action="store_true",
                        help="count the organisers' baselines in Table 2 (the paper counts contestants only)")
    parser.add_argument("--no-report", action="store_true", help="do not write report.html")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, metavar="N",
                        help=f"seed of the bootstrap of the intervals and rankings (default {DEFAULT_SEED})")
    parser.add_argument("--bootstrap", type=int, default=DEFAULT_SAMPLES, metavar="N",
                        help=f"bootstrap resamples (default {DEFAULT_SAMPLES}; 0: no intervals)")
    parser.add_argument("--wide", action="store_true",
                        help="print every column of the leaderboards (default: what fits in 120 columns; "
                             "leaderboard.md, leaderboard.csv and scores.json have every column)")
    runs = parser.add_argument_group("running code submissions and baselines (needs --contest; docs/sandbox.md)")
    runs.add_argument("--runs", metavar="DIR", default=None,
                      help="where runs are kept and cached (default runs/<contest name>)")
    runs.add_argument("--no-baselines", action="store_true", help="do not run and score the baselines of solvers/")
    runs.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="runs in parallel (default 1)")
    runs.add_argument("--rerun", action="store_true", help="ignore cached runs")
    runs.add_argument("--no-sandbox", action="store_true",
                      help="UNSAFE: run code without bubblewrap (trusted code only; cgroup limits still apply)")
    runs.add_argument("--allow-weak-limits", action="store_true",
                      help="without a cgroup, run code with per-process rlimits only (`rlimit (weak)`) "
                           "instead of refusing it")
    parser.epilog = ("exit code: 0 every team scored, 1 at least one team rejected (results still written), "
                     "2 user error (bad path, no references...), 3 internal error of the harness, 130 interrupted")


def options_from(args: argparse.Namespace):
    """The scoring options of the command line (a :class:`harness.evaluate.ScoreOptions`)."""
    from harness.scorer import score_options

    return score_options(args.closeup_s, args.closeup_start_s, args.max_lag_s)


def print_note(note) -> None:
    """Say a :class:`harness.scorer.Note`: no references on stderr, a missing video on stdout."""
    from harness.scorer import TRUTH_ONLY

    if note.kind == TRUTH_ONLY:
        print(f"harness score: {note.text}", file=sys.stderr)
    else:
        print(f"note: {note.text}")


def run(args: argparse.Namespace) -> int:
    from harness import api
    from harness.progress import bar
    from harness.results import console_summary

    result = api.score(args.submissions, contest=args.contest, references=args.references, out_dir=args.out,
                       closeup_s=args.closeup_s, closeup_start_s=args.closeup_start_s, max_lag_s=args.max_lag_s,
                       baselines=not args.no_baselines, runs_dir=args.runs, jobs=args.jobs, rerun=args.rerun,
                       no_sandbox=args.no_sandbox, allow_weak_limits=args.allow_weak_limits, edges_pct=args.edges,
                       with_report=not args.no_report, team_plots=args.team_plots, best=args.best,
                       include_baselines=args.include_baselines, seed=args.seed, bootstrap_samples=args.bootstrap,
                       progress=bar, on_note=print_note)
    records, paths = list(result.records), result.paths
    print(console_summary(records, paths, args.edges, include_baselines=args.include_baselines, wide=args.wide,
                          assessment=result.assessment), end="")
    n_rejected = sum(not r.ok for r in records)
    if n_rejected:
        print(f"harness score: {n_rejected} of {len(records)} entries rejected (their rows say why)",
              file=sys.stderr)
        return EXIT_REJECTED
    return EXIT_OK
