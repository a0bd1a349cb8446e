"""The audio lag that minimises solvers' E (``--audio-lag-ms auto``).

For each solver output, ``E(lag)`` (the paper's error, Sec. 3.5, as the scorer
computes it: :func:`harness.scoring.e_score` with trapezoid weights) is evaluated
on the frames where the reference exists for every lag of ``+/- search_s``, and
minimised by the scorer's own search (:func:`harness.scoring.minimise_over_lag`:
a coarse grid half a frame period apart, a ``step_s`` (1 ms) grid around its
best, Brent's method to 1 us).

Uncertainty of one output's lag, the larger of:

- the Gauss-Newton standard error ``sigma_r / sqrt(sum (d ref / d lag)^2)``
  (``r`` the residual at the minimum, ``d`` the reference's derivative by the
  lag), widened for residuals correlated from frame to frame (effective count
  ``n_eff = n (1 - rho) / (1 + rho)``, ``rho`` their lag-one autocorrelation).
  This is the lag change that raises E by its own noise, ``E_min / n_eff``:
  near its minimum ``E(lag) ~ E_min + c (lag - lag_min)^2`` with
  ``c = sum w d^2 / sum w ref^2``, and ``sigma^2 = E_min / (n_eff c)``. It is the
  statistical error when the residual is the output's own noise (measured on
  C1: three outputs with 1 % or 5 % white error scatter by half to two thirds
  of it; on C2, whose frequency changes in few places, E is far from a
  parabola at such errors and they scatter by twice it);
- the floor ``step_s / 2`` (0.5 ms), the resolution the search is built on.
  The statistic does not see the reference's own systematic error: with the
  exact truth as the output, ``r`` is only the reference's small error and the
  standard error falls to tens of microseconds, while the minimum can sit a
  millisecond off (``docs/references.md``). Nor does it see the frame-timing
  resolution (container time bases, 1/15360 s and the like; frame times in
  the CSVs to the microsecond), which is below the floor.

Several outputs are combined by inverse-variance weighting; the reported
uncertainty is the largest of the combined standard error, the scatter of the
estimates (standard error of their mean) and the floor (common to every output:
not reduced by combining them).

An estimate is not to be used (:attr:`LagEstimate.usable` is false, and
``harness references`` stops) when any output's minimum is on the search edge
(the lag may lie beyond it), or the uncertainty exceeds :data:`MAX_SIGMA_S`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.scoring import e_score, frame_period_s, minimise_over_lag, trapezoid_weights

#: An automatic lag less certain than this (s) is not used: 50 ms is a frame and a half at 30 fps.
MAX_SIGMA_S = 0.05


@dataclass(frozen=True)
class LagEstimate:
    """The lag found (s), its uncertainty (s), one record per solver output, and whether to use it.

    Attributes
    ----------
    per_candidate : tuple of dict
        ``lag_s``, ``sigma_s`` (the larger of ``sigma_gauss_newton_s`` and the floor), ``sigma_gauss_newton_s``,
        ``e_min``, ``n_frames``, ``at_search_edge``.
    at_search_edge : bool
        Some output's minimum is on the search edge.
    floor_s : float
        The resolution floor, ``step_s / 2``.
    """

    lag_s: float
    sigma_s: float
    per_candidate: tuple
    at_search_edge: bool
    floor_s: float
    search_s: float

    @property
    def usable(self) -> bool:
        """No minimum on the search edge, and an uncertainty within :data:`MAX_SIGMA_S`."""
        return not self.at_search_edge and self.sigma_s <= MAX_SIGMA_S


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
        Search half-range and fine grid step, s.

    Returns
    -------
    LagEstimate
    """
    floor_s = 0.5 * step_s
    per = [_one_output(reference, np.asarray(t, float), np.asarray(v, float), search_s, step_s, floor_s)
           for t, v in candidates]
    lags = np.array([p["lag_s"] for p in per])
    w = 1.0 / np.array([p["sigma_s"] for p in per]) ** 2  # 0 for an output without a lag
    if not np.sum(w) > 0:
        return LagEstimate(lag_s=float("nan"), sigma_s=float("inf"), per_candidate=tuple(per),
                           at_search_edge=any(p["at_search_edge"] for p in per), floor_s=floor_s, search_s=search_s)
    lag = float(np.sum(w * lags) / np.sum(w))
    sigma = max(float(np.sqrt(1.0 / np.sum(w))), floor_s)
    if lags.size > 1:
        sigma = max(sigma, float(np.std(lags, ddof=1) / np.sqrt(lags.size)))
    return LagEstimate(lag_s=lag, sigma_s=sigma, per_candidate=tuple(per),
                       at_search_edge=any(p["at_search_edge"] for p in per), floor_s=floor_s, search_s=search_s)


def _one_output(reference, t_s: np.ndarray, values: np.ndarray, search_s: float, step_s: float,
                floor_s: float) -> dict:
    """One output's lag, E at it, and its uncertainty (the module's notes), s."""
    e_at, n = _e_versus_lag(reference, t_s, values, search_s)
    lag, e_min = minimise_over_lag(e_at, search_s, step_s, frame_period_s(t_s)) if e_at else (0.0, float("inf"))
    if not np.isfinite(e_min):  # no frame where the reference exists at every lag
        return {"lag_s": 0.0, "sigma_s": float("inf"), "sigma_gauss_newton_s": float("inf"), "e_min": float("inf"),
                "n_frames": n, "at_search_edge": False}
    ref = reference(t_s, lag)
    d = (reference(t_s, lag + 0.5 * step_s) - reference(t_s, lag - 0.5 * step_s)) / step_s
    ok = np.isfinite(ref) & np.isfinite(d) & np.isfinite(values)
    r = values[ok] - ref[ok]
    rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if r.size > 3 and np.std(r) > 0 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    n_eff = max(r.size * (1 - rho) / (1 + rho), 1.0)
    gauss_newton = float(np.std(r) / np.sqrt(max(np.sum(d[ok] ** 2), 1e-300)) * np.sqrt(r.size / n_eff))
    return {"lag_s": float(lag), "sigma_s": max(gauss_newton, floor_s), "sigma_gauss_newton_s": gauss_newton,
            "e_min": float(e_min), "n_frames": int(n), "at_search_edge": bool(abs(lag) >= search_s - step_s)}


def _e_versus_lag(reference, t_s: np.ndarray, values: np.ndarray, search_s: float):
    """``E(lags)`` of one output on the frames where the reference exists at both search ends, and their count.

    Comparing the same frames at every lag keeps E(lag) one function (no jump where a frame enters).
    """
    if t_s.size < 2:
        return None, 0
    ok = np.isfinite(values) & np.isfinite(reference(t_s, -search_s)) & np.isfinite(reference(t_s, search_s))
    if ok.sum() < 3:
        return None, int(ok.sum())
    t, v = t_s[ok], values[ok]
    w = trapezoid_weights(t, frame_period_s(t_s))

    def e_at(lags_s: np.ndarray) -> np.ndarray:
        out = np.full(len(lags_s), np.inf)
        for k, g in enumerate(lags_s):
            ref = reference(t, float(g))
            if np.all(np.isfinite(ref)) and np.dot(w, ref * ref) > 0:
                out[k] = e_score(ref, v, w)
        return out

    return e_at, int(ok.sum())
