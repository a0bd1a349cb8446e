"""Scoring teams: loaded submissions x bases (reference, truth) -> one :class:`TeamScore` per team and challenge.

This is the function the rest of the harness calls: :func:`score_submissions`.
The record fields and metric names are documented in ``docs/scoring.md``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness import scoring
from harness.basis import Basis
from harness.progress import silent
from harness.submissions import (TeamEntry, load_team, team_folders)

#: Name of each C1 metric in a record -> key in :func:`harness.scoring.series_metrics`'s result.
C1_METRICS = {"e": "e", "rms_hz": "rms", "e_closeup": "e_closeup", "lag_s": "lag_s", "e_at_lag": "e_at_lag"}
#: Scores of the C1 side estimates of ``C1.json`` and ``C1_centre.csv`` (against a truth that gives them).
C1_ESTIMATE_METRICS = ("f_sh_rel_err", "direction_ok", "n_blades_ok", "n_holes_ok", "centre_rms_px")
#: The claims of ``C1.json`` that are scored (in ``submitted`` when given).
#: The C2 metrics, in display order.
C2_METRICS = ("direct_err_hz", "direct_rel_err", "shadow_err_hz", "shadow_rel_err", "mean_rel_mode_err",
              "shutter_err_hz", "shutter_rel_err", "track_e", "track_rms_hz")
#: The metric each challenge's leaderboard is sorted by.
SORT_METRIC = {"c1": "e", "c2": "mean_rel_mode_err"}


@dataclass
class TeamScore:
    """The score of one team on one challenge (or a folder rejected before any challenge could be read).

    Attributes
    ----------
    team : str
        Folder name.
    name : str
        Display name.
    challenge : {"c1", "c2"} or None
        None when the folder is rejected as a whole (no results, code only, failed run...).
    status : {"ok", "rejected"}
    reason : str or None
        Why it is rejected.
    against : dict
        Basis name (``"reference"``, ``"truth"``) -> metric name -> value (float or None).
    submitted : dict
        What the team claimed besides its series: C2 modes and f_sh; C1 f_sh, scan
        direction, blade and hole counts (those of ``C1.json`` it gives).
    notes : list of str
        Remarks that do not reject (e.g. a C2 track that could not be scored).
    closeup : dict or None
        C1 close-up window ``{"start_s", "duration_s"}``.
    series : dict or None
        Arrays for figures (never written to JSON): C1 ``t_s, ias_hz`` (magnitude), C2 ``t_s, f_hz, view``.
    """

    team: str
    name: str
    challenge: str | None
    status: str = "ok"
    reason: str | None = None
    path: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    against: dict[str, dict[str, float | None]] = field(default_factory=dict)
    submitted: dict[str, float | None] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    closeup: dict[str, float] | None = None
    series: dict[str, np.ndarray] | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def metric(self, name: str, basis: str | None = None) -> float | None:
        """A metric against ``basis`` (the first basis scored if None)."""
        if not self.against:
            return None
        table = self.against.get(basis) if basis else next(iter(self.against.values()))
        return None if table is None else table.get(name)

    def to_json(self) -> dict[str, Any]:
        """The record of ``scores.json`` (no arrays; NaN never appears)."""
        rec = {"team": self.team, "name": self.name, "challenge": self.challenge, "status": self.status,
               "reason": self.reason}
        rec.update({b: dict(m) for b, m in self.against.items()})
        rec.update({"submitted": self.submitted, "closeup": self.closeup, "notes": self.notes, "info": self.info,
                    "path": self.path})
        return rec

    def reject(self, reason: str) -> TeamScore:
        """Mark rejected (metrics dropped); returns self."""
        self.status, self.reason, self.against, self.series, self.closeup = "rejected", reason, {}, None, None
        return self


@dataclass(frozen=True)
class ScoreOptions:
    """Options of the scoring (``docs/scoring.md``); ``series`` applies to C1 (and to the C2 track, without lag)."""

    series: scoring.SeriesOptions = scoring.SeriesOptions()


def _prefix(basis: Basis, bases: list[Basis]) -> str:
    return f"against {basis.name}: " if len(bases) > 1 else ""


def _score_c1(entry: TeamEntry, bases: list[Basis], options: ScoreOptions) -> TeamScore:
    rec = TeamScore(entry.team, entry.name, "c1", path=str(entry.path), info=entry.info)
    usable = [b for b in bases if b.c1 is not None]
    if not usable:
        return rec.reject("not scored: no C1 reference or truth available")
    t, v = entry.c1["t_s"], np.abs(entry.c1["ias_hz"])
    first = usable[0].c1
    window = scoring.closeup_window(first["t_s"], first["ias_hz"], options.series.closeup_s,
                                    options.series.closeup_start_s)
    rec.closeup = {"start_s": window[0], "duration_s": window[1]}
    for basis in usable:
        try:
            m = scoring.series_metrics(t, v, basis.c1["t_s"], basis.c1["ias_hz"], options.series, window)
        except scoring.CoverageError as exc:
            return rec.reject(f"C1.csv: {_prefix(basis, usable)}{exc}")
        rec.against[basis.name] = {name: m[key] for name, key in C1_METRICS.items()}
    rec.series = {"t_s": t, "ias_hz": v}
    _score_c1_estimates(rec, entry, usable)
    return rec


def _score_c1_estimates(rec: TeamScore, entry: TeamEntry, bases: list[Basis]) -> None:
    """Add the C1 estimate metrics (:data:`C1_ESTIMATE_METRICS`, null where not known) and the claims to ``rec``."""
    claims, centre, notes = entry.c1_estimates or ({}, None, [])
    rec.submitted.update(claims)
    rec.notes.extend(notes)
    for basis in bases:
        truth = basis.c1_known
        m = dict.fromkeys(C1_ESTIMATE_METRICS)
        m.update(scoring.c1_estimate_metrics(claims, truth))
        if centre is not None and truth.get("centre") is not None:
            try:
                m["centre_rms_px"] = scoring.centre_rms_px(centre["t_s"], centre["xy_px"], truth["centre"]["t_s"],
                                                           truth["centre"]["xy_px"])
            except scoring.CoverageError as exc:
                rec.notes.append(f"C1_centre.csv not scored: {_prefix(basis, bases)}{exc}")
        rec.against[basis.name].update(m)


def _score_c2(entry: TeamEntry, bases: list[Basis], options: ScoreOptions) -> TeamScore:
    rec = TeamScore(entry.team, entry.name, "c2", path=str(entry.path), info=entry.info)
    cand = entry.c2
    rec.submitted = {"direct_hz": cand.modes_hz["direct"], "shadow_hz": cand.modes_hz["shadow"],
                     "shutter_hz": cand.shutter_hz}
    usable = [b for b in bases if b.has("c2")]
    if not usable:
        return rec.reject("not scored: no C2 reference or truth available")
    track_options = scoring.SeriesOptions(closeup_s=options.series.closeup_s, max_lag_s=0.0)
    for basis in usable:
        m: dict[str, float | None] = dict.fromkeys(C2_METRICS)
        if basis.c2_modes is not None:
            m.update(scoring.mode_metrics(cand.modes_hz, basis.c2_modes))
        if cand.shutter_hz is not None and basis.shutter_hz is not None:
            m["shutter_err_hz"] = cand.shutter_hz - basis.shutter_hz
            m["shutter_rel_err"] = scoring.relative_error(cand.shutter_hz, basis.shutter_hz)
        if cand.track is not None and basis.c2_track is not None:
            try:
                tm = scoring.series_metrics(cand.track["t_s"], cand.track["f_hz"], basis.c2_track["t_s"],
                                            basis.c2_track["f_hz"], track_options)
                m["track_e"], m["track_rms_hz"] = tm["e"], tm["rms"]
            except scoring.CoverageError as exc:
                rec.notes.append(f"C2.csv not scored: {_prefix(basis, usable)}{exc}")
        rec.against[basis.name] = m
    if cand.track is not None:
        rec.series = dict(cand.track)
    return rec


def score_entry(entry: TeamEntry, bases: list[Basis], options: ScoreOptions = ScoreOptions()) -> list[TeamScore]:
    """The records of one loaded team folder: one per challenge entered (or one with challenge None)."""
    if None in entry.rejected:
        return [TeamScore(entry.team, entry.name, None, path=str(entry.path), info=entry.info)
                .reject(entry.rejected[None])]
    out = []
    for challenge in entry.challenges:
        if challenge in entry.rejected:
            out.append(TeamScore(entry.team, entry.name, challenge, path=str(entry.path), info=entry.info)
                       .reject(entry.rejected[challenge]))
        elif challenge == "c1":
            out.append(_score_c1(entry, bases, options))
        else:
            out.append(_score_c2(entry, bases, options))
    return out


def score_submissions(submission_dirs: Iterable[str | os.PathLike], references: Basis | None,
                      truth: Basis | None = None, options: ScoreOptions = ScoreOptions(),
                      progress: Callable = silent) -> list[TeamScore]:
    """Score every team folder.

    Parameters
    ----------
    submission_dirs : iterable of path-like
        Team folders, or folders of team folders (:func:`harness.submissions.team_folders`).
        A team folder holds result files, and optionally ``run.json`` (the
        sandbox's run record): a status other than ``ok`` rejects the team
        with its reason.
    references : Basis or None
        :func:`harness.basis.load_references`.
    truth : Basis, optional
        :func:`harness.basis.load_truth`, for a synthetic contest: every metric
        is computed against it too.
    options : ScoreOptions
    progress : callable
        :func:`harness.progress.bar` for a progress bar.

    Returns
    -------
    list of TeamScore
        In folder order; each team's records in challenge order.
    """
    bases = [b for b in (references, truth) if b is not None]
    folders = team_folders(list(submission_dirs))
    records: list[TeamScore] = []
    for folder in progress(folders, total=len(folders), desc="scoring", unit="team"):
        records.extend(score_entry(load_team(Path(folder)), bases, options))
    return records


def ranked(records: list[TeamScore], challenge: str) -> list[TeamScore]:
    """The records of ``challenge``: scored ones by increasing sort metric, then rejected ones by team."""
    mine = [r for r in records if r.challenge == challenge]
    key = SORT_METRIC[challenge]
    ok = sorted((r for r in mine if r.ok), key=lambda r: (r.metric(key) is None, r.metric(key) or 0.0, r.team))
    return ok + sorted((r for r in mine if not r.ok), key=lambda r: r.team)
