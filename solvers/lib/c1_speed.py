"""From per-frame measurements to speeds: scan direction, f_sh, wagon-wheel unfolding, IAS (Sec. 3.3-3.4).

Everything here works on a :class:`solvers.lib.c1_track.Track` and its
:class:`solvers.lib.c1_track.Geometry`, after the video has been read once.

Time of a column: ``t = t_j + i(x) / f_sh`` (``harness.conventions``).
Per-frame lattice fits are made in *column* units (``theta_e = Theta +
slope * (x_e - x_ref)``), so they depend neither on the scan direction nor
on ``f_sh``: the direction only gives the sign ``s`` (+1 ltr, -1 rtl) in
``Omega = s * slope * f_sh``, and ``f_sh`` only the scale.
"""

from __future__ import annotations

import math

import numpy as np

from harness.conventions import scan_index_of
from harness.errors import HarnessError

from solvers.lib.c1_core import LatticeFits, LatticeTracker, circular_mean, running_nanmedian, unwrap_lattice
from solvers.lib.c1_track import Geometry, Track
from solvers.lib.interp import pchip

#: Largest step of the singular feature between frames (rev): half a turn plus the rolling shutter's share.
MARK_MAX_STEP_REV = 0.6
#: Frames of the start-up (first moving frames) that vote for the scan direction.
START_UP_FRAMES = 40


def scan_sign(direction: str) -> int:
    """+1 for ``ltr`` (scan index = column), -1 for ``rtl``."""
    return 1 if direction == "ltr" else -1


def scan_index(x, width: int, direction: str):
    """Scan index ``i`` of (sub-pixel) column ``x``, as floats (:func:`harness.conventions.scan_index_of`).

    The map is its own inverse: it also gives the column of a scan index.
    """
    return scan_index_of(np.asarray(x, float), width, direction)


#: Column ``x`` of (sub-pixel) scan index ``i``: the same map, which is its own inverse.
column_of_index = scan_index


def frame_groups(track: Track, rings: list[int] | None = None) -> list[np.ndarray]:
    """Indices of the edges of each frame (optionally of some rings only)."""
    n = track.t_s.size
    sel = np.ones(track.edge_frame.size, bool) if rings is None else np.isin(track.edge_ring, rings)
    idx = np.flatnonzero(sel)
    bounds = np.searchsorted(track.edge_frame[idx], np.arange(n + 1))
    return [idx[bounds[j]:bounds[j + 1]] for j in range(n)]


def lattice_fits(track: Track, geo: Geometry, rings: list[int] | None = None, *,
                 quadratic: bool = False) -> LatticeFits:
    """Least-squares fit of every frame's blade edges (Sec. 3.4), slope prior from the previous frame.

    ``quadratic`` adds a curvature (speed change within the frame) once the labels are known.
    The same fits are made while streaming when :func:`solvers.lib.c1_track.track_video` is asked to.
    """
    fitter = LatticeTracker(geo.n_blades, geo.cx, quadratic)
    for g in frame_groups(track, rings):
        fitter.add(track.edge_theta[g], track.edge_x[g])
    return fitter.result()


def _steps(n: int, t_s: np.ndarray | None) -> list[float]:
    """Time steps between consecutive frames (s), all 1.0 without ``t_s`` (increments per frame)."""
    return [1.0] * max(n - 1, 0) if t_s is None else np.diff(np.asarray(t_s, float)).tolist()


def unwrap_recursive(wrapped: np.ndarray, period: float = 1.0, valid: np.ndarray | None = None,
                     max_step: float | None = None, t_s: np.ndarray | None = None) -> np.ndarray:
    """Unwrap angles known modulo ``period`` assuming a slowly changing speed (Sec. 3.3.1, recursion).

    ``max_step`` bounds the increment (a singular feature below ``f_fr / 2`` moves less than
    half a turn per frame, a little more with the rolling shutter): a wrong branch taken on a
    bad frame cannot persist. ``t_s`` (the frame times): the previous step's *speed* times the
    frame's own time step predicts it (a phone's timestamps wander around ``j / f_fr``: the
    increments then differ by the speed times the wander); without it, the previous increment.
    """
    w = np.asarray(wrapped, float).tolist()  # Python floats: the same IEEE arithmetic, no numpy scalars
    ok = [True] * len(w) if valid is None else np.asarray(valid, bool).tolist()
    out = [0.0] * len(w)
    if not w:
        return np.empty(0)
    dt = _steps(len(w), t_s)
    out[0] = prev = w[0]
    speed = 0.0
    p = float(period)
    for j in range(1, len(w)):
        inc = speed * dt[j - 1]
        if not ok[j]:
            prev = out[j] = prev + inc
            continue
        x = w[j] - prev - inc
        step = inc + (x - p * math.floor(x / p + 0.5))
        if max_step is not None and abs(step) > max_step:
            step -= p if step > 0 else -p
        prev = out[j] = prev + step
        speed = step / dt[j - 1]
    return np.array(out)


def unwrap_seeded(wrapped: np.ndarray, period: float, seed_inc: np.ndarray, valid: np.ndarray | None = None,
                  t_s: np.ndarray | None = None) -> np.ndarray:
    """The recursion of :func:`unwrap_recursive`, predicting with ``seed_inc`` where it is finite.

    ``seed_inc`` (n - 1): increments known from a singular feature (which never aliases), NaN
    elsewhere; without a still start, they keep the recursion off the wagon wheel's branch.
    ``t_s``: the frame times; elsewhere the previous step's speed times the frame's own time
    step is the prediction (as :func:`unwrap_recursive`).
    """
    seed_inc = start_up_seeds(seed_inc)
    w = np.asarray(wrapped, float).tolist()
    seeds = np.asarray(seed_inc, float).tolist()
    ok = [True] * len(w) if valid is None else np.asarray(valid, bool).tolist()
    if not w:
        return np.empty(0)
    dt = _steps(len(w), t_s)
    out = [0.0] * len(w)
    out[0] = w[0]
    speed = 0.0
    p = float(period)
    for j in range(1, len(w)):
        sj = seeds[j - 1]
        pred = sj if math.isfinite(sj) else speed * dt[j - 1]
        if not ok[j]:
            out[j] = out[j - 1] + pred
        else:
            x = w[j] - out[j - 1] - pred
            out[j] = out[j - 1] + pred + (x - p * math.floor(x / p + 0.5))
        speed = (out[j] - out[j - 1]) / dt[j - 1]
    return np.array(out)


def start_up_seeds(seed_inc: np.ndarray, n_moving: int = 15, still_rev: float = 0.01) -> np.ndarray:
    """Keep the seeds of the start-up only: up to the ``n_moving``-th one that moves.

    Enough to set the recursion on the right branch (with or without a still start); later
    the recursion is surer than a small feature (autofocus blur, noise).
    """
    out = np.full_like(seed_inc, np.nan, dtype=float)
    moving = np.flatnonzero(np.isfinite(seed_inc) & (np.abs(seed_inc) > still_rev))
    last = moving[n_moving - 1] if moving.size >= n_moving else (moving[-1] if moving.size else -1)
    out[:last + 1] = seed_inc[:last + 1]
    return out


def mark_increments(track: Track, geo: Geometry, direction: str, quality: float = 0.5) -> np.ndarray:
    """Rotation of the singular feature between consecutive frames at column ``x_ref`` (rev; NaN if unsure).

    Each is the median of 5 consecutive speeds (3 known at least; increment over the time step)
    times the step's own time (the frame times wander on a phone).

    Rolling shutter corrected with the rule-of-thumb ``f_sh = f_fr N_C`` (a small correction: the
    feature lies near the centre).
    """
    good = track.mark_quality > quality
    if not good.any():
        return np.full(track.t_s.size - 1, np.nan)
    ang = mark_angle_at_ref(track, geo, geo.fps_hz * geo.width, direction)
    dt = np.diff(track.t_s)
    speed = np.diff(ang) / dt
    speed[~(good[1:] & good[:-1])] = np.nan
    # centred running median of 5: the speed is smooth, the feature's angle is noisy (few pixels)
    return running_nanmedian(speed, 5, min_count=3) * dt


def mark_speed_rough(track: Track) -> np.ndarray:
    """Signed speed of the singular feature from frame to frame, rolling shutter ignored (rev/s, per frame)."""
    if not np.isfinite(track.mark_shift).any() or track.t_s.size < 2:
        return np.full(track.t_s.size, np.nan)
    ang = unwrap_recursive(track.mark_shift, 1.0, track.mark_quality > 0.3, MARK_MAX_STEP_REV, track.t_s)
    return np.gradient(ang, track.t_s)


def estimate_direction(track: Track, fits: LatticeFits) -> tuple[str, dict]:
    """Scan direction from the start-up (Sec. 3.3.2).

    The singular feature, which never aliases (speed below ``f_fr / 2``), gives the true
    sign of the rotation; the single-frame slope (blades wider when moving with the scan)
    gives ``sign(Omega) * s``. The vote takes the first frames where both clearly move
    (the start-up of a SURVISHNO video; any moderate speed does).
    """
    w = mark_speed_rough(track)
    f_fr = 1.0 / np.median(np.diff(track.t_s))
    # moving: a skew of more than 2 % of a turn across the frame's width (about 0.6 rev/s at 30 fps)
    moving = ((np.abs(fits.slope) * track_width(track) > 0.02) & np.isfinite(w) & (np.abs(w) > 0.02 * f_fr)
              & (np.abs(w) < 0.25 * f_fr) & (track.mark_quality > 0.5))
    moving[np.flatnonzero(moving)[START_UP_FRAMES:]] = False  # the start-up only: the mark is surest there
    if moving.sum() < 3:
        raise HarnessError("the rotor never moves clearly: cannot tell the rolling shutter's direction",
                           hint="C1 needs a video of the fan running")
    agree = np.sign(w[moving]) * np.sign(fits.slope[moving])
    # ltr: Omega = +slope * f_sh, so the signs agree.
    vote = float(np.mean(agree))
    first = int(np.flatnonzero(moving)[0])
    return ("ltr" if vote > 0 else "rtl"), {"direction_vote": round(vote, 3), "first_moving_frame": first,
                                           "n_direction_frames": int(moving.sum())}


def track_width(track: Track) -> float:
    """Span of the edge columns (px): the rotor's width in the image."""
    return float(np.ptp(track.edge_x)) if track.edge_x.size else 1.0


def column_time_s(track: Track, geo: Geometry, x, f_sh_hz: float, direction: str):
    """Exposure time of column ``x`` in each frame: ``t_j + i(x) / f_sh`` (broadcast)."""
    return track.t_s + scan_index(x, geo.width, direction) / f_sh_hz


def mark_angle_at_ref(track: Track, geo: Geometry, f_sh_hz: float, direction: str) -> np.ndarray:
    """Unwrapped angle of the singular feature at the time of column ``x_ref`` in each frame (rev).

    Rolling shutter corrected: the feature is seen at column ``mark_x``, moved to ``x_ref`` by
    the rough speed times the time between the two columns (eq. 1).
    """
    w = mark_speed_rough(track)
    dt = (scan_index(geo.cx, geo.width, direction) - scan_index(track.mark_x, geo.width, direction)) / f_sh_hz
    corrected = np.mod(track.mark_shift + np.nan_to_num(w) * dt, 1.0)
    return unwrap_recursive(corrected, 1.0, track.mark_quality > 0.3, MARK_MAX_STEP_REV, track.t_s)


def single_frame_speed_hz(fits: LatticeFits, direction: str, f_sh_hz: float) -> np.ndarray:
    """Signed single-frame speed of each frame (Sec. 3.4): ``s * slope * f_sh``."""
    return scan_sign(direction) * fits.slope * f_sh_hz


def unwrap_blades(track: Track, geo: Geometry, fits: LatticeFits, direction: str, f_sh_hz: float,
                  prior: str = "single_frame") -> np.ndarray:
    """Continuous lattice angle at column ``x_ref`` (wagon wheel unfolded, Sec. 3.3.1).

    ``prior`` gives the expected increments between frames: ``"single_frame"`` the frames'
    own rolling-shutter speeds (trapezoid between consecutive frames), ``"mark"`` the singular
    feature's rolling-shutter-corrected track.
    """
    period = 1.0 / geo.n_blades
    if prior == "mark" and np.isfinite(track.mark_shift).any():
        return unwrap_lattice(fits.theta, period, np.diff(mark_angle_at_ref(track, geo, f_sh_hz, direction)))
    w = single_frame_speed_hz(fits, direction, f_sh_hz)
    t_ref = column_time_s(track, geo, geo.cx, f_sh_hz, direction)
    return unwrap_lattice(fits.theta, period, 0.5 * (w[1:] + w[:-1]) * np.diff(t_ref))


#: A frame's frame-to-frame and single-frame speeds part by more than this, in blades per frame, where the
#: unfolding is near slipping (a slip is one blade; on videos that hold they part by a few thousandths).
SPEEDS_APART_BLADES = 0.25


def estimate_f_sh(track: Track, geo: Geometry, fits: LatticeFits, direction: str) -> tuple[float, dict]:
    """Column rate by matching the single-frame slopes to the frame-to-frame speed (end of Sec. 3.4).

    The frame-to-frame speed of the lattice angle at a fixed column (its increment over the
    time between the two frames' timestamps, the same for every column whatever ``f_sh``) is
    regressed on ``s * slope``: the gain is ``f_sh``. The first unfolding is the recursion (no
    ``f_sh`` needed; the previous speed times the frame's own time step predicts each step),
    seeded by the singular feature where it is tracked (for a video without a still start), the
    next two use the single-frame speed with the current ``f_sh`` over the real time steps;
    outlier frames are dropped at 5 MAD. Nothing assumes frames ``1/f_fr`` apart. The info holds,
    when f_sh is estimated, the gain's standard error (``f_sh_standard_error_hz``,
    :func:`gain_standard_error`), on which ``solvers.lib.c1_sigma`` builds f_sh's uncertainty, and
    always the share of the moving frames whose two speeds differ by more than
    :data:`SPEEDS_APART_BLADES` of a blade per frame (``speeds_apart_share``): none when the blades
    are unfolded right, many when the unfolding slips (``solvers.lib.c1_sigma.UNFOLDING_SLIP_SHARE``).
    """
    f_sh0 = geo.fps_hz * geo.width
    g = f_sh0
    u = scan_sign(direction) * fits.slope
    ok = moving = np.zeros(u.size, bool)
    for it in range(3):
        # First pass: the recursion of Sec. 3.3.1, which needs no f_sh; then the single-frame prior.
        ang = (unwrap_seeded(fits.theta, 1.0 / geo.n_blades, mark_increments(track, geo, direction), fits.n_used > 0,
                             track.t_s)
               if it == 0 else unwrap_blades(track, geo, fits, direction, g))
        w_mid = mid_frame_speed_hz(ang, track.t_s)
        ok = moving = moving_frames(w_mid, fits.n_used, geo.n_blades)
        if ok.sum() < 5:
            return f_sh0, {"f_sh_estimated": False, "f_sh_note": "too few moving frames: f_sh = f_fr * N_C"}
        for _ in range(3):
            g = float(np.sum(w_mid[ok] * u[ok]) / np.sum(u[ok] ** 2))
            res = w_mid - g * u
            mad = np.median(np.abs(res[ok])) + 1e-12
            ok = ok & (np.abs(res) < 5 * mad)
    f_sh, info = checked_f_sh(g, f_sh0, int(ok.sum()))
    # the moving frames whose two speeds part by a good share of a blade per frame: the unfolding's slips
    apart = np.abs(w_mid - g * u)[moving] * geo.n_blades / geo.fps_hz > SPEEDS_APART_BLADES
    info["speeds_apart_share"] = round(float(np.mean(apart)), 4)
    if info["f_sh_estimated"]:
        info["f_sh_standard_error_hz"] = round(gain_standard_error(w_mid, u, ok, g), 4)
    return f_sh, info


def gain_standard_error(w_mid_hz: np.ndarray, slope: np.ndarray, used: np.ndarray, gain: float) -> float:
    """Standard error of the f_sh regression's gain ``w_mid = gain * slope`` over the ``used`` frames (Hz).

    ``s_res / sqrt(sum slope^2)`` times ``sqrt(2)`` (each mid-frame speed is the mean of two frame-to-frame
    speeds, so neighbours share half their noise), ``s_res`` the residual's robust scale (1.4826 MAD).
    inf with fewer than 3 frames.
    """
    if used.sum() < 3:
        return float("inf")
    res = w_mid_hz[used] - gain * slope[used]
    s_res = 1.4826 * float(np.median(np.abs(res)))
    return float(np.sqrt(2.0) * s_res / np.sqrt(float(np.sum(slope[used] ** 2))))


def mid_frame_speed_hz(angle_rev: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """The speed at each frame of the parabola through its angle and its two neighbours' (rev/s).

    The mean of the two frame-to-frame speeds when the frames are evenly spaced; NaN at the first and
    last frames, which have one neighbour.
    """
    dt = np.diff(t_s)
    w_f2f = np.diff(angle_rev) / dt
    w_mid = np.full(angle_rev.size, np.nan)
    w_mid[1:-1] = (w_f2f[1:] * dt[:-1] + w_f2f[:-1] * dt[1:]) / (dt[1:] + dt[:-1])
    return w_mid


def moving_frames(w_mid_hz: np.ndarray, n_used: np.ndarray, n_blades: int) -> np.ndarray:
    """The frames the f_sh regression uses: a finite speed, every blade fitted, and the rotor turning at
    over a quarter of its top speed (a slow frame's slope is mostly noise)."""
    ok = np.isfinite(w_mid_hz) & (n_used >= n_blades)
    return ok & (np.abs(w_mid_hz) > 0.25 * np.nanmax(np.abs(np.where(ok, w_mid_hz, 0))))


#: Readout time over frame period that a rolling-shutter camera can have: the readout cannot last
#: longer than the frame period (a little slack for the estimate's noise); phones read out in
#: 60-95 % of it (the paper's phone: 92.3 %). Beyond the paper: it does not check its f_sh.
READOUT_FRACTION_RANGE = (0.25, 1.05)


def checked_f_sh(f_sh_hz: float, f_sh_full_hz: float, frames_used: int) -> tuple[float, dict]:
    """The estimated column rate if it is physical, else ``f_fr * N_C`` with a note saying why.

    Parameters
    ----------
    f_sh_hz : float
        The estimate (Hz); negative when the fitted slopes contradict the scan direction.
    f_sh_full_hz : float
        ``f_fr * N_C``: the column rate of a readout lasting the whole frame period.
    frames_used : int
        Frames the estimate rests on, reported.

    Returns
    -------
    f_sh_hz : float
    info : dict
        ``f_sh_estimated`` (False when the fallback is used), the readout fraction
        ``f_fr * N_C / f_sh`` of the estimate, ``f_sh_frames_used`` and, on fallback, ``f_sh_note``.
    """
    lo, hi = READOUT_FRACTION_RANGE
    fraction = f_sh_full_hz / f_sh_hz if f_sh_hz else float("inf")
    info = {"f_sh_ratio_fr_nc_over_fsh": round(fraction, 5), "f_sh_frames_used": frames_used}
    if np.isfinite(fraction) and lo <= fraction <= hi:
        return f_sh_hz, {"f_sh_estimated": True, **info}
    why = ("negative: the single-frame slopes run against the scan direction found" if f_sh_hz < 0 else
           f"a readout of {fraction:.2f} frame periods, outside [{lo}, {hi}]")
    return f_sh_full_hz, {"f_sh_estimated": False, **info,
                          "f_sh_note": f"estimate {f_sh_hz:.0f} Hz is not physical ({why}): f_sh = f_fr * N_C"}


def ias_from_angles(m_end: np.ndarray, m_start0: float, f_fr_hz: float,
                    t_s: np.ndarray | None = None) -> np.ndarray:
    """Mean speed over each frame period from the angles at its end ``m_end[j] = theta(t_j + T/2)``.

    Parameters
    ----------
    m_end : ndarray, shape (n,)
        ``theta(t_j + T/2)``, rev.
    m_start0 : float
        ``theta(t_0 - T/2)``, rev.
    f_fr_hz : float
        Nominal frame rate, ``T = 1 / f_fr_hz``.
    t_s : ndarray, optional
        The frame times. With frames exactly ``T`` apart (None, or regular
        times), frame ``j``'s window starts where frame ``j-1``'s ends. Beyond
        the paper, for a phone's wandering timestamps: ``theta(t_j - T/2)`` is
        read on the angle law through the points ``(t_k + T/2, m_end[k])``
        (monotone cubic, PCHIP), so that each IAS is the mean speed over its
        own window ``[t_j - T/2, t_j + T/2]``, the scored one.

    Returns
    -------
    ndarray, shape (n,)
        Signed IAS, rev/s.
    """
    T = 1.0 / f_fr_hz
    if t_s is None or len(t_s) < 3 or np.allclose(np.diff(t_s), T, rtol=0, atol=1e-7):
        return np.diff(np.concatenate([[m_start0], m_end])) * f_fr_hz
    t = np.asarray(t_s, dtype=float)
    knots_t = np.concatenate([[t[0] - T / 2], t + T / 2])
    knots_theta = np.concatenate([[m_start0], m_end])
    theta_start = pchip(knots_t, knots_theta)(t - T / 2)
    return (m_end - theta_start) * f_fr_hz


def smooth_zero_phase(y: np.ndarray, half_width: int) -> np.ndarray:
    """Centred (zero-phase) triangular moving average, shrinking at the ends."""
    if half_width <= 0:
        return y.copy()
    k = np.concatenate([np.arange(1, half_width + 2), np.arange(half_width, 0, -1)]).astype(float)
    num = np.convolve(y, k, mode="same")
    den = np.convolve(np.ones_like(y), k, mode="same")
    return num / den


def circ_mean_per_frame(values: np.ndarray, groups: list[np.ndarray], period: float) -> np.ndarray:
    """Circular mean (modulo ``period``) of each frame's values."""
    out = np.zeros(len(groups))
    for j, g in enumerate(groups):
        out[j] = circular_mean(values[g], period) if g.size else (out[j - 1] if j else 0.0)
    return out
