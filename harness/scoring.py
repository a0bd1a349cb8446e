"""The contest's metrics, as pure functions on numpy arrays (the rules are in ``docs/scoring.md``).

Everything here works on a **frame grid**: the times ``t_s`` of the frames a
reference (or the truth) gives, increasing. Integrals over time use the
trapezoid rule on that grid, written as weights (:func:`trapezoid_weights`), so
that ``integral(f) = sum(w * f)``. A segment between two grid frames more than
:data:`MAX_STEP_FRAMES` frame periods apart (a hole in the reference) carries no
weight: nothing is integrated where the reference has no value.

Metric values are plain floats; errors are fractions, never percent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A step longer than this many frame periods is a gap (in a reference grid or in a candidate).
MAX_STEP_FRAMES = 1.5

#: A candidate may stop short of the grid's first or last frame by at most this many frame periods.
EDGE_TOLERANCE_FRAMES = 1.0


class CoverageError(ValueError):
    """A candidate does not cover the frames it is scored on; the message says which span is missing."""


def frame_period_s(t_s: np.ndarray) -> float:
    """The frame period of a grid: the median step of ``t_s`` (s)."""
    t_s = np.asarray(t_s, dtype=float)
    if t_s.size < 2:
        raise ValueError("a frame grid needs at least two frames")
    return float(np.median(np.diff(t_s)))


def trapezoid_weights(t_s: np.ndarray, period_s: float | None = None) -> np.ndarray:
    """Trapezoid-rule weights on a grid: ``integral(f dt) = sum(w * f)``.

    Segments longer than :data:`MAX_STEP_FRAMES` frame periods get no weight.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Increasing frame times, s.
    period_s : float, optional
        Frame period; the grid's median step by default.

    Returns
    -------
    ndarray, shape (n,)
        Weights in s.
    """
    t_s = np.asarray(t_s, dtype=float)
    dt = np.diff(t_s)
    period_s = frame_period_s(t_s) if period_s is None else period_s
    dt = np.where(dt <= MAX_STEP_FRAMES * period_s, dt, 0.0)
    w = np.zeros_like(t_s)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w


def e_score(ref: np.ndarray, cand: np.ndarray, weights: np.ndarray) -> float:
    """The paper's error score ``E = integral((cand - ref)^2) / integral(ref^2)`` (a fraction).

    Parameters
    ----------
    ref, cand : ndarray, shape (n,)
        Reference and candidate on the same frames (the candidate as scored:
        for C1 its magnitude, see :func:`c1_metrics`).
    weights : ndarray, shape (n,)
        Trapezoid weights of those frames (:func:`trapezoid_weights`).
    """
    den = float(np.dot(weights, ref * ref))
    if not den > 0:
        raise ValueError("the reference is zero over the scored frames: E is undefined")
    d = cand - ref
    return float(np.dot(weights, d * d)) / den


def rms_error(ref: np.ndarray, cand: np.ndarray, weights: np.ndarray) -> float:
    """Time-weighted RMS of ``cand - ref`` (same unit as the signals)."""
    d = cand - ref
    return float(np.sqrt(np.dot(weights, d * d) / np.sum(weights)))


def resample_to_grid(t_cand: np.ndarray, v_cand: np.ndarray, t_grid: np.ndarray,
                     period_s: float | None = None) -> np.ndarray:
    """A candidate's values at the grid frames, by the rules of ``docs/scoring.md``.

    - Candidate times equal to the grid times (to 1e-4 frame period): the values as they are.
    - Otherwise linear interpolation at the grid times.
    - A grid frame before the candidate's first time or after its last is given
      the end value if it is at most :data:`EDGE_TOLERANCE_FRAMES` frame period away;
      farther, the candidate is rejected.
    - A grid frame that falls in a step of the candidate longer than
      :data:`MAX_STEP_FRAMES` frame periods rejects the candidate.

    Parameters
    ----------
    t_cand : ndarray, shape (m,)
        Candidate times, strictly increasing, s.
    v_cand : ndarray, shape (m,)
        Candidate values.
    t_grid : ndarray, shape (n,)
        Grid frame times, s.
    period_s : float, optional
        Frame period of the grid (its median step by default).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    CoverageError
        With the missing span or the gap in words.
    """
    t_cand = np.asarray(t_cand, dtype=float)
    v_cand = np.asarray(v_cand, dtype=float)
    t_grid = np.asarray(t_grid, dtype=float)
    period_s = frame_period_s(t_grid) if period_s is None else period_s
    if t_cand.shape == t_grid.shape and np.all(np.abs(t_cand - t_grid) <= 1e-4 * period_s):
        return v_cand.copy()
    tol = EDGE_TOLERANCE_FRAMES * period_s * (1 + 1e-6)
    if t_cand[0] > t_grid[0] + tol or t_cand[-1] < t_grid[-1] - tol:
        missing = []
        if t_cand[0] > t_grid[0] + tol:
            missing.append(f"{t_grid[0]:.3f}-{t_cand[0]:.3f} s")
        if t_cand[-1] < t_grid[-1] - tol:
            missing.append(f"{t_cand[-1]:.3f}-{t_grid[-1]:.3f} s")
        raise CoverageError(f"does not cover the video: missing {' and '.join(missing)} "
                            f"({t_cand.size} rows over {t_cand[0]:.3f}-{t_cand[-1]:.3f} s; "
                            f"the reference spans {t_grid[0]:.3f}-{t_grid[-1]:.3f} s)")
    inside = (t_grid > t_cand[0]) & (t_grid < t_cand[-1])
    k = np.searchsorted(t_cand, t_grid[inside])
    steps = t_cand[k] - t_cand[k - 1]
    wide = steps > MAX_STEP_FRAMES * period_s
    if np.any(wide):
        i = int(np.argmax(steps))
        kk = k[i]
        raise CoverageError(f"gap of {steps[i]:.3f} s (more than {MAX_STEP_FRAMES:g} frame periods) between "
                            f"t={t_cand[kk - 1]:.3f} s and t={t_cand[kk]:.3f} s")
    return np.interp(t_grid, t_cand, v_cand)


def closeup_window(t_grid: np.ndarray, ref: np.ndarray, duration_s: float = 1.0,
                   start_s: float | None = None) -> tuple[float, float]:
    """The close-up window ``(start_s, duration_s)``: by default the one centred on the highest reference value.

    The window is clipped to the grid's span.
    """
    t0, t1 = float(t_grid[0]), float(t_grid[-1])
    duration_s = min(float(duration_s), t1 - t0)
    if start_s is None:
        start_s = float(t_grid[int(np.argmax(ref))]) - duration_s / 2
    start_s = min(max(float(start_s), t0), t1 - duration_s)
    return start_s, duration_s


def window_mask(t_grid: np.ndarray, start_s: float, duration_s: float) -> np.ndarray:
    """Frames of the grid inside ``[start_s, start_s + duration_s]`` (with a 1e-9 s margin)."""
    return (t_grid >= start_s - 1e-9) & (t_grid <= start_s + duration_s + 1e-9)


def lag_scorer(t_cand: np.ndarray, v_cand: np.ndarray, t_grid: np.ndarray, ref: np.ndarray, max_lag_s: float,
               period_s: float | None = None):
    """A function ``lags_s -> E`` of the candidate read at ``t + lag``, for lags up to ``max_lag_s``.

    E is computed on the grid frames covered for every such lag (the same
    frames for all lags). ``lag > 0`` means the candidate is late:
    ``cand(t) ~ ref(t - lag)``, so it is compared as ``cand(t + lag)`` against ``ref(t)``.

    Raises
    ------
    CoverageError
        If fewer than three grid frames are covered for every lag.
    """
    keep = (t_grid - max_lag_s >= t_cand[0]) & (t_grid + max_lag_s <= t_cand[-1])
    if keep.sum() < 3:
        raise CoverageError("the candidate is too short for the lag diagnostic")
    tg, rg = t_grid[keep], ref[keep]
    w = trapezoid_weights(tg, period_s)
    den = float(np.dot(w, rg * rg))
    if not den > 0:
        raise CoverageError("the reference is zero on the frames of the lag diagnostic")
    w = w / den

    def e_of(lags_s) -> np.ndarray:
        lags_s = np.atleast_1d(np.asarray(lags_s, dtype=float))
        d = np.interp((tg[None, :] + lags_s[:, None]).ravel(), t_cand, v_cand).reshape(lags_s.size, tg.size) - rg
        return (d * d) @ w

    return e_of


def e_versus_lag(t_cand: np.ndarray, v_cand: np.ndarray, t_grid: np.ndarray, ref: np.ndarray,
                 lags_s: np.ndarray, max_lag_s: float, period_s: float | None = None) -> np.ndarray:
    """E for each lag of ``lags_s`` (:func:`lag_scorer`)."""
    return lag_scorer(t_cand, v_cand, t_grid, ref, max_lag_s, period_s)(lags_s)


def _vertex(x: np.ndarray, e: np.ndarray, i: int) -> float | None:
    """The vertex of the parabola through points ``i - 1, i, i + 1`` (equally spaced), or None."""
    if not 0 < i < x.size - 1:
        return None
    curvature = e[i - 1] - 2 * e[i] + e[i + 1]
    if not curvature > 0:
        return None
    return float(x[i] + 0.5 * (x[1] - x[0]) * (e[i - 1] - e[i + 1]) / curvature)


def best_lag(t_cand: np.ndarray, v_cand: np.ndarray, t_grid: np.ndarray, ref: np.ndarray,
             max_lag_s: float = 0.3, step_s: float = 0.001, period_s: float | None = None) -> tuple[float, float]:
    """The lag within ``+/- max_lag_s`` that minimises E, and that E.

    E is computed on the grid frames covered for every lag of the range, so
    that all lags are compared on the same frames (this E may differ slightly
    from the headline E, which uses every frame). Sign as in :func:`lag_scorer`;
    the search is :func:`minimise_over_lag`.

    Returns
    -------
    (lag_s, e_at_lag) : (float, float)
    """
    period_s = frame_period_s(t_grid) if period_s is None else period_s
    return minimise_over_lag(lag_scorer(t_cand, v_cand, t_grid, ref, max_lag_s, period_s),
                             max_lag_s, step_s, period_s)


def minimise_over_lag(e_at, max_lag_s: float, step_s: float, period_s: float) -> tuple[float, float]:
    """The lag within ``+/- max_lag_s`` that minimises ``e_at``, and its value.

    1. Lags half a frame period apart over the whole range; a parabola through
       the best three gives a first estimate.
    2. Lags ``step_s`` apart around it (7 of them); if their best is at an end,
       the fine lags span the whole bracket of the coarse best instead.
    3. The best of the fine lags and of the coarse best (E has kinks at whole
       frame shifts, where linear interpolation changes its neighbours: the
       coarse grid holds them), refined within one fine step on either side by
       Brent's bounded method (parabolic interpolation safeguarded by golden
       sections, to 1 us), which also copes with a kink.

    Parameters
    ----------
    e_at : callable
        ``e_at(lags_s)`` -> E at each lag of the 1-d array ``lags_s`` (``inf`` where undefined).
    max_lag_s, step_s, period_s : float
        Half-range, fine step and frame period, s.

    Returns
    -------
    (lag_s, e_at_lag) : (float, float)
    """
    def fine_around(centre, k):
        return np.unique(np.clip(centre + np.arange(-k, k + 1) * step_s, -max_lag_s, max_lag_s))

    coarse_step = max(step_s, period_s / 2)
    n = int(np.ceil(max_lag_s / coarse_step))
    coarse = np.clip(np.arange(-n, n + 1) * coarse_step, -max_lag_s, max_lag_s)
    ec = e_at(coarse)
    i = int(np.argmin(ec))
    guess = _vertex(coarse, ec, i)
    lags = fine_around(coarse[i] if guess is None else guess, 3)
    e = e_at(lags)
    j = int(np.argmin(e))
    if j in (0, lags.size - 1) and abs(lags[j]) < max_lag_s:
        lags = fine_around(coarse[i], int(np.ceil(coarse_step / step_s)))
        e = e_at(lags)
        j = int(np.argmin(e))
    lag, best = float(lags[j]), float(e[j])
    if ec[i] < best:  # E has kinks at whole frame shifts, which the coarse grid holds
        lag, best = float(coarse[i]), float(ec[i])
    lo, hi = max(lag - step_s, -max_lag_s), min(lag + step_s, max_lag_s)
    from scipy.optimize import minimize_scalar  # here: the command line imports this module to build its parser

    refined = minimize_scalar(lambda x: float(e_at(np.array([x]))[0]), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-6})
    if refined.fun < best:
        lag, best = float(refined.x), float(refined.fun)
    return lag, best


@dataclass(frozen=True)
class SeriesOptions:
    """How a time series (C1 IAS, C2 frequency track) is scored.

    Attributes
    ----------
    closeup_s : float
        Duration of the close-up window, s.
    closeup_start_s : float or None
        Start of the close-up window; None: centred on the highest reference value.
    max_lag_s : float
        Half-range of the lag diagnostic, s (0 disables it).
    lag_step_s : float
        Step of the lag grid before the parabolic refinement, s.
    """

    closeup_s: float = 1.0
    closeup_start_s: float | None = None
    max_lag_s: float = 0.3
    lag_step_s: float = 0.001


def series_metrics(t_cand: np.ndarray, v_cand: np.ndarray, t_grid: np.ndarray, ref: np.ndarray,
                   options: SeriesOptions = SeriesOptions(), window: tuple[float, float] | None = None) -> dict:
    """Every metric of a time series against a reference on its frame grid.

    Parameters
    ----------
    t_cand, v_cand : ndarray
        The candidate as scored (strictly increasing times; for C1 already its magnitude).
    t_grid, ref : ndarray
        The reference's frame times and values.
    options : SeriesOptions
    window : (start_s, duration_s), optional
        The close-up window; by default :func:`closeup_window` of this reference.

    Returns
    -------
    dict
        ``e``, ``rms``, ``e_closeup``, ``closeup_start_s``, ``closeup_s``,
        ``lag_s`` and ``e_at_lag`` (None when disabled or too short),
        ``values``: the candidate on the grid (an array, for figures), and
        ``terms``: the per-frame terms of ``e``, ``rms`` and ``e_closeup``
        (:func:`series_terms`, for their bootstrap intervals).

    Raises
    ------
    CoverageError
        See :func:`resample_to_grid`.
    """
    period = frame_period_s(t_grid)
    on_grid = resample_to_grid(t_cand, v_cand, t_grid, period)
    w = trapezoid_weights(t_grid, period)
    if window is None:
        window = closeup_window(t_grid, ref, options.closeup_s, options.closeup_start_s)
    m = window_mask(t_grid, *window)
    out = {
        "e": e_score(ref, on_grid, w),
        "rms": rms_error(ref, on_grid, w),
        # None when the window holds too few frames, or a reference that is zero all along it
        "e_closeup": e_score(ref[m], on_grid[m], trapezoid_weights(t_grid[m], period))
        if m.sum() >= 2 and np.any(ref[m]) else None,
        "closeup_start_s": window[0],
        "closeup_s": window[1],
        "lag_s": None,
        "e_at_lag": None,
    }
    if options.max_lag_s > 0:
        try:
            out["lag_s"], out["e_at_lag"] = best_lag(t_cand, v_cand, t_grid, ref, options.max_lag_s,
                                                     options.lag_step_s, period)
        except CoverageError:
            pass
    out["values"] = on_grid
    w_closeup = None
    if out["e_closeup"] is not None:
        w_closeup = np.zeros_like(w)
        w_closeup[m] = trapezoid_weights(t_grid[m], period)
    out["terms"] = series_terms(ref, on_grid, w, w_closeup, period)
    return out


@dataclass(frozen=True)
class RatioTerms:
    """A metric written as a ratio of sums over the frames of a grid: ``sum(num) / sum(den)``, or its root.

    What a bootstrap over frames resamples (:mod:`harness.bootstrap`): a
    resample's metric is ``sum(c * num) / sum(c * den)`` for the counts ``c``.

    Attributes
    ----------
    num, den : ndarray, shape (n,)
        Per-frame terms.
    root : bool
        The metric is ``sqrt`` of the ratio (an RMS).
    mask : ndarray of bool, shape (n,), or None
        The frames the metric is taken over (a window), None for all.
    period_s : float
        The grid's frame period, s.
    """

    num: np.ndarray
    den: np.ndarray
    root: bool = False
    mask: np.ndarray | None = None
    period_s: float = 0.0


def series_terms(ref: np.ndarray, on_grid: np.ndarray, w: np.ndarray,
                 w_closeup: np.ndarray | None, period_s: float) -> dict[str, RatioTerms]:
    """The per-frame terms of :func:`series_metrics`' ``e``, ``rms`` and ``e_closeup`` (no ``e_closeup`` without
    ``w_closeup``).

    ``E = sum(w d^2) / sum(w ref^2)`` and ``RMS = sqrt(sum(w d^2) / sum(w))``
    with ``d = cand - ref`` and the trapezoid weights ``w``; the close-up's
    with the window's own weights ``w_closeup`` (0 outside it).
    """
    d2 = (on_grid - ref) ** 2
    num = w * d2  # one array for both: a bootstrap computes its resampled sums once
    out = {"e": RatioTerms(num, w * ref * ref, period_s=period_s),
           "rms": RatioTerms(num, w, root=True, period_s=period_s)}
    if w_closeup is not None:
        out["e_closeup"] = RatioTerms(w_closeup * d2, w_closeup * ref * ref, mask=w_closeup > 0, period_s=period_s)
    return out


def relative_error(cand: float, ref: float) -> float:
    """``(cand - ref) / ref`` (signed fraction)."""
    return (float(cand) - float(ref)) / float(ref)


def mode_metrics(cand_modes: dict[str, float], ref_modes: dict[str, float]) -> dict:
    """C2 mode errors: per mode ``<mode>_err_hz`` and ``<mode>_rel_err`` (signed), and ``mean_rel_mode_err``.

    ``mean_rel_mode_err`` is the mean of the absolute relative errors over the
    modes both sides give (the C2 leaderboard's sort key); None if none.
    """
    out: dict[str, float | None] = {}
    rel = []
    for mode in sorted(ref_modes):
        if mode in cand_modes:
            out[f"{mode}_err_hz"] = float(cand_modes[mode]) - float(ref_modes[mode])
            out[f"{mode}_rel_err"] = relative_error(cand_modes[mode], ref_modes[mode])
            rel.append(abs(out[f"{mode}_rel_err"]))
    out["mean_rel_mode_err"] = float(np.mean(rel)) if rel else None
    return out


def coverage(err: np.ndarray, sigma: np.ndarray, k: float = 2.0) -> float:
    """The share of frames whose error lies within ``k`` of its stated 1-sigma uncertainty: ``mean(|err| <= k sigma)``.

    The calibration of a self-reported uncertainty: an honest Gaussian one covers
    95.4 % of the frames at ``k = 2`` (docs/scoring.md, "Calibration").

    Parameters
    ----------
    err, sigma : ndarray, shape (n,)
        Per-frame error (candidate minus basis) and the candidate's 1-sigma uncertainty, same unit.
    k : float
        Width of the band in sigmas.
    """
    err, sigma = np.asarray(err, dtype=float), np.asarray(sigma, dtype=float)
    if err.size == 0:
        raise ValueError("no frames to judge a coverage on")
    return float(np.mean(np.abs(err) <= k * sigma))


def z_score(cand: float, ref: float, sigma: float) -> float:
    """``(cand - ref) / sigma``: an estimate's error in units of its own stated 1-sigma uncertainty (signed)."""
    return (float(cand) - float(ref)) / float(sigma)


def c1_estimate_metrics(claims: dict, truth: dict) -> dict[str, float | bool | None]:
    """Scores of a team's C1 side estimates (``C1.json``) against the truth's parameters.

    Parameters
    ----------
    claims : dict
        What the team says, any subset of ``f_sh_hz`` (float, Hz), ``scan_direction``
        (``"rtl"`` or ``"ltr"``, :data:`harness.conventions.SCAN_DIRECTIONS`),
        ``n_blades``, ``n_holes`` (int).
    truth : dict
        The same keys, from the truth (``truth/C1_params.json``).

    Returns
    -------
    dict
        ``f_sh_rel_err``: ``(f_sh_cand - f_sh) / f_sh`` (signed fraction);
        ``direction_ok``, ``n_blades_ok``, ``n_holes_ok``: whether the claim is
        right (bool). Each is None when either side does not give it.
    """
    def both(key):
        return claims.get(key) is not None and truth.get(key) is not None

    return {"f_sh_rel_err": relative_error(claims["f_sh_hz"], truth["f_sh_hz"]) if both("f_sh_hz") else None,
            "direction_ok": claims["scan_direction"] == truth["scan_direction"] if both("scan_direction") else None,
            "n_blades_ok": int(claims["n_blades"]) == int(truth["n_blades"]) if both("n_blades") else None,
            "n_holes_ok": int(claims["n_holes"]) == int(truth["n_holes"]) if both("n_holes") else None}


def centre_rms_px(t_cand: np.ndarray, xy_cand: np.ndarray, t_grid: np.ndarray, xy_ref: np.ndarray) -> float:
    """Time-weighted RMS distance between a rotation-centre track and the true one, px.

    The candidate's ``x`` and ``y`` are brought to the grid frames by
    :func:`resample_to_grid` (the C1 rules: it must cover the grid's span to
    one frame, without gaps), then

        RMS = sqrt( sum(w * |c_cand - c_ref|^2) / sum(w) )

    with the trapezoid weights ``w`` of the grid (:func:`trapezoid_weights`).

    Parameters
    ----------
    t_cand : ndarray, shape (m,)
        Candidate times, strictly increasing, s.
    xy_cand : ndarray, shape (m, 2)
        Candidate centre ``(x, y)`` per time, px (image coordinates).
    t_grid : ndarray, shape (n,)
        The truth's frame times, s.
    xy_ref : ndarray, shape (n, 2)
        The true centre per frame, px.

    Raises
    ------
    CoverageError
        The candidate does not cover the grid.
    """
    period = frame_period_s(t_grid)
    cand = np.column_stack([resample_to_grid(t_cand, xy_cand[:, k], t_grid, period) for k in range(2)])
    d2 = np.sum((cand - np.asarray(xy_ref, dtype=float)) ** 2, axis=1)
    w = trapezoid_weights(t_grid, period)
    return float(np.sqrt(np.dot(w, d2) / np.sum(w)))
