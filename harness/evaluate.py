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

from harness import challenges, scoring
from harness.basis import Basis
from harness.progress import silent
from harness.submissions import TeamEntry, load_team, team_folders


@dataclass
class TeamScore:
    """The score of one team on one challenge (or a folder rejected before any challenge could be read).

    Attributes
    ----------
    team : str
        Folder name.
    name : str
        Display name.
    challenge : str or None
        The challenge's name (:mod:`harness.challenges`); None when the folder is
        rejected as a whole (no results, code only, failed run...).
    status : {"ok", "rejected"}
    reason : str or None
        Why it is rejected.
    against : dict
        Basis name (``"reference"``, ``"truth"``) -> metric name -> value (float or None).
    submitted : dict
        What the team claimed besides its series (C2: modes and f_sh; C1: f_sh, scan
        direction, blade and hole counts, those of ``C1.json`` it gives).
    notes : list of str
        Remarks that do not reject (e.g. a C2 track that could not be scored).
    closeup : dict or None
        C1 close-up window ``{"start_s", "duration_s"}``.
    series : dict or None
        Arrays for figures (never written to JSON): C1 ``t_s, ias_hz`` (magnitude), C2 ``t_s, f_hz, view``.
    terms : dict
        Basis name -> metric name -> :class:`harness.scoring.RatioTerms`: the per-frame terms of the
        metrics a bootstrap over frames gives an interval (never written to JSON).
    intervals : dict
        Metric name -> how its interval (``<metric>_lo``, ``<metric>_hi`` against each basis) was
        made, or why there is none (:mod:`harness.uncertainty`).
    ranking : dict
        Basis name -> the team's rank distribution and group (:mod:`harness.uncertainty`).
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
    terms: dict[str, dict[str, scoring.RatioTerms]] = field(default_factory=dict, repr=False)
    intervals: dict[str, str] = field(default_factory=dict)
    ranking: dict[str, dict[str, Any]] = field(default_factory=dict)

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
        rec.update({"submitted": self.submitted, "closeup": self.closeup, "intervals": self.intervals,
                    "ranking": self.ranking, "notes": self.notes, "info": self.info, "path": self.path})
        return rec

    def reject(self, reason: str) -> TeamScore:
        """Mark rejected (metrics dropped); returns self."""
        self.status, self.reason, self.against, self.series, self.closeup = "rejected", reason, {}, None, None
        self.terms, self.intervals, self.ranking = {}, {}, {}
        return self


@dataclass(frozen=True)
class ScoreOptions:
    """Options of the scoring (``docs/scoring.md``); ``series`` applies to the scored time series (C1's IAS, and
    the C2 track without lag)."""

    series: scoring.SeriesOptions = scoring.SeriesOptions()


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
        else:
            rec = TeamScore(entry.team, entry.name, challenge, path=str(entry.path), info=entry.info)
            out.append(challenges.get(challenge).score(rec, entry.results[challenge], bases, options))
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
    key = challenges.get(challenge).sort_metric
    ok = sorted((r for r in mine if r.ok), key=lambda r: (r.metric(key) is None, r.metric(key) or 0.0, r.team))
    return ok + sorted((r for r in mine if not r.ok), key=lambda r: r.team)
