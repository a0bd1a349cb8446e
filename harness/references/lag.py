"""The audio lag that minimises solvers' E (``--audio-lag-ms auto``).

For each solver output, ``E(lag)`` (the paper's error, Sec. 3.5, as the scorer
computes it: :func:`harness.scoring.e_score` with trapezoid weights) is evaluated
on the frames where the reference exists for every lag of ``+/- search_s``, and
minimised by the scorer's own search (:func:`harness.scoring.minimise_over_lag`:
a coarse grid, a 1 ms grid around its best, Brent's method to 1 us). The uncertainty of one solver's lag is the
Gauss-Newton standard error ``sigma_r / sqrt(sum (d ref / d lag)^2)``, widened
for residuals correlated from frame to frame (effective count
``n (1 - rho) / (1 + rho)``, ``rho`` their lag-one autocorrelation). Several
solvers are combined by inverse-variance weighting; the reported uncertainty is
the larger of the combined standard error and the scatter of the estimates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.scoring import e_score, frame_period_s, minimise_over_lag, trapezoid_weights


@dataclass(frozen=True)
class LagEstimate:
    """The lag found, its uncertainty, and one estimate per solver output."""

    lag_s: float
    sigma_s: float
    per_candidate: tuple
    at_search_edge: bool


def estimate_lag(reference: Callable[[np.ndarray, float], np.ndarray], candidates: list[tuple[np.ndarray, np.ndarray]],
                 *, search_s: float = 0.5, step_s: float = 1e-3) -> LagEstimate:
    """Estimate the audio lag from solver outputs.

    Parameters
    ----------
    reference : callable
        ``reference(t_s, lag_s)`` -> the reference at video times ``t_s`` for that lag (NaN where unusable).
    candidates : list of (t_s, values)
        Solver outputs.
    search_s, step_s : float
        Search half-range and grid step.
    """
    per = []
    edge = False
    for t, v in candidates:
        t, v = np.asarray(t, float), np.asarray(v, float)
        lag, e_min = _best_lag(reference, t, v, search_s, step_s)
        edge |= abs(lag) >= search_s - step_s
        ref = reference(t, lag)
        d = (reference(t, lag + 0.5 * step_s) - reference(t, lag - 0.5 * step_s)) / step_s
        ok = np.isfinite(ref) & np.isfinite(d) & np.isfinite(v)
        r = v[ok] - ref[ok]
        n = r.size
        rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if n > 3 and np.std(r) > 0 else 0.0
        rho = min(max(rho, 0.0), 0.99)
        n_eff = max(n * (1 - rho) / (1 + rho), 1.0)
        sigma = float(np.std(r) / np.sqrt(max(np.sum(d[ok] ** 2), 1e-300)) * np.sqrt(n / n_eff))
        per.append({"lag_s": float(lag), "sigma_s": sigma, "e_min": e_min})
    lags = np.array([p["lag_s"] for p in per])
    w = 1.0 / np.maximum(np.array([p["sigma_s"] for p in per]), 1e-9) ** 2
    lag = float(np.sum(w * lags) / np.sum(w))
    sigma = float(np.sqrt(1.0 / np.sum(w)))
    if lags.size > 1:
        sigma = max(sigma, float(np.std(lags, ddof=1) / np.sqrt(lags.size)))
    return LagEstimate(lag_s=lag, sigma_s=sigma, per_candidate=tuple(per), at_search_edge=bool(edge))


def _best_lag(reference: Callable[[np.ndarray, float], np.ndarray], t_s: np.ndarray, values: np.ndarray,
              search_s: float, step_s: float) -> tuple[float, float]:
    """The lag minimising one output's E, compared on the same frames for every lag, and that E."""
    if t_s.size < 2:
        return 0.0, float("inf")
    ok = np.isfinite(values) & np.isfinite(reference(t_s, -search_s)) & np.isfinite(reference(t_s, search_s))
    if ok.sum() < 3:
        return 0.0, float("inf")
    t, v = t_s[ok], values[ok]
    w = trapezoid_weights(t, frame_period_s(t_s))

    def e_at(lags_s: np.ndarray) -> np.ndarray:
        out = np.full(len(lags_s), np.inf)
        for k, g in enumerate(lags_s):
            ref = reference(t, float(g))
            if np.all(np.isfinite(ref)) and np.dot(w, ref * ref) > 0:
                out[k] = e_score(ref, v, w)
        return out

    return minimise_over_lag(e_at, search_s, step_s, frame_period_s(t_s))
