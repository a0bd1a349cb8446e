"""The audio lag that minimises solvers' E (``--audio-lag-ms auto``).

For each solver output, ``E(lag)`` (the paper's error, Sec. 3.5) is evaluated on a
1 ms grid over ``+/- search_s``, and its minimum refined by a parabola through
the three grid points around it. The uncertainty of one solver's lag is the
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


@dataclass(frozen=True)
class LagEstimate:
    """The lag found, its uncertainty, and one estimate per solver output."""

    lag_s: float
    sigma_s: float
    per_candidate: tuple
    at_search_edge: bool


def _e(ref: np.ndarray, cand: np.ndarray) -> float:
    ok = np.isfinite(ref) & np.isfinite(cand)
    if ok.sum() < 3:
        return np.inf
    return float(np.sum((cand[ok] - ref[ok]) ** 2) / np.sum(ref[ok] ** 2))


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
    grid = np.arange(-search_s, search_s + 0.5 * step_s, step_s)
    per = []
    edge = False
    for t, v in candidates:
        t, v = np.asarray(t, float), np.asarray(v, float)
        e = np.array([_e(reference(t, g), v) for g in grid])
        i = int(np.argmin(e))
        edge |= i in (0, grid.size - 1)
        lag = grid[i]
        if 0 < i < grid.size - 1 and np.all(np.isfinite(e[i - 1:i + 2])):
            den = e[i - 1] - 2 * e[i] + e[i + 1]
            if den > 0:
                lag += 0.5 * step_s * (e[i - 1] - e[i + 1]) / den
        ref = reference(t, lag)
        d = (reference(t, lag + 0.5 * step_s) - reference(t, lag - 0.5 * step_s)) / step_s
        ok = np.isfinite(ref) & np.isfinite(d) & np.isfinite(v)
        r = v[ok] - ref[ok]
        n = r.size
        rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if n > 3 and np.std(r) > 0 else 0.0
        rho = min(max(rho, 0.0), 0.99)
        n_eff = max(n * (1 - rho) / (1 + rho), 1.0)
        sigma = float(np.std(r) / np.sqrt(max(np.sum(d[ok] ** 2), 1e-300)) * np.sqrt(n / n_eff))
        per.append({"lag_s": float(lag), "sigma_s": sigma, "e_min": float(np.min(e))})
    lags = np.array([p["lag_s"] for p in per])
    w = 1.0 / np.maximum(np.array([p["sigma_s"] for p in per]), 1e-9) ** 2
    lag = float(np.sum(w * lags) / np.sum(w))
    sigma = float(np.sqrt(1.0 / np.sum(w)))
    if lags.size > 1:
        sigma = max(sigma, float(np.std(lags, ddof=1) / np.sqrt(lags.size)))
    return LagEstimate(lag_s=lag, sigma_s=sigma, per_candidate=tuple(per), at_search_edge=bool(edge))
