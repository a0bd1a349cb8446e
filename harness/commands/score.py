"""``harness score``: score the teams' result folders against the references (and a synthetic contest's truth)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.atomic import write_json
from harness.errors import HarnessError
from harness.status import RunStatus

# The scoring modules (pandas, matplotlib) are imported where they are used: the
# command line imports every command to build its parser, and should start fast.

HELP = "score team result folders: leaderboards, scores.json, Table 2 and report.html"

#: Exit codes of ``harness score`` (docs/scoring.md); 2 (user error) comes from harness.errors.
EXIT_ALL_SCORED, EXIT_SOME_REJECTED = 0, 1
DEFAULT_REFERENCES = "references"
#: The paper's Table 2 band edges, in % (harness.table2.PAPER_EDGES_PCT).
DEFAULT_EDGES_PCT = (2.0, 10.0, 50.0)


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
                     "2 user error (bad path, no references...)")


def options_from(args: argparse.Namespace):
    """The scoring options of the command line (a :class:`harness.evaluate.ScoreOptions`)."""
    from harness.evaluate import ScoreOptions
    from harness.scoring import SeriesOptions

    if args.closeup_s <= 0 or args.max_lag_s < 0:
        raise HarnessError("--closeup-s must be > 0 and --max-lag-s >= 0")
    return ScoreOptions(SeriesOptions(closeup_s=args.closeup_s, closeup_start_s=args.closeup_start_s,
                                      max_lag_s=args.max_lag_s))


def resolve_bases(args: argparse.Namespace):
    """(references, truth, contest) from ``--references`` and ``--contest``: two :class:`harness.basis.Basis` or None,
    and a :class:`harness.contest.Contest` or None.

    Raises
    ------
    HarnessError
        An explicit ``--references`` without reference files, or nothing at all to score against.
    """
    from harness.basis import has_references, load_references, load_truth
    from harness.contest import load_contest

    contest = load_contest(args.contest) if args.contest else None
    if args.references is not None:
        candidates = [Path(args.references)]
    else:
        candidates = [Path(DEFAULT_REFERENCES)] + ([contest.root / "references"] if contest else [])
    found = next((c for c in candidates if has_references(c)), None)
    truth = None
    if contest is not None and contest.synthetic and contest.truth_dir is not None and contest.truth_dir.is_dir():
        truth = _with_hint(load_truth, contest.truth_dir,
                           hint="regenerate the contest with `harness synth` (docs/contest-format.md)")
    if found is None:
        if args.references is not None or contest is None or truth is None:
            raise HarnessError(f"no reference files in {candidates[0]}", hint=f"run `harness references "
                               f"{args.contest or 'CONTEST_DIR'}`, or pass --references DIR")
        print(f"harness score: no references, scoring against the truth only; compute them with: "
              f"harness references {args.contest}", file=sys.stderr)
        return None, truth, contest
    hint = (f"rebuild them with `harness references {args.contest or 'CONTEST_DIR'} -o {found}` "
            "(docs/references.md), or pass --references DIR")
    return _with_hint(load_references, found, contest, hint=hint), truth, contest


def _with_hint(load, *args, hint: str):
    """``load(*args)``; a :class:`HarnessError` without a hint (a broken reference file...) gets ``hint``."""
    try:
        return load(*args)
    except HarnessError as exc:
        if exc.hint:
            raise
        raise HarnessError(exc.message, path=exc.path, hint=hint) from None


def run_code_first(args: argparse.Namespace, contest, scratch: Path) -> list[str]:
    """Run the code submissions among ``args.submissions`` (and the baselines) in the sandbox; the folders to score.

    Without a contest nothing can run: the folders are returned as they are (code
    submissions are then rejected by the scorer, saying they need a run). With
    one, the teams are the scorer's (:func:`harness.submissions.team_folders`),
    each passed on as a :class:`harness.submissions.TeamFolder`: those holding
    code are replaced by their run folders, the others are scored as they are
    (a folder with nothing recognisable is rejected for it, as without a
    contest). A run that could not start at all (``sandbox_unavailable``)
    leaves no run folder: its record is written under ``scratch`` so that the
    team gets a row saying why.
    """
    from harness import runner
    from harness.progress import bar
    from harness.submissions import TeamFolder, team_folders

    if contest is None:
        return list(args.submissions)
    entries, _ = runner.resolve_entries(list(args.submissions))
    code = {e.root for e in entries if e.kind == "submission"}
    team_paths = [p for p in args.submissions if Path(p).resolve() != runner.solvers_dir()]
    results_only = [TeamFolder(p) for p in team_folders(team_paths) if p.resolve() not in code]
    if not args.no_baselines:
        entries += runner.baseline_entries()
    if not entries:
        return results_only
    runs_dir = Path(args.runs) if args.runs else Path("runs") / contest.name
    missing = {c: spec.mute_video for c, spec in contest.challenges.items() if not spec.mute_video.is_file()}
    if missing and any(e.kind == "baseline" for e in entries):
        for challenge, video in missing.items():
            print(f"note: baselines not run on {challenge}: no video {video}")
    available = [c for c in contest.challenges if c not in missing]
    records = []
    if available:
        with runner.sigterm_as_interrupt():
            records = runner.run_all(entries, contest, runs_dir, challenges=available, jobs=args.jobs,
                                     rerun=args.rerun, no_sandbox=args.no_sandbox, progress=bar,
                                     allow_weak_limits=args.allow_weak_limits)
    folders: list = list(results_only)
    for entry in entries:
        folder = runs_dir / f"{entry.kind}s" / entry.name
        if folder.is_dir():
            _carry_team_file(entry, folder)
            folders.append(str(folder))
    stand_ins = [(r.team, r.kind, r.challenge, r.status, r.reason) for r in records
                 if not runner.run_dir(runs_dir, _entry_of(entries, r), r.challenge).is_dir()]
    stand_ins += [(e.name, e.kind, c, RunStatus.NOT_RUN, f"the contest's video for {c} is missing: {missing[c]}")
                  for e in entries if e.kind == "submission" for c in e.challenges if c in missing]
    for team, kind, challenge, status, reason in stand_ins:
        stand_in = scratch / team / challenge
        stand_in.mkdir(parents=True, exist_ok=True)
        write_json(stand_in / "run.json", {"team": team, "kind": kind, "challenge": challenge, "status": status,
                                           "reason": reason})
        if str(stand_in.parent) not in folders:
            folders.append(str(stand_in.parent))
    return folders


#: Largest team.toml carried from a team's folder to its runs (the scorer caps it too).
MAX_TEAM_FILE_BYTES = 64 * 1024


def _carry_team_file(entry, run_folder: Path) -> None:
    """Put the team's ``team.toml`` (display name, members, method...) beside its runs, for the leaderboards.

    A submission's own file is copied if it is a small regular file (a link is
    not followed); a baseline gets one made from its module's metadata.
    """
    from harness.atomic import write_bytes, write_text
    from harness.contest import toml_dumps

    if entry.kind == "baseline":
        meta = {"name": entry.name, "method": entry.method, "paper_section": entry.paper_section, "baseline": True}
        write_text(run_folder / "team.toml", toml_dumps({"team": {k: v for k, v in meta.items() if v != ""}}))
        return
    src = entry.root / "team.toml"
    if src.is_file() and not src.is_symlink() and src.stat().st_size <= MAX_TEAM_FILE_BYTES:
        write_bytes(run_folder / "team.toml", src.read_bytes())  # as sent: the scorer judges it


def _entry_of(entries, rec):
    return next(e for e in entries if e.name == rec.team and e.kind == rec.kind)


def run(args: argparse.Namespace) -> int:
    import tempfile

    from harness.evaluate import score_submissions
    from harness.progress import bar
    from harness.results import check_out_dir, console_summary, write_results
    from harness.runner import sigterm_as_interrupt

    for p in args.submissions:
        if not Path(p).is_dir():
            raise HarnessError("no such folder", path=p, hint="pass the folder of team folders, e.g. submissions/")
    check_out_dir(args.out)  # before any run: a folder that cannot receive the results fails now, not after
    out = Path(args.out).resolve()
    for p in args.submissions:
        if out.is_relative_to(Path(p).resolve()):
            raise HarnessError(f"is inside the submissions folder {p}: the next score would take it for a team",
                               path=args.out, hint="write the results beside the submissions, e.g. --out results/")
    references, truth, contest = resolve_bases(args)
    bases = [b for b in (references, truth) if b is not None]
    with sigterm_as_interrupt(), tempfile.TemporaryDirectory(prefix="harness-score-") as scratch:
        folders = run_code_first(args, contest, Path(scratch))
        records = score_submissions(folders, references, truth, options_from(args), progress=bar)
    if not records:
        raise HarnessError(f"no team folders in {', '.join(args.submissions)}", hint="see docs/submission-format.md")
    meta = {"bases": {b.name: b.source for b in bases}, "contest": str(contest.root) if contest else None,
            "closeup_s": args.closeup_s, "max_lag_s": args.max_lag_s}
    title = f"harness report: {contest.name}" if contest else "harness report"
    with sigterm_as_interrupt():  # `kill` during the writing: the old results stay whole, exit 130
        paths = write_results(records, bases, args.out, edges_pct=args.edges, with_report=not args.no_report,
                              team_plots=args.team_plots, best=args.best, meta=meta, title=title,
                              include_baselines=args.include_baselines)
    print(console_summary(records, paths, args.edges, include_baselines=args.include_baselines, wide=args.wide),
          end="")
    n_rejected = sum(not r.ok for r in records)
    if n_rejected:
        print(f"harness score: {n_rejected} of {len(records)} entries rejected (their rows say why)",
              file=sys.stderr)
        return EXIT_SOME_REJECTED
    return EXIT_ALL_SCORED
