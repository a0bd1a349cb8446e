"""C1 baseline: frame-to-frame tracking of a singular feature that no wagon wheel affects (Sec. 3.2.3, 3.3.1).

Centring (Sec. 3.2.3): the largest inscribed white circle on the still
start, then re-found in every frame (circle fit of the hub rim, which the
rolling shutter does not move). Polar sampling around that centre: rings
inside the white disc, circles on the rotor's plane, with the mean, the first
harmonic and every multiple of the blade and hole counts removed; what is
left is the singular feature (the screw mark ``M_1`` or the stain ``M_2`` of
Fig. 4), found on the still start and tracked in every frame by circular
cross-correlation (:mod:`solvers.lib.c1_track`).

The feature is small and close to the pole, but it is seen once a turn, not
once a blade: since the fan turns slower than ``f_fr / 2``, "the angle
actually swept by one of these points between two consecutive frames
corresponds to the measured angle on the video" (Sec. 3.3.1). Each frame
gives one sample of the angle law: the feature's angle at its own
acquisition time ``t = t_j + i / f_sh`` (``docs/conventions.md``; ``i`` the
scan index of the feature's column, ``f_sh`` and the scan direction
estimated as for the other baselines, Sec. 3.3.2 and 3.4), unwrapped modulo
one turn. The IAS of frame ``j`` is the mean speed over the scored window,
``(theta(t_j + T/2) - theta(t_j - T/2)) / T``, read on a cubic smoothing
spline through the samples (zero phase; its smoothing chosen by generalised
cross-validation, nothing preset).

Beyond the paper: frames whose feature is lost (autofocus blur, noise) are
found as outliers of the local motion of their neighbours and left out (a
run of them is bridged by the spline); the others are put on the branch of
that local motion, so a lost frame cannot make the count of turns slip.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from harness.errors import HarnessError
from solvers.lib.c1_core import running_nanmedian, smoothing_spline_trace, smoothing_spline_values, wrap_half
from solvers.lib.c1_speed import scan_index, unwrap_blades
from solvers.lib.c1_pipeline import Analysis, analyse, main, write_outputs
from solvers.lib.c1_sigma import angle_law_sigma_hz, confidence
from solvers.lib.c1_track import Geometry, Track
from solvers.lib.interp import natural_cubic_spline

NAME = "c1_frame_to_frame"
METHOD = ("singular feature (screw mark / stain) tracked in every frame around the per-frame centre, its angle at "
          "its own rolling-shutter time unwrapped modulo one turn, IAS from the angle law over each scored window")
PAPER_SECTION = "3.2.3 + 3.3.1 (M1/M2)"

#: Lowest normalised correlation of the feature with the still frames for a frame to be used at all.
MIN_QUALITY = 0.5
#: Speed samples (frame steps) in the centred running median that gives the local speed.
SPEED_WINDOW = 7
#: A step below this (rev per frame) is the still start: its noise is not the moving feature's.
STILL_REV = 0.01
#: Outlier threshold on the residual from the neighbours' motion, in robust standard deviations.
OUTLIER_SIGMAS = 5.0
#: ... but never below this (rev): the speed's own ripple is no outlier when the feature is precise.
OUTLIER_FLOOR_REV = 0.02
#: Weight of the trace in GCV's denominator: 1 is Craven and Wahba's GCV, 1.4 the modified GCV
#: of Kim and Gu (2004), which does not undersmooth when the minimum of GCV is flat.
GCV_GAMMA = 1.4
#: Cross-check with the blade lattice: a kept frame further than this (rev, at least) from the
#: lattice's motion, once the whole turns are set, is dropped.
LATTICE_FLOOR_REV = 0.05
#: ... or than this many robust deviations of the feature-minus-lattice angle.
LATTICE_SIGMAS = 6.0


def unwrap_period_rev(geo: Geometry) -> float:
    """Period (rev) modulo which the singular feature's angle is known: one turn (it has no clones)."""
    return 1.0


def feature_time_s(track: Track, geo: Geometry, direction: str, f_sh_hz: float) -> np.ndarray:
    """Acquisition time of the feature in each frame: ``t_j + i / f_sh``, ``i`` the scan index of its column."""
    return track.t_s + scan_index(track.mark_x, geo.width, direction) / f_sh_hz


def unwrap_feature(t_s: np.ndarray, wrapped: np.ndarray, ok: np.ndarray,
                   period: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Continuous angle of the feature (rev) at its times ``t_s``, and the frames kept.

    1. The angle swept between consecutive frames is the measured one, modulo ``period``
       (one turn: the feature turns by less than half a turn between frames, Sec. 3.3.1);
       divided by the time between the two acquisitions, a speed sample.
    2. The local speed is the centred running median of those samples (:data:`SPEED_WINDOW`);
       samples whose step is further from it than the tolerance (:data:`OUTLIER_SIGMAS` robust
       deviations of the moving frames, at least :data:`OUTLIER_FLOOR_REV`, at most a quarter
       period) or that are not in a run of 3 good ones are dropped, and the local speed is
       interpolated over them.
    3. Each frame next to a good sample is put on the branch nearest the last kept frame's
       angle moved by the local speed (so that a frame lost to blur, or a run of them, cannot
       make the count of turns slip), and dropped if further than the tolerance from it; after
       :data:`SPEED_WINDOW` such frames in a row the prediction is taken to be off and the
       next one is kept.

    Parameters
    ----------
    t_s : (n,) array
        Acquisition times of the feature (s), increasing.
    wrapped : (n,) array
        Its angles (rev), known modulo ``period``.
    ok : (n,) bool array
        Frames whose feature was found.
    period : float
        The period of the angle (rev).

    Returns
    -------
    theta_rev : (n,) array
        Unwrapped angles, NaN where not kept.
    kept : (n,) bool array
    """
    n = t_s.size
    theta = np.full(n, np.nan)
    kept = np.zeros(n, bool)
    ok = ok & np.isfinite(wrapped)
    pair = ok[1:] & ok[:-1]
    if pair.sum() < 3:
        return theta, kept
    dt = np.diff(t_s)
    v = np.where(pair, wrap_half(np.diff(np.where(ok, wrapped, 0.0)), period) / dt, np.nan)
    v_loc = running_nanmedian(v, SPEED_WINDOW)
    dev = v - v_loc
    # the noise of the moving frames (the still start's is far smaller and would set the scale)
    moving = np.isfinite(dev) & (np.abs(v_loc * dt) > STILL_REV)
    sigma_v = 1.4826 * np.median(np.abs(dev[moving] if moving.sum() >= 10 else dev[np.isfinite(dev)])) + 1e-9
    # a lost feature is off by a good part of a turn: a precise one is not an outlier of its own ripple
    tol = min(0.25 * period, max(OUTLIER_SIGMAS * sigma_v * float(np.median(dt)), OUTLIER_FLOOR_REV))
    good = _in_runs(pair & (np.abs(dev) * dt < tol), 3)  # a chance match is alone
    if good.sum() < 3:
        return theta, kept
    mid = 0.5 * (t_s[1:] + t_s[:-1])
    v_loc = np.interp(mid, mid[good], running_nanmedian(np.where(good, v, np.nan), SPEED_WINDOW)[good])
    inc = np.concatenate([[0.0], np.cumsum(v_loc * dt)])  # the local motion, integrated
    # a frame is a candidate if one of its steps is a good speed sample: a chance match inside a
    # run of blurred frames has no consistent neighbour
    cand = (np.concatenate([[False], good]) | np.concatenate([good, [False]])).tolist()
    w, inc_l = wrapped.tolist(), inc.tolist()
    th, kp = theta.tolist(), kept.tolist()
    last, rejected = -1, 0
    for j in range(n):
        if not cand[j]:
            continue
        if last < 0:
            th[j], kp[j], last = w[j], True, j
            continue
        pred = th[last] + inc_l[j] - inc_l[last]
        res = float(wrap_half(w[j] - pred, period))
        if abs(res) < tol or rejected >= SPEED_WINDOW:  # consistent frames all rejected: the prediction is off
            th[j], kp[j], last, rejected = pred + res, True, j, 0
        else:
            rejected += 1
    return np.array(th), np.array(kp)


def lattice_check(theta: np.ndarray, kept: np.ndarray, lattice: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """The feature's count of turns checked against the blade lattice's unfolded angle.

    The feature is unwrapped on its own (:func:`unwrap_feature`); across a run of lost frames
    (autofocus blur) a run of chance matches moving consistently can carry it off by whole
    turns, which no test on the feature alone excludes. The blade lattice, unfolded with the
    single-frame speed (:func:`solvers.lib.c1_speed.unwrap_blades`, the angle law of the other
    three solvers), gives the true increments between any two frames to a small fraction of
    a turn: between consecutive kept frames, the feature's increment is given the lattice's
    count of whole turns (the feature's own fraction kept), and a frame still further from the
    lattice's motion than :data:`LATTICE_FLOOR_REV` (or :data:`LATTICE_SIGMAS` robust
    deviations, a running median of 9 as the reference) is dropped. The lattice never
    changes the feature's angle by less than a turn. If more than half the frames would be
    moved or dropped, the lattice is taken to be wrong and nothing is changed.

    Parameters
    ----------
    theta : (n,) array
        The feature's unwrapped angles (rev), NaN where not kept.
    kept : (n,) bool array
    lattice : (n,) array
        The blade lattice's unfolded angle at the feature's column and time, NaN where unknown.

    Returns
    -------
    theta, kept, info
        ``info``: ``feature_turn_slips_fixed`` (steps given another count of turns) and
        ``feature_frames_off_lattice`` (frames dropped), or ``feature_lattice_check`` when
        the check was not applied.
    """
    idx = np.flatnonzero(kept & np.isfinite(lattice))
    if idx.size < 10:
        return theta, kept, {"feature_lattice_check": "not applied: too few frames with a lattice fit"}
    d = theta[idx] - lattice[idx]
    turns = np.round(np.diff(d))
    fix = np.concatenate([[0.0], np.cumsum(turns)])
    d = d - fix
    ref = running_nanmedian(d, 9)
    dev = d - ref
    tol = max(LATTICE_FLOOR_REV, LATTICE_SIGMAS * 1.4826 * float(np.median(np.abs(dev))))
    off = np.abs(dev) > tol
    changed = int(np.count_nonzero(turns) + off.sum())
    if changed > idx.size // 2:
        return theta, kept, {"feature_lattice_check": f"not applied: {changed} frames against the lattice"}
    theta, kept = theta.copy(), kept.copy()
    # kept frames without a lattice fit follow the fix of the last checked frame before them
    all_kept = np.flatnonzero(kept)
    pos = np.searchsorted(idx, all_kept, side="right") - 1
    theta[all_kept] -= np.where(pos >= 0, fix[np.maximum(pos, 0)], 0.0)
    theta[idx[off]] = np.nan
    kept[idx[off]] = False
    return theta, kept, {"feature_turn_slips_fixed": int(np.count_nonzero(turns)),
                         "feature_frames_off_lattice": int(off.sum())}


def _in_runs(mask: np.ndarray, length: int) -> np.ndarray:
    """``mask`` where it is True over at least ``length`` consecutive samples."""
    pad = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(pad.astype(np.int8)))
    out = np.zeros_like(mask)
    for lo, hi in zip(edges[::2], edges[1::2]):
        if hi - lo >= length:
            out[lo:hi] = True
    return out


def angle_law_ias(t_obs: np.ndarray, theta: np.ndarray, t_frames: np.ndarray, f_fr_hz: float) -> tuple[np.ndarray, float]:
    """Mean speed over each scored window ``[t_j - T/2, t_j + T/2]`` from samples of the angle law.

    A cubic smoothing spline through the samples (zero phase), differenced at the window's
    ends. Its smoothing is chosen by generalised cross-validation (:func:`gcv_lambda`).

    Returns
    -------
    ias_hz : (n_frames,) array
    cutoff_hz : float
        The half-power frequency of the chosen smoothing.
    """
    half = 0.5 / f_fr_hz
    _, cutoff_hz, fitted = gcv_lambda(t_obs, theta)
    spline = natural_cubic_spline(t_obs, fitted)
    # beyond the first and last samples (by less than a frame period) the natural spline goes on straight
    ias = (spline(t_frames + half) - spline(t_frames - half)) * f_fr_hz
    return ias, cutoff_hz


def gcv_lambda(t: np.ndarray, y: np.ndarray, n_grid: int = 19) -> tuple[float, float, np.ndarray]:
    """Smoothing parameter of the cubic smoothing spline by generalised cross-validation.

    ``GCV(lam) = n RSS(lam) / (n - gamma tr H(lam))^2`` (Craven and Wahba's with ``gamma = 1``;
    :data:`GCV_GAMMA`, the modified GCV of Kim and Gu, 2004), minimised over the
    half-power frequencies ``f_c`` from ``f_s / 2`` down (``f_s`` the mean sampling rate),
    three per octave, ``n_grid`` of them (down to ``f_s / 128``); ``lam = 1 / (h (2 pi f_c)^4)``.
    The residuals are those of the spline itself (:func:`solvers.lib.c1_core.smoothing_spline_values`),
    the trace of its hat matrix the exact one at the samples' own times
    (:func:`solvers.lib.c1_core.smoothing_spline_trace`). Returns ``lam``, ``f_c`` (Hz) and the
    spline's values at ``t`` for that ``lam``.

    The trace of the equivalent filter ``H(f) = 1 / (1 + lam h (2 pi f)^4)`` of samples ``h``
    apart (a first version) is exact only for equally spaced samples (a phone's timestamps
    wander; the feature's column moves). The exact trace alone did not help: on the tiny preset with 0.7 ms of wander GCV's
    minimum is flat and its end, the least smoothing (14.3 Hz, not 3.4 Hz as without the
    wander), won by a hair (E 1.5e-3 instead of 8e-5); ``gamma = 1.4`` takes 3-4 Hz there and
    changes E elsewhere within noise (``docs/solvers-c1.md``).
    """
    n = t.size
    h = (t[-1] - t[0]) / (n - 1)
    grid = (0.5 / h) * 2.0 ** (-np.arange(n_grid) / 3)
    lams = 1.0 / (h * (2 * np.pi * grid) ** 4)
    traces = smoothing_spline_trace(t, lams)
    best = None
    for f_c, lam, tr in zip(grid, lams, traces):
        fitted = smoothing_spline_values(t, y, lam)
        rss = float(np.sum((fitted - y) ** 2))
        score = n * rss / max(n - GCV_GAMMA * float(tr), 1.0) ** 2
        if best is None or score < best[0]:
            best = (score, float(lam), float(f_c), fitted)
    return best[1], best[2], best[3]


def frame_to_frame_ias(a: Analysis) -> tuple[np.ndarray, dict, np.ndarray]:
    """Signed IAS per frame (rev/s) from the singular feature, diagnostics, and the IAS's 1-sigma uncertainty
    (:func:`solvers.lib.c1_sigma.angle_law_sigma_hz`, rev/s)."""
    tr, geo = a.track, a.geo
    t_obs = feature_time_s(tr, geo, a.direction, a.f_sh_hz)
    ok = tr.mark_quality > MIN_QUALITY
    theta, kept = unwrap_feature(t_obs, tr.mark_shift, ok, unwrap_period_rev(geo))
    # the lattice angle at the feature's own column (each frame's fit is a line in column units)
    lattice = (unwrap_blades(tr, geo, a.fits, a.direction, a.f_sh_hz)
               + a.fits.slope * (np.nan_to_num(tr.mark_x, nan=geo.cx) - geo.cx))
    lattice[a.fits.n_used < 2] = np.nan
    theta, kept, check = lattice_check(theta, kept, lattice)
    if kept.sum() < 4:
        raise HarnessError("the singular feature (screw mark, stain) is not tracked: no speed", path=a.video)
    order = np.argsort(t_obs[kept])
    ias, cutoff_hz = angle_law_ias(t_obs[kept][order], theta[kept][order], tr.t_s, geo.fps_hz)
    sigma = angle_law_sigma_hz(t_obs[kept][order], theta[kept][order], tr.t_s, geo.fps_hz, cutoff_hz)
    info = {"feature_frames_used": int(kept.sum()), "feature_frames_dropped": int(tr.t_s.size - kept.sum()),
            "feature_radius_px": round(float(geo.mark_rho), 2),
            "angle_law_cutoff_hz": round(cutoff_hz, 3), **check}
    return ias, info, sigma


def solve_c1(video: Path, out_dir: Path) -> None:
    """Write ``out_dir/C1.csv`` and ``C1.json`` for the C1 video ``video``."""
    a = analyse(video, n_rings=1, mark_all_frames=True)  # the blade ring: scan direction and f_sh only
    ias, info, sigma = frame_to_frame_ias(a)
    write_outputs(out_dir, a, ias, name=NAME, method=METHOD, paper_section=PAPER_SECTION, extra=info,
                  confidence=confidence(a, ias, sigma))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], solve_c1, NAME))
