"""The Python API: what the commands do, as functions for notebooks and scripts (``docs/api.md``).

Each function backs a command and takes its options as parameters, not as an
:class:`argparse.Namespace`; none prints. ``import harness`` stays cheap: these
names are reached as ``harness.score`` and the like, and this module is
imported on the first use of one (``harness/__init__.py``).

=========================  ========================================  ================================
function                   returns                                   command
=========================  ========================================  ================================
:func:`synthesize`         the contest folder                        ``harness synth``
:func:`new_contest`        :class:`NewContest`                       ``harness contest new``
:func:`probe`              :class:`harness.io.VideoInfo`             ``harness probe``
:func:`compute_references` :class:`References`                       ``harness references CONTEST``
:func:`compute_reference`  :class:`References`                       ``harness references c1|c2 FILE``
:func:`add_submission`     :class:`Added`                            ``harness submissions add``
:func:`run`                list of :class:`RunRecord`                ``harness run``
:func:`score`              :class:`Scored`                           ``harness score``
:func:`render_table2`      the table, as text                        ``harness table2``
:func:`build_report`       the HTML page                             ``harness score`` (report.html)
:func:`rank`               :class:`Ranked`                           ``harness rank``
:func:`run_sweep`          :class:`SweepResult`                      ``harness sweep``
=========================  ========================================  ================================

The names ``render_table2``, ``build_report`` and ``run_sweep`` are not ``table2``, ``report`` and ``sweep``:
those are modules of the package (:mod:`harness.table2`, :mod:`harness.report`, :mod:`harness.sweep`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from harness import challenges as _challenges
from harness import runner as _runner
from harness import sandbox as _sandbox
from harness import table2 as _table2
from harness.atomic import write_text
from harness.contest import Contest, load_contest
from harness import intake as _intake
from harness import safe_files as _safe_files
from harness.errors import HarnessError
from harness.evaluate import TeamScore
from harness.intake import Added
from harness.io import VideoInfo, probe
from harness.progress import silent
from harness.recorded import NewContest, new_contest
from harness.references import compute as _compute
from harness.references.compute import ReferenceOptions, References
from harness.results import report_html
from harness.runner import RunRecord
from harness.ranking import Ranked, rank
from harness.scorer import Note, Scored, score
from harness.sweep import engine as _sweep_engine
from harness.sweep import spec as _sweep_spec
from harness.sweep.engine import SweepResult
from harness.synth import contest as _synth

__all__ = ["synthesize", "new_contest", "probe", "compute_references", "compute_reference", "add_submission", "run",
           "score", "render_table2", "build_report", "rank", "run_sweep", "Scored", "Note", "References",
           "ReferenceOptions", "TeamScore", "RunRecord", "VideoInfo", "NewContest", "Added", "Ranked", "SweepResult",
           "HarnessError"]

PathLike = str | os.PathLike


def synthesize(out_dir: PathLike, preset: str = "survishno2019", *, seed: int = 0, scale: float | None = None,
               duration_s: float | None = None, challenges: Sequence[str] | None = None, storage: str = "upright",
               frame_jitter_s: float | None = None, progress: Callable = silent) -> Path:
    """Write a synthetic contest folder with exact ground truth (``docs/contest-format.md``).

    Parameters
    ----------
    out_dir : path-like
        The contest folder to write (replaced whole).
    preset : str
        One of :data:`harness.synth.contest.PRESETS` (``"tiny"``: a few seconds, for tests and notebooks).
    seed : int
        Seed of every random draw: the same seed gives the same contest.
    scale : float, optional
        Image scale relative to the paper's 1080x1920 (default: the preset's).
    duration_s : float, optional
        Each video's duration (default: the preset's).
    challenges : sequence of str, optional
        Which challenges' videos to make (default: every one that can be synthesised).
    storage : {"upright", "sensor"}
        How the frames are stored (``harness synth --storage``).
    frame_jitter_s : float, optional
        RMS wander of the frame times, s (default: the preset's, 0).
    progress : callable
        :func:`harness.progress.bar` for a progress bar.

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    HarnessError
        A scale, duration, seed or jitter out of range.

    Examples
    --------
    >>> contest = harness.synthesize("contest", "tiny")  # doctest: +SKIP
    """
    _synth.check_options(scale=scale, duration_s=duration_s, seed=seed,
                         frame_jitter_ms=None if frame_jitter_s is None else frame_jitter_s * 1e3)
    return _synth.synthesize(out_dir, preset, seed=seed, scale=scale, duration_s=duration_s,
                             challenges=tuple(challenges or _synth.synthesizable()), storage=storage,
                             frame_jitter_s=frame_jitter_s, progress=progress)


def compute_references(contest: PathLike | Contest, *, out_dir: PathLike | None = None, only: str | None = None,
                       audio_lag_ms: float | str | None = None, candidates: Sequence[PathLike] = (),
                       lag_search_ms: float = 500.0, fps: float | None = None,
                       options: ReferenceOptions = ReferenceOptions()) -> References:
    """Compute a contest's references from its videos' soundtracks and write them (``docs/references.md``).

    Parameters
    ----------
    contest : path-like or Contest
        The contest folder.
    out_dir : path-like, optional
        Where to write them (default ``CONTEST/references``): ``C1_ias.csv``, ``C2_shaker.csv``,
        ``C2_modes.json``, ``meta.json`` and figures.
    only : str, optional
        One challenge only.
    audio_lag_ms : float or "auto", optional
        Default: each challenge's configured lag. ``"auto"``: estimated from ``candidates``.
    candidates : sequence of path-like
        Solver outputs (``t,ias_hz`` for C1, ``t,f_hz`` for C2) for ``"auto"``.
    lag_search_ms : float
        Half-range of the automatic lag search.
    fps : float, optional
        Frame rate (default: each challenge's ``f_fr_hz``).
    options : ReferenceOptions
        The C1 method's options (marks, marks model, interpolation, still gap).

    Returns
    -------
    References
        Where they were written and each challenge's result (``.meta``: its ``meta.json`` record).

    Raises
    ------
    HarnessError
        A bad contest folder, an unreadable soundtrack, an unusable automatic lag...

    Examples
    --------
    >>> refs = harness.compute_references("contest")  # doctest: +SKIP
    >>> refs.meta["c1"]["audio_lag_s"]  # doctest: +SKIP
    0.127
    """
    refs = _compute.of_contest(contest, options, audio_lag_ms=audio_lag_ms, fps=fps, candidates=candidates,
                               lag_search_ms=lag_search_ms, only=only, out_dir=out_dir)
    from harness.references.outputs import write_outputs  # the methods' modules: SciPy's signal processing

    write_outputs(refs.out_dir, list(refs.results))
    return refs


def compute_reference(challenge: str, source: PathLike, *, audio_lag_ms: float | str,
                      out_dir: PathLike | None = None, candidates: Sequence[PathLike] = (),
                      lag_search_ms: float = 500.0, fps: float | None = None,
                      options: ReferenceOptions = ReferenceOptions()) -> References:
    """Compute one challenge's reference from one video (with its soundtrack) or audio file, and write it.

    Parameters
    ----------
    challenge : str
        ``"c1"`` or ``"c2"`` (a challenge whose reference comes from a soundtrack).
    source : path-like
        The video with its soundtrack, or a WAV/FLAC file (then give ``fps``).
    audio_lag_ms : float or "auto"
        The audio lag, or ``"auto"`` with ``candidates``.
    out_dir : path-like, optional
        Where to write it (default ``references/``).
    candidates : sequence of path-like
        Solver outputs for ``"auto"``.
    lag_search_ms : float
        Half-range of the automatic lag search.
    fps : float, optional
        Frame rate (default: the video's).
    options : ReferenceOptions
        The C1 method's options; C1 needs ``ReferenceOptions(marks=...)``.

    Returns
    -------
    References

    Raises
    ------
    HarnessError
        An unreadable soundtrack, no marks count for C1, an unusable automatic lag...
    """
    refs = _compute.of_file(challenge, source, options, audio_lag_ms=audio_lag_ms, fps=fps, candidates=candidates,
                            lag_search_ms=lag_search_ms, out_dir=out_dir)
    from harness.references.outputs import write_outputs  # the methods' modules: SciPy's signal processing

    write_outputs(refs.out_dir, list(refs.results))
    return refs


def add_submission(source: PathLike, team: str, *, into: PathLike = "submissions",
                   max_entries: int = _safe_files.MAX_ENTRIES,
                   max_total_bytes: int = _safe_files.MAX_TOTAL_BYTES) -> Added:
    """Take a team's upload in: check it whole, then make it ``into/team/`` (``docs/submission-format.md``).

    Nothing is written unless every member passes (regular files and folders
    only: no link of any kind, device or FIFO; relative paths without ``..``;
    UTF-8 names; at most ``max_entries`` entries, ``max_total_bytes``, and 200
    times the archive's size). An earlier submission of the team is kept in
    ``into/.history/team/<UTC time>/``; the new one takes its place in one step.

    Parameters
    ----------
    source : path-like
        A zip, a tar (plain, .gz, .xz or .bz2), or a folder.
    team : str
        The team's folder name: one path component, printable, not starting with ``.`` or ``_``.
    into : path-like
        The submissions folder (created if needed).
    max_entries, max_total_bytes : int
        Most files and folders, and most bytes in all, the upload may hold.

    Returns
    -------
    Added
        The team's folder, what was written, and where the earlier submission was kept.

    Raises
    ------
    HarnessError
        A bad team name, an upload that is neither an archive nor a folder, a member breaking a rule
        (one line naming it and the rule).
    """
    limits = _safe_files.Limits(max_entries=max_entries, max_total_bytes=max_total_bytes)
    return _intake.add_submission(source, team, into=into, limits=limits)


def run(targets: Sequence[PathLike], contest: PathLike | Contest, *, runs_dir: PathLike | None = None,
        challenges: Sequence[str] | None = None, jobs: int = 1, rerun: bool = False, no_sandbox: bool = False,
        allow_weak_limits: bool = False, progress: Callable = silent) -> list[RunRecord]:
    """Run code submissions and baseline solvers on a contest's mute videos, in the sandbox (``docs/sandbox.md``).

    Parameters
    ----------
    targets : sequence of path-like or str
        Team folders, folders of team folders, ``solvers/``, or baselines' names (``"c2_unfold"``);
        folders holding results only are skipped (there is nothing to run).
    contest : path-like or Contest
        The contest folder.
    runs_dir : path-like, optional
        Where runs are kept and cached (default ``runs/<contest name>``): one folder per team and
        challenge with the results, logs and ``run.json``.
    challenges : sequence of str, optional
        Only these challenges (default: every challenge of the contest).
    jobs : int
        Runs in parallel.
    rerun : bool
        Ignore cached runs.
    no_sandbox : bool
        UNSAFE: run without bubblewrap (trusted code only; cgroup limits still apply).
    allow_weak_limits : bool
        Without a cgroup, run with per-process rlimits only instead of refusing.
    progress : callable
        :func:`harness.progress.bar` for a progress bar.

    Returns
    -------
    list of RunRecord
        One per entry and challenge run (``status`` ``ok``, ``timeout``, ``crashed``...).

    Raises
    ------
    HarnessError
        A target that is neither a folder nor a baseline, a bad contest, bubblewrap unusable
        (unless ``no_sandbox``).
    """
    for name in challenges or ():
        _challenges.get(name)  # an unknown name is an error, as on the command line
    if not isinstance(contest, Contest):
        contest = load_contest(contest)
    entries, _ = _runner.resolve_entries([os.fspath(t) for t in targets])
    if entries and not no_sandbox:
        _sandbox.require_bwrap()
    out = Path(runs_dir) if runs_dir else Path("runs") / contest.name
    return _runner.run_all(entries, contest, out, challenges=challenges, jobs=jobs, rerun=rerun,
                           no_sandbox=no_sandbox, progress=progress, allow_weak_limits=allow_weak_limits)


def _records_of(scores) -> list[dict]:
    """``scores.json`` records from a :class:`Scored`, TeamScores, such records, or a path to a ``scores.json``."""
    if isinstance(scores, Scored):
        scores = scores.records
    if isinstance(scores, (str, os.PathLike)):
        return _table2.load_scores(scores)
    return [r.to_json() if isinstance(r, TeamScore) else r for r in scores]


def render_table2(scores, fmt: str = "plain", *, edges_pct: tuple[float, ...] = _table2.PAPER_EDGES_PCT,
                  include_baselines: bool = False) -> str:
    """The paper's Table 2: how many C1 contributions fall in each band of E.

    Parameters
    ----------
    scores : Scored, sequence of TeamScore or of ``scores.json`` records, or path-like
        What :func:`score` returned, its records, or a ``scores.json`` (or a folder holding one).
    fmt : str
        A :mod:`tabulate` format: ``"plain"`` (the paper's layout), ``"github"`` (markdown), ``"html"``.
    edges_pct : tuple of float
        Band edges, in %.
    include_baselines : bool
        Count the organisers' baselines (the paper counts contestants only).

    Returns
    -------
    str
        The table, its caption, and a line naming the baselines left out or counted.

    Raises
    ------
    HarnessError
        An unreadable ``scores.json``, or bad band edges.
    """
    return _table2.of_records(_records_of(scores), fmt, edges_pct, include_baselines)


def build_report(scored: Scored, path: PathLike | None = None, *, title: str | None = None,
                 team_plots: int | None = None, best: int = 8,
                 edges_pct: tuple[float, ...] = _table2.PAPER_EDGES_PCT, include_baselines: bool = False) -> str:
    """The self-contained HTML report of a scoring (leaderboards, Table 2, figures, every team).

    Parameters
    ----------
    scored : Scored
        What :func:`score` returned (its records and bases).
    path : path-like, optional
        Also write the page there (atomically).
    title : str, optional
        Default ``"harness report: <contest name>"``, as ``harness score`` writes it.
    team_plots : int, optional
        Per-team plots for this many best teams of each challenge (default 20).
    best : int
        Teams drawn in the C1 figure.
    edges_pct : tuple of float
        Table 2's band edges, in %.
    include_baselines : bool
        Count the baselines in Table 2.

    Returns
    -------
    str
        The HTML page.
    """
    if title is None:
        title = f"harness report: {scored.contest.name}" if scored.contest else "harness report"
    html = report_html(list(scored.records), list(scored.bases), edges_pct, title=title, team_plots=team_plots,
                       best=best, include_baselines=include_baselines)
    if path is not None:
        write_text(Path(path), html)
    return html


def run_sweep(spec: PathLike | None, out_dir: PathLike, *, preset: str | None = None, jobs: int | None = None,
              scheduler: str | None = None, resume: bool = False, cache_dir: PathLike | None = None,
              threads: int | None = None, no_sandbox: bool = False, allow_weak_limits: bool = False,
              on_cell: Callable | None = None, on_start: Callable | None = None) -> SweepResult:
    """Run every entrant across a grid of synthetic conditions on Dask, and write where each breaks (``docs/sweep.md``).

    Parameters
    ----------
    spec : path-like or None
        A spec file (TOML); None with ``preset``.
    out_dir : path-like
        The sweep's folder: ``cells/`` (one record per cell, written as each finishes), ``sweep.csv``,
        ``sweep.json``, ``report.html``.
    preset : str, optional
        An embedded spec instead of a file (``"robustness"``).
    jobs : int, optional
        Worker processes of a local Dask cluster (default: the core count).
    scheduler : str, optional
        An existing Dask scheduler's address instead (``tcp://host:8786``).
    resume : bool
        Complete the sweep of ``out_dir``: its finished cells are not run again.
    cache_dir : path-like, optional
        Where workers keep the contests they synthesise (content-addressed).
    threads : int, optional
        Each cell's thread budget (``$HARNESS_THREADS``: encoder, decoders, OpenCV, BLAS, the runs' ``threads``
        limit); default 1 when a node runs more than one worker, else the contest's.
    no_sandbox, allow_weak_limits : bool
        As :func:`run`'s.
    on_cell : callable, optional
        ``on_cell(record, result_so_far)`` after each cell.
    on_start : callable, optional
        ``on_start(cells_to_run, cells_skipped)`` before the first.

    Returns
    -------
    SweepResult
        The spec, the cells' records and how many ran, were skipped and failed.

    Raises
    ------
    HarnessError
        A bad spec (or both or neither of ``spec`` and ``preset``), an ``out_dir`` holding a sweep without
        ``resume``, an unreachable scheduler.

    Examples
    --------
    >>> result = harness.run_sweep(None, "sweeps/robustness", preset="robustness")  # doctest: +SKIP
    """
    if (spec is None) == (preset is None):
        raise HarnessError("give a spec file or a preset (not both)",
                           hint=f"embedded presets: {', '.join(_sweep_spec.PRESETS)}")
    loaded = _sweep_spec.preset(preset) if preset else _sweep_spec.load(spec)
    if jobs is not None and jobs < 1:
        raise HarnessError(f"-j {jobs}: give at least one worker")
    if threads is not None and threads < 1:
        raise HarnessError(f"--threads {threads}: give at least one thread per cell")
    return _sweep_engine.run(loaded, out_dir, jobs=jobs, scheduler=scheduler, resume=resume, cache_dir=cache_dir,
                             threads=threads, no_sandbox=no_sandbox, allow_weak_limits=allow_weak_limits, on_cell=on_cell,
                             on_start=on_start)
