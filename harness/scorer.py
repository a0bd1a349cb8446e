"""``harness score`` as library functions: what to score against, what to run first, the scoring, its results folder.

:func:`score` does it all; each step is a function of its own:

1. :func:`check_destination`: the submissions folders exist and the results folder can receive the results;
2. :func:`resolve_bases`: the references and a synthetic contest's truth (:class:`Bases`);
3. :func:`plan_runs` and :func:`execute_runs`: the code submissions and baselines run in the sandbox
   first, and their run folders are scored in their place;
4. :func:`harness.evaluate.score_submissions`, then :func:`harness.results.write_results`.

Nothing here prints. What ``harness score`` says on the way (no references: the
truth only; a contest video missing) is a :class:`Note`, kept in what the step
returns and passed to ``on_note`` as soon as it is known.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from harness import bootstrap, runner, safe_files, table2
from harness.atomic import write_bytes, write_json, write_text
from harness.basis import Basis, has_references, load_references, load_truth
from harness.contest import Contest, load_contest
from harness.errors import HarnessError
from harness.evaluate import ScoreOptions, TeamScore, score_submissions
from harness.progress import silent
from harness.references import DEFAULT_FOLDER as DEFAULT_REFERENCES
from harness.results import check_out_dir, write_results
from harness.runner import Entry, RunRecord
from harness.scoring import SeriesOptions
from harness.status import RunStatus
from harness.submissions import TeamFolder, team_folders
from harness.tomlwrite import dumps as toml_dumps

#: :attr:`Note.kind` of "no references: scored against the truth only".
TRUTH_ONLY = "truth_only"
#: :attr:`Note.kind` of "baselines not run on a challenge whose video is missing".
VIDEO_MISSING = "video_missing"
#: Largest team.toml carried from a team's folder to its runs (the scorer caps it too).
MAX_TEAM_FILE_BYTES = 64 * 1024

PathLike = str | os.PathLike


@dataclass(frozen=True)
class Note:
    """A remark of the scoring that is not an error.

    Attributes
    ----------
    kind : str
        :data:`TRUTH_ONLY` or :data:`VIDEO_MISSING`.
    text : str
        What to tell the user, one line.
    """

    kind: str
    text: str


@dataclass(frozen=True)
class Bases:
    """What is scored against (:func:`resolve_bases`).

    Attributes
    ----------
    references : Basis or None
        The references from the soundtracks.
    truth : Basis or None
        A synthetic contest's exact truth.
    contest : Contest or None
        The contest, when one was given.
    notes : tuple of Note
    """

    references: Basis | None
    truth: Basis | None
    contest: Contest | None
    notes: tuple[Note, ...] = ()

    @property
    def present(self) -> list[Basis]:
        """The bases there are, reference first."""
        return [b for b in (self.references, self.truth) if b is not None]


@dataclass(frozen=True)
class RunPlan:
    """What :func:`execute_runs` runs (:func:`plan_runs`).

    Attributes
    ----------
    contest : Contest or None
        Without one nothing runs.
    entries : tuple of harness.runner.Entry
        The code submissions and baselines to run.
    as_they_are : tuple
        The folders scored as they are: :class:`harness.submissions.TeamFolder` of the teams with
        nothing to run, or, without a contest, the folders given.
    runs_dir : Path or None
        Where the runs are kept and cached.
    missing : dict
        Challenge -> its contest video, missing: nothing runs on it.
    """

    contest: Contest | None
    entries: tuple[Entry, ...] = ()
    as_they_are: tuple = ()
    runs_dir: Path | None = None
    missing: dict[str, Path] = field(default_factory=dict)

    @property
    def notes(self) -> tuple[Note, ...]:
        """A :data:`VIDEO_MISSING` note per challenge on which baselines are not run for lack of its video."""
        if not any(e.kind == "baseline" for e in self.entries):
            return ()
        return tuple(Note(VIDEO_MISSING, f"baselines not run on {challenge}: no video {video}")
                     for challenge, video in self.missing.items())


@dataclass(frozen=True)
class Scored:
    """What :func:`score` returns.

    Attributes
    ----------
    records : tuple of TeamScore
        One per team and challenge (what ``scores.json`` holds, in folder order).
    bases : tuple of Basis
        What they were scored against, reference first.
    contest : Contest or None
    paths : dict
        Output name (``scores.json``...) -> path written; empty when nothing was written.
    runs : tuple of harness.runner.RunRecord
        The runs made (or found cached) before scoring.
    notes : tuple of Note
    assessment : harness.uncertainty.Assessment or None
        The bootstrap's intervals, rank distributions and the reference's share.
    """

    records: tuple[TeamScore, ...]
    bases: tuple[Basis, ...]
    contest: Contest | None
    paths: dict[str, Path] = field(default_factory=dict)
    runs: tuple[RunRecord, ...] = ()
    notes: tuple[Note, ...] = ()
    assessment: object | None = None

    @property
    def n_rejected(self) -> int:
        """How many records are rejected."""
        return sum(not r.ok for r in self.records)


def score_options(closeup_s: float = 1.0, closeup_start_s: float | None = None,
                  max_lag_s: float = 0.3) -> ScoreOptions:
    """The options of the scoring (``docs/scoring.md``).

    Parameters
    ----------
    closeup_s : float
        Duration of the C1 close-up window, s.
    closeup_start_s : float, optional
        Its start (default: centred on the highest reference speed).
    max_lag_s : float
        Half-range of the C1 lag diagnostic, s (0 disables it).

    Returns
    -------
    ScoreOptions

    Raises
    ------
    HarnessError
        ``closeup_s <= 0`` or ``max_lag_s < 0``.
    """
    if closeup_s <= 0 or max_lag_s < 0:
        raise HarnessError("--closeup-s must be > 0 and --max-lag-s >= 0")
    return ScoreOptions(SeriesOptions(closeup_s=closeup_s, closeup_start_s=closeup_start_s, max_lag_s=max_lag_s))


def check_destination(submissions: Sequence[PathLike], out_dir: PathLike | None = None) -> None:
    """Refuse, before anything runs, submissions that are not folders and a results folder that cannot be written.

    Parameters
    ----------
    submissions : sequence of path-like
        Folders of team folders, or team folders.
    out_dir : path-like, optional
        The results folder (:func:`harness.results.check_out_dir`); not inside a submissions folder.

    Raises
    ------
    HarnessError
    """
    for p in submissions:
        if not Path(p).is_dir():
            raise HarnessError("no such folder", path=p, hint="pass the folder of team folders, e.g. submissions/")
    if out_dir is None:
        return
    check_out_dir(out_dir)
    out = Path(out_dir).resolve()
    for p in submissions:
        if out.is_relative_to(Path(p).resolve()):
            raise HarnessError(f"is inside the submissions folder {p}: the next score would take it for a team",
                               path=out_dir, hint="write the results beside the submissions, e.g. --out results/")


def resolve_bases(references: PathLike | None = None, contest: PathLike | Contest | None = None) -> Bases:
    """The references and the truth to score against.

    Parameters
    ----------
    references : path-like, optional
        A folder of reference files (``harness references``). Default: ``references/`` if it holds
        any, else ``CONTEST/references/``.
    contest : path-like or Contest, optional
        The contest: its declared C2 modes, and ``truth/`` when synthetic.

    Returns
    -------
    Bases
        With a :data:`TRUTH_ONLY` note when a synthetic contest has no references.

    Raises
    ------
    HarnessError
        An explicit ``references`` without reference files, a broken reference or truth file, or
        nothing at all to score against.
    """
    label = None if contest is None else str(contest.root) if isinstance(contest, Contest) else os.fspath(contest)
    if contest is not None and not isinstance(contest, Contest):
        contest = load_contest(contest)
    candidates = [Path(references)] if references is not None else \
        [Path(DEFAULT_REFERENCES)] + ([contest.root / "references"] if contest else [])
    found = next((c for c in candidates if has_references(c)), None)
    truth = None
    if contest is not None and contest.synthetic and contest.truth_dir is not None and contest.truth_dir.is_dir():
        truth = _with_hint(load_truth, contest.truth_dir,
                           hint="regenerate the contest with `harness synth` (docs/contest-format.md)")
    if found is None:
        if references is not None or contest is None or truth is None:
            raise HarnessError(f"no reference files in {candidates[0]}", hint=f"run `harness references "
                               f"{label or 'CONTEST_DIR'}`, or pass --references DIR")
        note = Note(TRUTH_ONLY, f"no references, scoring against the truth only; compute them with: "
                                f"harness references {label}")
        return Bases(None, truth, contest, (note,))
    hint = (f"rebuild them with `harness references {label or 'CONTEST_DIR'} -o {found}` "
            "(docs/references.md), or pass --references DIR")
    return Bases(_with_hint(load_references, found, contest, hint=hint), truth, contest)


def _with_hint(load, *args, hint: str):
    """``load(*args)``; a :class:`HarnessError` without a hint (a broken reference file...) gets ``hint``."""
    try:
        return load(*args)
    except HarnessError as exc:
        if exc.hint:
            raise
        raise HarnessError(exc.message, path=exc.path, hint=hint) from None


def plan_runs(submissions: Sequence[PathLike], contest: Contest | None, *, baselines: bool = True,
              runs_dir: PathLike | None = None) -> RunPlan:
    """What runs before the scoring: the code submissions among ``submissions``, and the baselines.

    Parameters
    ----------
    submissions : sequence of path-like
        Folders of team folders, or team folders.
    contest : Contest or None
        Without a contest nothing can run: the folders are scored as they are (code submissions are
        then rejected by the scorer, saying they need a run).
    baselines : bool
        Run the baselines of ``solvers/`` too.
    runs_dir : path-like, optional
        Where runs are kept and cached (default ``runs/<contest name>``).

    Returns
    -------
    RunPlan
        Its :attr:`RunPlan.notes` say what cannot run.
    """
    if contest is None:
        return RunPlan(None, as_they_are=tuple(submissions))
    entries, _ = runner.resolve_entries([os.fspath(p) for p in submissions])
    code = {e.root for e in entries if e.kind == "submission"}
    team_paths = [p for p in submissions if Path(p).resolve() != runner.solvers_dir()]
    as_they_are = tuple(TeamFolder(p) for p in team_folders(team_paths) if p.resolve() not in code)
    if baselines:
        entries += runner.baseline_entries()
    if not entries:
        return RunPlan(contest, as_they_are=as_they_are)
    missing = {c: spec.mute_video for c, spec in contest.challenges.items() if not spec.mute_video.is_file()}
    return RunPlan(contest, tuple(entries), as_they_are, Path(runs_dir) if runs_dir else Path("runs") / contest.name,
                   missing)


def execute_runs(plan: RunPlan, scratch: PathLike, *, jobs: int = 1, rerun: bool = False, no_sandbox: bool = False,
                 allow_weak_limits: bool = False, progress: Callable = silent) -> tuple[list, list[RunRecord]]:
    """Run what ``plan`` says, in the sandbox; the folders to score and the run records.

    Each team holding code is replaced by its run folder, with its ``team.toml``
    beside it; the others are scored as they are. A run that left no run folder
    (``sandbox_unavailable``), or could not be made for want of a video, leaves
    its record under ``scratch`` so that the team gets a row saying why.

    Parameters
    ----------
    plan : RunPlan
    scratch : path-like
        A folder that outlives the scoring (the stand-ins' records are read from it).
    jobs, rerun, no_sandbox, allow_weak_limits, progress
        Those of :func:`harness.runner.run_all`.

    Returns
    -------
    folders : list
        What to pass to :func:`harness.evaluate.score_submissions`.
    records : list of harness.runner.RunRecord
    """
    if not plan.entries:
        return list(plan.as_they_are), []
    available = [c for c in plan.contest.challenges if c not in plan.missing]
    records = []
    if available:
        with runner.sigterm_as_interrupt():
            records = runner.run_all(list(plan.entries), plan.contest, plan.runs_dir, challenges=available, jobs=jobs,
                                     rerun=rerun, no_sandbox=no_sandbox, progress=progress,
                                     allow_weak_limits=allow_weak_limits)
    folders: list = list(plan.as_they_are)
    for entry in plan.entries:
        folder = plan.runs_dir / f"{entry.kind}s" / entry.name
        if folder.is_dir():
            _carry_team_file(entry, folder)
            folders.append(str(folder))
    for team, kind, challenge, status, reason in _stand_ins(plan, records):
        stand_in = Path(scratch) / team / challenge
        stand_in.mkdir(parents=True, exist_ok=True)
        write_json(stand_in / "run.json", {"team": team, "kind": kind, "challenge": challenge, "status": status,
                                           "reason": reason})
        if str(stand_in.parent) not in folders:
            folders.append(str(stand_in.parent))
    return folders, records


def _stand_ins(plan: RunPlan, records: list[RunRecord]) -> list[tuple]:
    """(team, kind, challenge, status, reason) of each run that left no run folder, or that could not be made."""
    def entry_of(rec):
        return next(e for e in plan.entries if e.name == rec.team and e.kind == rec.kind)

    out = [(r.team, r.kind, r.challenge, r.status, r.reason) for r in records
           if not runner.run_dir(plan.runs_dir, entry_of(r), r.challenge).is_dir()]
    return out + [(e.name, e.kind, c, RunStatus.NOT_RUN, f"the contest's video for {c} is missing: {plan.missing[c]}")
                  for e in plan.entries if e.kind == "submission" for c in e.challenges if c in plan.missing]


def _carry_team_file(entry: Entry, run_folder: Path) -> None:
    """Put the team's ``team.toml`` (display name, members, method...) beside its runs, for the leaderboards.

    A submission's own file is copied if it is a small regular file with one name
    (:func:`harness.safe_files.read_bytes`: a link is not followed); a baseline gets one made from its module's metadata.
    """
    if entry.kind == "baseline":
        meta = {"name": entry.name, "method": entry.method, "paper_section": entry.paper_section, "baseline": True}
        write_text(run_folder / "team.toml", toml_dumps({"team": {k: v for k, v in meta.items() if v != ""}}))
        return
    try:
        data = safe_files.read_bytes(entry.root / "team.toml", MAX_TEAM_FILE_BYTES)
    except (OSError, safe_files.Unsafe):
        return
    write_bytes(run_folder / "team.toml", data)  # as sent: the scorer judges it


def score(submissions: Sequence[PathLike], *, contest: PathLike | Contest | None = None,
          references: PathLike | None = None, out_dir: PathLike | None = None, closeup_s: float = 1.0,
          closeup_start_s: float | None = None, max_lag_s: float = 0.3, baselines: bool = True,
          runs_dir: PathLike | None = None, jobs: int = 1, rerun: bool = False, no_sandbox: bool = False,
          allow_weak_limits: bool = False, edges_pct: tuple[float, ...] = table2.PAPER_EDGES_PCT,
          with_report: bool = True, team_plots: int | None = None, best: int = 8, include_baselines: bool = False,
          seed: int = bootstrap.DEFAULT_SEED, bootstrap_samples: int = bootstrap.DEFAULT_SAMPLES,
          progress: Callable = silent, on_note: Callable[[Note], None] | None = None) -> Scored:
    """Run what needs running, score every team, and write the results folder if ``out_dir`` is given.

    Parameters
    ----------
    submissions : sequence of path-like
        Folders of team folders (``submissions/``), or team folders.
    contest : path-like or Contest, optional
        The contest: needed to run code submissions and baselines; its truth, when synthetic, is a
        second basis.
    references : path-like, optional
        The references folder (default: ``references/``, else ``CONTEST/references/``).
    out_dir : path-like, optional
        The results folder (``leaderboard.*``, ``scores.json``, ``table2.md``, ``report.html``),
        replaced whole; None writes nothing.
    closeup_s, closeup_start_s, max_lag_s : float
        :func:`score_options`.
    baselines : bool
        Run and score the baselines of ``solvers/`` (with a contest).
    runs_dir : path-like, optional
        Where runs are kept and cached (default ``runs/<contest name>``).
    jobs, rerun, no_sandbox, allow_weak_limits
        :func:`execute_runs`.
    edges_pct : tuple of float
        Table 2's band edges, in %.
    with_report : bool
        Write ``report.html`` too.
    team_plots : int, optional
        Per-team plots in the report for this many best teams of each challenge.
    best : int
        Teams drawn in the report's C1 figure.
    include_baselines : bool
        Count the baselines in Table 2.
    seed : int
        The seed of the bootstrap (:func:`harness.uncertainty.assess`): the same numbers on every run.
    bootstrap_samples : int
        Its resamples (0: no intervals).
    progress : callable
        :func:`harness.progress.bar` for progress bars.
    on_note : callable, optional
        Called with each :class:`Note` as soon as it is known (they are in the result too).

    Returns
    -------
    Scored

    Raises
    ------
    HarnessError
        A submissions path that is not a folder, an ``out_dir`` that cannot be replaced, nothing to
        score against, no team folder at all.
    """
    check_destination(submissions, out_dir)  # before any run: a folder that cannot receive the results fails now
    options = score_options(closeup_s, closeup_start_s, max_lag_s)
    bases = resolve_bases(references, contest)
    _tell(bases.notes, on_note)
    plan = plan_runs(submissions, bases.contest, baselines=baselines, runs_dir=runs_dir)
    _tell(plan.notes, on_note)
    with runner.sigterm_as_interrupt(), tempfile.TemporaryDirectory(prefix="harness-score-") as scratch:
        folders, runs = execute_runs(plan, scratch, jobs=jobs, rerun=rerun, no_sandbox=no_sandbox,
                                     allow_weak_limits=allow_weak_limits, progress=progress)
        records = score_submissions(folders, bases.references, bases.truth, options, progress=progress)
    if not records:
        raise HarnessError(f"no team folders in {', '.join(map(str, submissions))}",
                           hint="see docs/submission-format.md")
    if bootstrap_samples < 0:
        raise HarnessError(f"--bootstrap {bootstrap_samples} is negative", hint="give 0 (no intervals) or more, "
                           f"e.g. {bootstrap.DEFAULT_SAMPLES}")
    from harness.uncertainty import assess

    assessment = assess(records, bases.present, seed=seed, samples=bootstrap_samples)
    paths = {}
    if out_dir is not None:
        meta = {"bases": {b.name: b.source for b in bases.present},
                "contest": str(bases.contest.root) if bases.contest else None,
                "closeup_s": closeup_s, "max_lag_s": max_lag_s}
        title = f"harness report: {bases.contest.name}" if bases.contest else "harness report"
        with runner.sigterm_as_interrupt():  # `kill` during the writing: the old results stay whole
            paths = write_results(records, bases.present, out_dir, edges_pct=edges_pct, with_report=with_report,
                                  team_plots=team_plots, best=best, meta=meta, title=title,
                                  include_baselines=include_baselines, assessment=assessment)
    return Scored(tuple(records), tuple(bases.present), bases.contest, paths, tuple(runs), bases.notes + plan.notes,
                  assessment)


def _tell(notes: tuple[Note, ...], on_note: Callable[[Note], None] | None) -> None:
    for note in notes if on_note else ():
        on_note(note)
