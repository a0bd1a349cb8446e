"""Intervals on the scores and the stability of each ranking: :mod:`harness.bootstrap` applied to score records.

:func:`assess` takes the records of a scoring (their per-frame terms,
``TeamScore.terms``, kept by each challenge's ``score``) and, for each
challenge and basis:

- one moving-block bootstrap of the grid's frames, shared by every team
  (block length from the ranking metric's own autocorrelation, at least a
  second: :func:`harness.bootstrap.block_frames`);
- the 95 % interval of every metric the challenge lists in
  ``interval_metrics`` that has terms: ``<metric>_lo`` and ``<metric>_hi``
  against the basis (a close-up window is resampled within itself, in blocks
  of at most a quarter of its frames);
- when the ranking metric has terms: each team's rank distribution, the
  pairwise ``P(E_A < E_B)`` and the groups that cannot be told apart
  (``TeamScore.ranking``);
- the reference's share (:meth:`harness.challenges.Challenge.reference_share`):
  the teams within it of the best are tied with the best.

The method is in ``docs/scoring.md`` ("Uncertainty"). Deterministic: every
random draw comes from ``numpy.random.default_rng([seed, challenge, basis])``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness import bootstrap as bs
from harness import challenges
from harness.basis import Basis
from harness.evaluate import TeamScore, ranked

#: Largest block of a close-up window's own bootstrap, as a fraction of its frames.
CLOSEUP_BLOCK_FRACTION = 0.25


@dataclass
class Stability:
    """The bootstrap of one challenge's ranking metric against one basis.

    Attributes
    ----------
    challenge, basis, metric : str
    teams : list of TeamScore
        The teams ranked, best first (by their point score).
    block_frames : int
        Block length of the resamples, frames.
    period_s : float
        The grid's frame period, s.
    closeup_block_frames : int or None
        Block length of a close-up window's own resamples.
    samples : ndarray, shape (samples, teams) or None
        The ranking metric of each team in each resample (None: the metric has no per-frame terms).
    p_better : ndarray, shape (teams, teams) or None
    ranks : dict or None
        :func:`harness.bootstrap.rank_summary`.
    groups : ndarray of int or None
    """

    challenge: str
    basis: str
    metric: str
    teams: list[TeamScore]
    block_frames: int
    period_s: float
    closeup_block_frames: int | None = None
    samples: np.ndarray | None = field(default=None, repr=False)
    p_better: np.ndarray | None = field(default=None, repr=False)
    ranks: dict | None = field(default=None, repr=False)
    groups: np.ndarray | None = None

    def to_json(self) -> dict:
        """What ``scores.json`` keeps of it (``uncertainty.challenges.<challenge>.<basis>``)."""
        out = {"metric": self.metric, "block_frames": self.block_frames,
               "block_s": round(self.block_frames * self.period_s, 6),
               "closeup_block_frames": self.closeup_block_frames, "teams": [r.team for r in self.teams]}
        if self.p_better is not None:
            out.update({"p_better": np.round(self.p_better, 4).tolist(),
                        "rank_frequency": np.round(self.ranks["frequency"], 4).tolist(),
                        "groups": self.groups.tolist()})
        return out


@dataclass
class Assessment:
    """What :func:`assess` found: each challenge and basis's :class:`Stability`, the reference's shares.

    Attributes
    ----------
    seed, samples : int
    level : float
    stability : dict
        ``(challenge, basis)`` -> :class:`Stability`.
    shares : dict
        Challenge -> :meth:`~harness.challenges.Challenge.reference_share` (``value``, ``method``).
    """

    seed: int
    samples: int
    level: float = bs.LEVEL
    stability: dict[tuple[str, str], Stability] = field(default_factory=dict)
    shares: dict[str, dict] = field(default_factory=dict)

    def to_json(self) -> dict:
        """The ``uncertainty`` object of ``scores.json``."""
        by: dict[str, dict] = {}
        for (challenge, basis), s in self.stability.items():
            by.setdefault(challenge, {})[basis] = s.to_json()
        return {"method": "moving-block bootstrap over frames, one set of resamples shared by every team",
                "seed": self.seed, "samples": self.samples, "level": self.level, "challenges": by,
                "reference_share": self.shares}


def _bootstrap(terms: list, counts: np.ndarray, sums: dict, mask: np.ndarray | None = None) -> np.ndarray:
    """Each team's metric (its :class:`~harness.scoring.RatioTerms`) in each resample of ``counts``.

    ``counts`` covers the frames of ``mask`` only when one is given. ``sums`` keeps the resampled
    sums of each set of per-frame arrays (keyed by identity), which metrics share (E's and RMS's numerator).
    """
    def resampled(arrays: list) -> np.ndarray:
        key = (id(counts), *map(id, arrays))
        if key not in sums:
            stack = np.stack(arrays)
            sums[key] = (counts @ (stack if mask is None else stack[:, mask]).T, arrays)  # arrays kept: ids stay valid
        return sums[key][0]

    out = bs.quotient(resampled([t.num for t in terms]), resampled([t.den for t in terms]))
    return np.sqrt(out) if terms[0].root else out


def _window_counts(mask: np.ndarray, block: int, samples: int, rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """Resamples of a window's frames within itself, as counts over the window's frames, and their block length."""
    n_w = int(mask.sum())
    small = int(max(1, min(block, np.floor(CLOSEUP_BLOCK_FRACTION * n_w))))
    return bs.block_counts(n_w, small, samples, rng), small


def assess(records: list[TeamScore], bases: list[Basis], *, seed: int = bs.DEFAULT_SEED,
           samples: int = bs.DEFAULT_SAMPLES, level: float = bs.LEVEL) -> Assessment:
    """Intervals, rank distributions, groups and ties of the scored ``records``; fills them in, returns the rest.

    Parameters
    ----------
    records : list of TeamScore
        Scored records (:func:`harness.evaluate.score_submissions`); each ``ok`` record
        gets ``<metric>_lo`` / ``_hi`` in ``against``, ``intervals`` and ``ranking``.
    bases : list of Basis
        What they were scored against (for the reference's share).
    seed : int
        The bootstrap's seed.
    samples : int
        Resamples (0: no bootstrap; the reference's share only).
    level : float
        Confidence level of the intervals and groups.

    Returns
    -------
    Assessment
    """
    out = Assessment(seed, samples, level)
    for ci, spec in enumerate(challenges.registry().values()):
        rows = [r for r in ranked(records, spec.name) if r.ok]
        for bi, basis in enumerate(b.name for b in bases):
            mine = [r for r in rows if r.terms.get(basis)]
            if mine and samples > 0:
                stability = _assess_one(spec, basis, mine, np.random.default_rng([seed, ci, bi]), samples, level)
                if stability is not None:
                    out.stability[(spec.name, basis)] = stability
        share = spec.reference_share(bases)
        if share is not None:
            out.shares[spec.name] = share
            _mark_ties(rows, spec.sort_metric, share["value"])
    return out


def _assess_one(spec, basis: str, rows: list[TeamScore], rng: np.random.Generator, samples: int,
                level: float) -> Stability | None:
    metrics = [m for m in spec.interval_metrics if any(m in r.terms[basis] for r in rows)]
    if not metrics:
        return None
    lead = spec.sort_metric if spec.sort_metric in metrics else metrics[0]
    lead_rows = [r for r in rows if lead in r.terms[basis]]
    first = lead_rows[0].terms[basis][lead]
    n = first.num.size
    block = bs.block_frames(np.stack([r.terms[basis][lead].num for r in lead_rows]), first.period_s)
    counts = bs.block_counts(n, block, samples, rng)
    how = (f"moving-block bootstrap over frames: {samples} resamples in blocks of {block} frames "
           f"({block * first.period_s:.3g} s), shared by every team; {100 * level:g} % percentile interval")
    stability = Stability(spec.name, basis, spec.sort_metric, [], block, first.period_s)
    sums: dict = {}
    for metric in metrics:
        have = [r for r in rows if metric in r.terms[basis] and r.terms[basis][metric].num.size == n]
        terms = [r.terms[basis][metric] for r in have]
        mask = terms[0].mask
        use, method = counts, how
        if mask is not None:
            use, small = _window_counts(mask, block, samples, rng)
            stability.closeup_block_frames = small
            method = how.replace(f"blocks of {block} frames ({block * first.period_s:.3g} s)",
                                 f"blocks of {small} frames within the window")
        values = _bootstrap(terms, use, sums, mask)
        lo, hi = bs.percentile_interval(values, level)
        for r, a, b in zip(have, lo, hi):
            r.against[basis][f"{metric}_lo"], r.against[basis][f"{metric}_hi"] = _num(a), _num(b)
            r.intervals[metric] = method
        if metric == spec.sort_metric:
            _rank(stability, have, values, level)
    return stability


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _rank(stability: Stability, teams: list[TeamScore], values: np.ndarray, level: float) -> None:
    """Rank distributions, ``P(A < B)`` and groups of ``teams`` from their resampled ``values``.

    The teams are put in the order of their point scores against this basis (the
    leaderboard's order is the first basis's), best first, which the groups walk.
    """
    point = np.array([t.metric(stability.metric, stability.basis) for t in teams], dtype=float)
    order = np.argsort(np.where(np.isnan(point), np.inf, point), kind="stable")
    teams, values = [teams[k] for k in order], values[:, order]
    stability.teams, stability.samples = teams, values
    stability.p_better = bs.p_better(values)
    stability.ranks = bs.rank_summary(bs.ranks(values), level)
    stability.groups = bs.groups(np.arange(len(teams)), stability.p_better, level)
    for k, r in enumerate(teams):
        r.ranking[stability.basis] = {"rank": k + 1, "rank_median": float(stability.ranks["median"][k]),
                                      "rank_lo": float(stability.ranks["interval"][0, k]),
                                      "rank_hi": float(stability.ranks["interval"][1, k]),
                                      "group": int(stability.groups[k]),
                                      "p_better_than_next": float(stability.p_better[k, k + 1])
                                      if k + 1 < len(teams) else None}


def _mark_ties(rows: list[TeamScore], metric: str, share: float) -> None:
    """``ranking.reference.tied_with_best``: the team's metric against the reference is within ``share`` of the best."""
    scored = [r for r in rows if r.metric(metric, "reference") is not None]
    if not scored:
        return
    best = min(r.metric(metric, "reference") for r in scored)
    for r in scored:
        r.ranking.setdefault("reference", {})["tied_with_best"] = r.metric(metric, "reference") - best <= share


def table2_spread(assessment: Assessment, records: list[dict], edges_pct: tuple[float, ...],
                  include_baselines: bool = False) -> dict[str, list[str]]:
    """Table 2's bootstrap spread: per basis, each band's 95 % interval of counts, ``"lo-hi"``, total row first.

    The bands are those of :func:`harness.table2.distribution` (highest E first);
    the counted teams are those Table 2 counts (``records``: ``scores.json``'s,
    baselines left out unless ``include_baselines``), scored with terms.
    """
    from harness.table2 import is_baseline

    spec = next((c for c in challenges.registry().values() if c.table2_metric), None)
    out: dict[str, list[str]] = {}
    if spec is None:
        return out
    counted = {r["team"] for r in records if r.get("challenge") == spec.name and r.get("status") == "ok"
               and (include_baselines or not is_baseline(r))}
    for (challenge, basis), s in assessment.stability.items():
        if challenge != spec.name or s.samples is None:
            continue
        keep = [k for k, r in enumerate(s.teams) if r.team in counted]
        spread = bs.band_counts(s.samples[:, keep], np.sort(np.asarray(edges_pct, dtype=float)) / 100,
                                assessment.level)
        lo, hi = spread["interval"][:, ::-1].astype(int)
        out[basis] = [""] + [f"{a}-{b}" if a != b else f"{a}" for a, b in zip(lo, hi)]
    return out
