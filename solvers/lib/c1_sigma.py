"""How sure a C1 baseline is: the uncertainty of its IAS and f_sh, and its quality figure, from its own residuals.

What a solver may write besides its answer (``docs/submission-format.md``): ``ias_sigma_hz``
per frame in ``C1.csv``, and in ``C1.json`` ``f_sh_sigma_hz``, ``expected_e`` (the E it
expects of itself) and ``expect_e_above_2pct``. Beyond the paper, which reports no
uncertainty. Each estimate rests on what the method measured:

* the **scatter** of a frame-by-frame speed (``c1_best``, ``c1_recursive``):
  each frame's speed comes from that frame's own edges, so its error changes from frame to
  frame; the residual of a local quadratic (Savitzky-Golay) fit of the IAS over
  :data:`SCATTER_WINDOW` frames, normalised to the noise it would hold, gives it, taken
  robustly over :data:`SCATTER_SPAN` frames (:func:`scatter_sigma_hz`). The fan's speed
  is smooth over a few frames but for its once-a-turn ripple, which these baselines follow:
  the part of the residual locked to the rotor's angle is taken out first. The larger of
  that scatter and the one over :data:`SLOW_SCATTER_WINDOW` frames is the sigma, for an
  error that persists over several frames (:func:`frame_speed_sigma_hz`);
* for the **single-frame slope** (``c1_single_frame``) the same scatter over
  :data:`SLOW_SCATTER_WINDOW` frames: its error is correlated over several frames (each
  frame's slope is interpolated from the rotor's centre column to the frame times), which a
  shorter quadratic would follow and so hide; with it, in quadrature, what that interpolation
  loses of the fan's once-a-turn ripple (:func:`interpolated_ripple_hz`);
* the **angle law** of a smoothed speed (``c1_frame_to_frame``): the residuals of the
  smoothing spline through the feature's angles, propagated through the spline and the
  difference that make the IAS (:func:`propagated_sigma_hz`), the smoothing's bias, and what it
  removes of an error locked to the rotor's angle (:func:`turn_locked_ias_hz`; all three in
  :func:`angle_law_sigma_hz`);
* the **f_sh regression** (:func:`f_sh_sigma_hz`): the standard error of the gain that
  matches the single-frame slopes to the frame-to-frame speed (found by the regression itself,
  :func:`solvers.lib.c1_speed.estimate_f_sh`), plus the estimator's own
  systematic error :data:`F_SH_SYSTEMATIC_COLUMNS` (measured, ``docs/benchmarks.md``); a speed
  proportional to ``f_sh`` (the single-frame slope) carries its relative error.

:func:`confidence` gathers them and says when E is to be expected above 2 %.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from harness.challenges.c1 import E_FLAG_LIMIT  # Table 2's first band: the IAS not to be trusted
from solvers.lib.c1_core import smoothing_spline_trace, smoothing_spline_values
from solvers.lib.filters import moving_mean, running_median
from solvers.lib.interp import natural_cubic_spline
from solvers.lib.savgol import savgol_coeffs

#: Frames of the local quadratic whose residual measures a frame-by-frame speed's error.
SCATTER_WINDOW = 9
#: The local quadratic's frames for a speed whose error is correlated over several frames (the single-frame
#: slope): 2-sigma coverage 92-97 % on the tiny videos (81-95 % over 9 frames) and 90 % at 540x960, where the
#: line fit's own slope error, tried first, is 3 times the real error (``docs/benchmarks.md``).
SLOW_SCATTER_WINDOW = 25
#: Frames over which that residual's scale is taken (a running median of its magnitude).
SCATTER_SPAN = 15
#: Cutoff multiple of the less-smoothed angle law whose difference measures a smoothing's bias.
SMOOTHING_PROBE = 1.5
#: Frames over which that difference's RMS is taken.
SMOOTHING_SPAN = 31
#: Harmonics of the rotation fitted to the angle law's residuals (:func:`turn_locked_ias_hz`): once a turn.
TURN_HARMONICS = 1
#: The f_sh estimator's systematic error, in columns over the frame's scan (a relative error of this over the
#: image's width), added in quadrature to its standard error: on the synthetic tiny videos (128 columns: still,
#: shaken by 1 px, rolled) f_sh comes out 0.10-0.17 % high where the regression's own standard error is
#: 0.03-0.05 %; at 540 columns 0.02 % (``docs/benchmarks.md``, "Self-reported confidence").
F_SH_SYSTEMATIC_COLUMNS = 0.25
#: Relative uncertainty of f_sh when it could not be estimated (``f_fr * N_C`` taken): phones read a
#: frame out in 60-95 % of its period (``solvers.lib.c1_speed.READOUT_FRACTION_RANGE``).
F_SH_FALLBACK_REL = 0.2
#: The lattice fit's median residual, as a fraction of the blade pitch, above which the blade edges are
#: not where one rolling-shutter lattice puts them, so the unfolding can slip by a blade between frames:
#: an error no frame's scatter shows (measured on the tiny preset: 0.4-0.5 % on every run that held,
#: 6.7-11 % on every shaken run whose E exceeded 2 % while its scatter said less; docs/benchmarks.md).
LATTICE_SLIP_FRACTION = 0.03
#: The share of the moving frames whose frame-to-frame and single-frame speeds part by a quarter of a blade
#: per frame (``solvers.lib.c1_speed.estimate_f_sh``'s ``speeds_apart_share``) above which the unfolding is
#: taken to slip by a blade between frames (``docs/benchmarks.md``, "Self-reported confidence").
UNFOLDING_SLIP_SHARE = 0.05
#: The share of frames whose hub rim was not found (``centre_lost_share`` of the diagnostics) above which the
#: IAS is not to be trusted: on the shaken tiny videos every frame so lost carried a speed error of about a
#: blade per frame (``docs/benchmarks.md``, "Self-reported confidence").
CENTRE_LOST_SHARE = 0.02
#: Nodes round the measurement circle at which :func:`interpolated_ripple_hz` takes its model's single-frame slope.
RIPPLE_NODES = 32
#: Turns the rotor must make for :func:`interpolated_ripple_hz` to fit a once-a-turn ripple: fewer, and the
#: ripple's terms are not told from a constant (a still video's fit would be all rounding noise).
RIPPLE_MIN_TURNS = 2.0
#: A floor on any frame's sigma, rev/s: a speed written to 6 decimals is not known better.
SIGMA_FLOOR_HZ = 1e-6


@dataclasses.dataclass(frozen=True)
class Confidence:
    """What a C1 baseline says of its own accuracy.

    Attributes
    ----------
    ias_sigma_hz : ndarray
        1-sigma uncertainty of each frame's IAS, rev/s (``C1.csv``'s third column).
    f_sh_sigma_hz : float
        1-sigma uncertainty of the f_sh written, Hz.
    expected_e : float
        The E the solver expects against the true IAS: ``sum(sigma^2) / sum(ias^2)`` (a fraction).
    expect_e_above_2pct : bool
        E is expected above :data:`E_FLAG_LIMIT`: ``expected_e`` is, f_sh could not be estimated, the
        blade edges fit their lattice worse than :data:`LATTICE_SLIP_FRACTION` of the blade pitch, the
        frame-to-frame and single-frame speeds part on more than :data:`UNFOLDING_SLIP_SHARE` of the
        moving frames, or the centre was lost on more than :data:`CENTRE_LOST_SHARE` of the frames.
    reasons : tuple of str
        Why the flag is raised (empty when it is not).
    """

    ias_sigma_hz: np.ndarray
    f_sh_sigma_hz: float
    expected_e: float
    expect_e_above_2pct: bool
    reasons: tuple[str, ...] = ()

    def as_json(self) -> dict:
        """The ``C1.json`` keys (``docs/submission-format.md``)."""
        out = {"f_sh_sigma_hz": round(self.f_sh_sigma_hz, 3), "expected_e": float(f"{self.expected_e:.3g}"),
               "expect_e_above_2pct": self.expect_e_above_2pct}
        if self.reasons:
            out["expect_e_above_2pct_because"] = list(self.reasons)
        return out


def scatter_sigma_hz(ias_hz: np.ndarray, window: int = SCATTER_WINDOW, span: int = SCATTER_SPAN, *,
                     f_fr_hz: float | None = None, harmonics: int = TURN_HARMONICS) -> np.ndarray:
    """Per-frame noise of a frame-by-frame speed, from its residual to a local quadratic, rev/s.

    The residual ``r = ias - SG(ias)`` of a Savitzky-Golay quadratic over ``window`` frames
    holds ``1 - 2 h + sum(c^2)`` of a white error's variance (``c`` the filter's weights, ``h``
    its centre one), so ``r / sqrt(that)`` has the error's scale; its running median magnitude
    over ``span`` frames, times 1.4826 (a Gaussian's MAD), is the sigma. The ends are padded by
    odd reflection (a quadratic continues).

    With ``f_fr_hz``, the speed's part locked to the rotor's angle is taken out of ``r`` first: a fan's
    speed ripples once a turn (an unbalance, the motor's poles), at 10-15 rev/s faster than a
    9-frame quadratic follows, and a baseline whose speed follows it would otherwise count the
    fan's own ripple as its error (on the whole survishno2019 video, 9 to 40 times that error).
    The ripple is an angle ``sum_k a_k cos(2 pi k theta) + b_k sin(2 pi k theta)``, ``theta`` the
    turns the speed itself has made; its speed over each frame is that angle's difference over the
    frame period, and its coefficients are fitted by least squares to ``r`` through the same
    residual operator (:func:`turn_locked_ias_hz` does the same for an angle law). Beyond the paper.

    Parameters
    ----------
    ias_hz : (n,) array
        Speed per frame (signed or not), n >= 3.
    window, span : int
        Odd numbers of frames.
    f_fr_hz : float, optional
        Frame rate: given, the turn-locked part is removed.
    harmonics : int
        Harmonics of the rotation fitted then.
    """
    ias_hz = np.asarray(ias_hz, dtype=float)
    window = _fitting_window(window, ias_hz.size)
    if window < 3:
        return np.full(ias_hz.shape, SIGMA_FLOOR_HZ)
    c = savgol_coeffs(window, 2)
    gain = 1.0 - 2.0 * c[window // 2] + float(np.sum(c * c))
    r = quadratic_residual(ias_hz, window)
    if f_fr_hz is not None and ias_hz.size > 4 * harmonics + window:
        turns = np.concatenate(([0.0], np.cumsum(np.abs(ias_hz)) / f_fr_hz))  # at the frames' bounds
        locked = quadratic_residual(np.diff(turn_basis(turns, harmonics), axis=0) * f_fr_hz, window)
        r = r - locked @ np.linalg.lstsq(locked, r, rcond=None)[0]
    sigma = 1.4826 * running_median(np.abs(r / np.sqrt(gain)), min(span, ias_hz.size))
    return np.maximum(sigma, SIGMA_FLOOR_HZ)


def _fitting_window(window: int, n: int) -> int:
    """``window``, or the longest odd number of frames ``n`` frames hold."""
    return min(window, n - (1 - n % 2))


def quadratic_residual(x: np.ndarray, window: int) -> np.ndarray:
    """``x`` less its Savitzky-Golay quadratic over ``window`` (odd) frames, along the first axis; the ends
    padded by odd reflection (a quadratic continues)."""
    c = savgol_coeffs(window, 2)
    half = window // 2
    padded = np.pad(x, [(half, half)] + [(0, 0)] * (x.ndim - 1), mode="reflect", reflect_type="odd")
    return x - np.apply_along_axis(lambda col: np.convolve(col, c[::-1], mode="valid"), 0, padded)


def turn_basis(theta_rev: np.ndarray, harmonics: int = TURN_HARMONICS) -> np.ndarray:
    """``cos(2 pi k theta)`` then ``sin(2 pi k theta)``, ``k = 1 .. harmonics``, along a new last axis: an
    error or a ripple locked to the rotor's angle ``theta_rev`` (turns)."""
    phase = 2 * np.pi * np.multiply.outer(theta_rev, np.arange(1, harmonics + 1))
    return np.concatenate([np.cos(phase), np.sin(phase)], axis=-1)


def running_rms(x: np.ndarray, span: int = SMOOTHING_SPAN) -> np.ndarray:
    """RMS of ``x`` over ``span`` frames about each (the ends held)."""
    if x.size == 0:
        return np.zeros(0)
    return np.sqrt(moving_mean(x ** 2, min(span, x.size), mode="nearest"))


def interpolated_ripple_hz(t_obs_s: np.ndarray, angle_rev: np.ndarray, omega_obs_hz: np.ndarray,
                           t_frames_s: np.ndarray, radius_s: float, f_fr_hz: float, *,
                           harmonics: int = TURN_HARMONICS) -> np.ndarray:
    """What a single-frame speed, interpolated linearly to the frame times, loses of the fan's turn-locked
    ripple, per frame, rev/s (signed: the frame's true mean speed less the interpolated one).

    The single-frame slope is a least-squares line through blade edges on a circle, whose columns, so
    times, lie about the centre column's ``t_obs_s`` as ``radius_s cos(phi)`` (``radius_s``: the scan
    time across the circle's radius; ``phi`` uniform: edges evenly spread round it). Moved to the frame
    times by linear interpolation between frames, it keeps a slow speed change whole but not a ripple
    once a turn: at 10-15 rev/s that ripple is at 10-15 Hz, near the frames' Nyquist rate, and the
    interpolation between samples half a frame away averages most of it away. The estimate is then
    wrong by the ripple itself, an error that changes smoothly from frame to frame (the ripple
    aliased), which the scatter about a quadratic does not see.

    The ripple is modelled as an angle ``sum_k a_k cos(2 pi k theta) + b_k sin(2 pi k theta)``,
    ``theta`` the rotor's angle (``angle_rev`` at ``t_obs_s``, the unfolded lattice). The model's
    single-frame slope is its least-squares slope over the circle's times (32 nodes); its coefficients
    are fitted to the measured speeds through the residual about a quadratic over
    :data:`SLOW_SCATTER_WINDOW` frames (as :func:`scatter_sigma_hz` does). Returned: the model's mean
    speed over each frame period about each frame time, less its single-frame slopes interpolated as
    the speed was. Beyond the paper.
    """
    t_obs_s, omega = np.asarray(t_obs_s, dtype=float), np.asarray(omega_obs_hz, dtype=float)
    angle = np.asarray(angle_rev, dtype=float)
    ok = np.isfinite(omega) & np.isfinite(angle)
    window = _fitting_window(SLOW_SCATTER_WINDOW, int(ok.sum()))
    if window < 3 or ok.sum() <= 4 * harmonics + window or np.ptp(angle[ok]) < RIPPLE_MIN_TURNS:
        return np.zeros(np.shape(t_frames_s))
    t_ok, angle_ok = t_obs_s[ok], angle[ok]

    def model(t: np.ndarray) -> np.ndarray:
        return turn_basis(np.interp(t, t_ok, angle_ok), harmonics)

    offsets = radius_s * np.cos((np.arange(RIPPLE_NODES) + 0.5) * np.pi / RIPPLE_NODES)  # mean zero
    nodes = np.stack([model(t_ok + dt) for dt in offsets])
    slopes = np.einsum("m,mnk->nk", offsets, nodes) / float(np.sum(offsets ** 2))
    coef = np.linalg.lstsq(quadratic_residual(slopes, window), quadratic_residual(omega[ok], window),
                           rcond=None)[0]
    t_frames_s = np.asarray(t_frames_s, dtype=float)
    frame_mean = (model(t_frames_s + 0.5 / f_fr_hz) - model(t_frames_s - 0.5 / f_fr_hz)) * f_fr_hz
    return frame_mean @ coef - np.interp(t_frames_s, t_ok, slopes @ coef)


def frame_speed_sigma_hz(ias_hz: np.ndarray, f_fr_hz: float) -> np.ndarray:
    """The uncertainty of a speed measured frame by frame (``c1_best``, ``c1_recursive``), rev/s: the larger of
    its scatter about a quadratic over :data:`SCATTER_WINDOW` frames and over :data:`SLOW_SCATTER_WINDOW`,
    both without the fan's turn-locked ripple (:func:`scatter_sigma_hz`).

    The short quadratic sees an error that changes from frame to frame; one that persists over several
    frames (a speed predicted from the last frame's, an unfolding held for a few frames) it follows, and
    only the long one shows. Beyond the paper.
    """
    return np.maximum(scatter_sigma_hz(ias_hz, f_fr_hz=f_fr_hz),
                      scatter_sigma_hz(ias_hz, window=SLOW_SCATTER_WINDOW, f_fr_hz=f_fr_hz))


def angle_law_operator(t_obs: np.ndarray, lam: float, t_frames: np.ndarray, f_fr_hz: float) -> np.ndarray:
    """The linear map from angle samples to the IAS of a smoothing-spline angle law, ``(n_frames, n_obs)``.

    The IAS of frame ``j`` is ``(g(t_j + T/2) - g(t_j - T/2)) f_fr`` with ``g`` the natural cubic
    smoothing spline of the samples (:func:`solvers.lib.c1_core.smoothing_spline_values` with
    ``lam``); both steps are linear in the samples, so the map is the spline of each unit sample.
    """
    n = t_obs.size
    knots = smoothing_spline_values(t_obs, np.eye(n), lam)  # column i: the spline of the unit sample i
    spline = natural_cubic_spline(t_obs, knots)
    half = 0.5 / f_fr_hz
    return (spline(t_frames + half) - spline(t_frames - half)) * f_fr_hz


def propagated_sigma_hz(operator: np.ndarray, residual: np.ndarray, dof_fraction: float,
                        span: int = SCATTER_SPAN) -> np.ndarray:
    """Per-frame sigma of a linear estimate ``ias = G y`` from the residuals of its fit, rev/s.

    The samples' noise is taken as independent, of the local scale of the fit's residual
    (running median magnitude over ``span`` samples, times 1.4826) inflated by
    ``1 / sqrt(dof_fraction)`` (``(n - tr H) / n``: a smoother's residual holds that share of
    the noise's variance); then ``sigma_j^2 = sum_k G_jk^2 s_k^2``.
    """
    s = 1.4826 * running_median(np.abs(residual), min(span, residual.size))
    s = s / np.sqrt(max(dof_fraction, 1e-3))
    return np.maximum(np.sqrt((operator ** 2) @ (s ** 2)), SIGMA_FLOOR_HZ)


def f_sh_sigma_hz(a) -> float:
    """1-sigma uncertainty of the ``f_sh`` of an :class:`solvers.lib.c1_pipeline.Analysis`, Hz.

    The standard error of the regression that estimated it (``f_sh_standard_error_hz`` of the
    diagnostics: :func:`solvers.lib.c1_speed.gain_standard_error`, over the frames the regression kept),
    with :data:`F_SH_SYSTEMATIC_COLUMNS` over the image's width (a relative error) in quadrature.
    When f_sh could not be estimated (``f_fr * N_C`` taken), :data:`F_SH_FALLBACK_REL` of it.
    """
    f_sh = float(a.f_sh_hz)
    stat = a.diagnostics.get("f_sh_standard_error_hz")
    if not a.diagnostics.get("f_sh_estimated", False) or stat is None or not np.isfinite(stat):
        return F_SH_FALLBACK_REL * f_sh
    return float(np.hypot(stat, F_SH_SYSTEMATIC_COLUMNS / a.geo.width * f_sh))


def confidence(a, ias_hz: np.ndarray, sigma_hz: np.ndarray, *, proportional_to_f_sh: bool = False) -> Confidence:
    """The :class:`Confidence` of a speed ``ias_hz`` with per-frame noise ``sigma_hz`` (rev/s).

    ``proportional_to_f_sh``: the speed is ``f_sh`` times what was measured (the single-frame
    slope), so it carries f_sh's relative uncertainty too. When f_sh could not be estimated,
    every speed does (its rolling-shutter correction rests on a guessed f_sh).
    """
    ias_hz = np.asarray(ias_hz, dtype=float)
    f_sh_sigma = f_sh_sigma_hz(a)
    estimated = bool(a.diagnostics.get("f_sh_estimated", False))
    sigma = np.asarray(sigma_hz, dtype=float)
    if proportional_to_f_sh or not estimated:
        sigma = np.hypot(sigma, np.abs(ias_hz) * f_sh_sigma / a.f_sh_hz)
    sigma = np.maximum(sigma, SIGMA_FLOOR_HZ)
    power = float(np.sum(ias_hz ** 2))
    expected_e = float(np.sum(sigma ** 2) / power) if power > 0 else float("inf")
    reasons = []
    if not estimated:
        reasons.append("f_sh could not be estimated (f_fr * N_C taken)")
    if expected_e > E_FLAG_LIMIT:
        reasons.append(f"the IAS uncertainty gives E ~ {100 * expected_e:.3g} %")
    fit_rms_rev = a.diagnostics.get("fit_rms_median_rev")
    misfit = None if fit_rms_rev is None else fit_rms_rev * a.geo.n_blades   # a fraction of the blade pitch
    if misfit is not None and misfit > LATTICE_SLIP_FRACTION:
        reasons.append(f"the blade edges fit one rolling-shutter lattice only to {100 * misfit:.2g} % of the blade"
                       " pitch (median): the unfolding may slip by a blade")
    lost = a.diagnostics.get("centre_lost_share")
    if lost is not None and lost > CENTRE_LOST_SHARE:
        reasons.append(f"the hub rim, and so the centre, was not found on {100 * lost:.2g} % of the frames")
    apart = a.diagnostics.get("speeds_apart_share")
    if apart is not None and apart > UNFOLDING_SLIP_SHARE:
        reasons.append(f"on {100 * apart:.2g} % of the moving frames the frame-to-frame and single-frame speeds"
                       " differ by over a quarter of a blade per frame: the unfolding may slip by a blade")
    return Confidence(sigma, f_sh_sigma, min(expected_e, 1e9), bool(reasons), tuple(reasons))


def turn_locked_ias_hz(t_obs: np.ndarray, smooth: np.ndarray, residual: np.ndarray, t_frames: np.ndarray,
                       f_fr_hz: float, harmonics: int = TURN_HARMONICS) -> np.ndarray:
    """Per-frame IAS of the part of an angle law's residuals locked to the rotor's angle, rev/s.

    A fan's speed ripples once a turn (an unbalance, the motor's poles) and a tracked feature's
    reading errs by its position on the turn (perspective, lighting), both periodic in the angle
    ``smooth`` itself. At 10-15 rev/s that is above a smoothing spline's cutoff, so the spline
    removes it and its residuals hold it; being periodic in the angle, not white, it is missed by
    a white-noise propagation of those residuals. Fitted here by least squares as
    ``sum_k a_k cos(2 pi k theta) + b_k sin(2 pi k theta)`` (``k = 1 .. harmonics``) and differenced over
    each frame period as the IAS is. Beyond the paper. On residuals of white noise alone the fit is
    of order the noise / sqrt(n) and the term small.

    Parameters
    ----------
    t_obs : ndarray
        Observation times, s (increasing).
    smooth : ndarray
        The smoothed angle at ``t_obs``, rev.
    residual : ndarray
        The angles less ``smooth``, rev.
    t_frames : ndarray
        Frame times, s.
    f_fr_hz : float
        Frame rate.
    harmonics : int
        Harmonics of the rotation fitted.

    Returns
    -------
    ndarray
        The locked part's IAS at each frame, rev/s (signed).
    """
    coef = np.linalg.lstsq(turn_basis(smooth, harmonics), residual, rcond=None)[0]
    angle = natural_cubic_spline(t_obs, smooth)
    ends = [turn_basis(angle(t_frames + h / f_fr_hz), harmonics) for h in (-0.5, 0.5)]
    return (ends[1] - ends[0]) @ coef * f_fr_hz


def angle_law_sigma_hz(t_obs: np.ndarray, theta: np.ndarray, t_frames: np.ndarray, f_fr_hz: float,
                       cutoff_hz: float) -> np.ndarray:
    """Per-frame sigma of the IAS of a smoothing-spline angle law through ``(t_obs, theta)``, rev/s.

    Three parts, in quadrature. The noise: the spline of half-power frequency ``cutoff_hz``
    (``lam = 1 / (h (2 pi f_c)^4)``, ``h`` the mean sample step: the parametrisation of
    :func:`solvers.c1_frame_to_frame.gcv_lambda`) is refitted, its residuals give the samples'
    noise and :func:`propagated_sigma_hz` carries it through :func:`angle_law_operator`. The
    smoothing's bias: what the IAS would change with :data:`SMOOTHING_PROBE` times the cutoff
    (a speed change the smoothing flattens shows there), as its running RMS over
    :data:`SMOOTHING_SPAN` frames. What the smoothing removes of an error locked to the rotor's
    angle (:func:`turn_locked_ias_hz`), as its running RMS over the same span.
    """
    t_obs, theta = np.asarray(t_obs, dtype=float), np.asarray(theta, dtype=float)
    h = (t_obs[-1] - t_obs[0]) / (t_obs.size - 1)

    def lam_of(f_c: float) -> float:
        return 1.0 / (h * (2 * np.pi * f_c) ** 4)

    def ias_of(lam: float) -> np.ndarray:
        spline = natural_cubic_spline(t_obs, smoothing_spline_values(t_obs, theta, lam))
        return (spline(t_frames + 0.5 / f_fr_hz) - spline(t_frames - 0.5 / f_fr_hz)) * f_fr_hz

    lam = lam_of(cutoff_hz)
    smooth = smoothing_spline_values(t_obs, theta, lam)
    residual = theta - smooth
    trace = float(smoothing_spline_trace(t_obs, [lam])[0])
    noise = propagated_sigma_hz(angle_law_operator(t_obs, lam, t_frames, f_fr_hz), residual,
                                (t_obs.size - trace) / t_obs.size)
    bias = running_rms(ias_of(lam) - ias_of(lam_of(SMOOTHING_PROBE * cutoff_hz)))
    locked = running_rms(turn_locked_ias_hz(t_obs, smooth, residual, t_frames, f_fr_hz))
    return np.maximum(np.sqrt(noise ** 2 + bias ** 2 + locked ** 2), SIGMA_FLOOR_HZ)
