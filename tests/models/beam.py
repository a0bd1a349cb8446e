"""Simulated C2 beam-position matrices with a known truth, for the solver's tests and benchmark.

A cantilever's second bending mode ``phi2(xi)`` (``xi`` from clamp 0 to
tip 1) driven by a swept sine through a lightly damped single-degree-of-
freedom oscillator, seen through a rolling shutter: ``w[k, j] = amp *
(q1(t_ij) + leak q2(t_ij)) * phi2(xi_k) + noise`` for the direct view, the
shadow view swapping the modes. ``q`` is integrated exactly on a fine grid
(bilinear-discretised oscillator, pre-warped) and read at each column's
exposure time ``t_ij``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import bilinear, lfilter

from harness.conventions import SURVISHNO_READOUT_FRACTION, scan_index

#: ``beta L`` of a cantilever's second bending mode.
BETA2 = 4.694091132974175


def phi2(xi: np.ndarray) -> np.ndarray:
    """Second bending mode shape of a cantilever (clamp at 0, free tip at 1), tip value normalised to 1."""
    b = BETA2
    s = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    xi = np.asarray(xi, dtype=float)

    def shape(u):
        return np.cosh(b * u) - np.cos(b * u) - s * (np.sinh(b * u) - np.sin(b * u))

    return shape(xi) / shape(1.0)


def sdof_response(t: np.ndarray, f_drive_hz: np.ndarray, f0_hz: float, zeta: float) -> np.ndarray:
    """Response of ``q'' + 2 zeta w0 q' + w0^2 q = w0^2 cos(theta)``, ``theta' = 2 pi f_drive``, on the uniform grid ``t``.

    Normalised so that the static gain is 1 (the resonant gain is ``1 / (2 zeta)``).
    """
    fs = 1.0 / (t[1] - t[0])
    theta = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (f_drive_hz[1:] + f_drive_hz[:-1]) / fs)])
    w0 = 2 * np.pi * f0_hz
    wp = 2 * fs * np.tan(w0 / (2 * fs))  # pre-warped, so the digital resonance is at f0
    b, a = bilinear([wp * wp], [1.0, 2 * zeta * wp, wp * wp], fs)
    return lfilter(b, a, np.cos(theta))


@dataclass
class SimTruth:
    """What a simulated pair of views was made with."""

    f_fr_hz: float
    f_sh_hz: float
    direction: str
    n_image_columns: int
    modes_hz: dict
    f_frames_hz: np.ndarray


def simulate_views(*, n_image_columns: int = 160, f_fr_hz: float = 30.0, readout: float = SURVISHNO_READOUT_FRACTION,
                   direction: str = "rtl", duration_s: float = 24.0, modes_hz=(58.6, 55.0), zeta: float = 0.004,
                   sweep=((0.0, 60.0), (2.0, 60.0), (22.0, 53.5)), x_span=(0.08, 0.92), clamp_right: bool = True,
                   amp_px: float = 0.15, leak: float = 0.08, noise_px: float = 0.05, base_px: float = 0.0,
                   seed: int = 0):
    """Position matrices of a direct and a shadow view (columns = beam pixels, DC removed) and their truth.

    Parameters
    ----------
    n_image_columns : int
        Image width ``N_C``.
    f_fr_hz, readout : float
        Frame rate and readout fraction (``f_sh = f_fr N_C / readout``).
    direction : {"rtl", "ltr"}
    duration_s : float
    modes_hz : (float, float)
        Direct-view and shadow-view mode frequencies.
    zeta : float
        Damping ratio of both modes.
    sweep : sequence of (t_s, f_hz)
        Drive frequency knots (linear in between, constant outside).
    x_span : (float, float)
        Beam extent as fractions of the image width.
    clamp_right : bool
        Whether the clamp is at the right end of the beam.
    amp_px : float
        Position amplitude per unit static response (resonant amplitude ``amp_px / (2 zeta)``).
    leak : float
        Fraction of the other mode seen in each view.
    noise_px : float
        Position noise (px, Gaussian).
    base_px : float
        Amplitude of a rigid translation of the whole beam in phase with the drive (the shaker's table).
    seed : int

    Returns
    -------
    views : list of (name, w, x)
    truth : SimTruth
    """
    rng = np.random.default_rng(seed)
    f_sh = f_fr_hz * n_image_columns / readout
    fs = 4000.0
    t = np.arange(0.0, duration_s + 1.0, 1.0 / fs)
    knots_t, knots_f = np.array(sweep, dtype=float).T
    f_drive = np.interp(t, knots_t, knots_f)
    q = [sdof_response(t, f_drive, f0, zeta) for f0 in modes_hz]
    theta = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (f_drive[1:] + f_drive[:-1]) / fs)])
    base = base_px * np.cos(theta)
    n_frames = int(round(duration_s * f_fr_hz))
    x = np.arange(int(x_span[0] * n_image_columns), int(x_span[1] * n_image_columns))
    xi = (x - x[0]) / (x[-1] - x[0])
    if clamp_right:
        xi = 1.0 - xi
    shape = phi2(xi)
    i = scan_index(n_image_columns, direction)[x]
    tij = np.arange(n_frames)[None, :] / f_fr_hz + i[:, None] / f_sh
    qi = [np.interp(tij, t, qq) for qq in q]
    bi = np.interp(tij, t, base)
    views = []
    for name, (a, b) in (("direct", (1.0, leak)), ("shadow", (leak, 1.0))):
        w = amp_px * (a * qi[0] + b * qi[1]) * shape[:, None] + bi + noise_px * rng.standard_normal(tij.shape)
        views.append((name, w - w.mean(axis=1, keepdims=True), x))
    tj = np.arange(n_frames) / f_fr_hz
    f_frames = np.interp(tj, knots_t, knots_f)
    truth = SimTruth(f_fr_hz, f_sh, direction, n_image_columns, {"direct": modes_hz[0], "shadow": modes_hz[1]},
                     f_frames)
    return views, truth


def render_video(path, views, truth: SimTruth, *, height: int = 288, rows=(0.4, 0.62), thickness_px: float = 4.0,
                 contrast=(150.0, 70.0), background: float = 210.0, noise: float = 2.0, seed: int = 1,
                 blank: bool = False, crf: int = 18):
    """Draw the simulated views as a gray H.264 video: a dark beam and a fainter shadow on a bright background.

    Each view's beam is an anti-aliased horizontal bar ``thickness_px`` thick whose centre in column ``x`` of
    frame ``j`` is ``rows[k] * height + w[x, j]`` (the positions already carry the rolling-shutter times).
    ``blank`` draws no beam (a uniform gray video). Returns the path.
    """
    from harness.io import write_video

    rng = np.random.default_rng(seed)
    width = truth.n_image_columns
    n_frames = views[0][1].shape[1]
    y = np.arange(height, dtype=float)[:, None]

    def frames():
        for j in range(n_frames):
            img = np.full((height, width), background)
            if not blank:
                for (_, w, x), r, c in zip(views, rows, contrast):
                    yc = r * height + w[:, j]
                    cover = np.clip(thickness_px / 2 + 0.5 - np.abs(y - yc[None, :]), 0, 1)
                    img[:, x] -= c * cover
            img += noise * rng.standard_normal(img.shape)
            g = np.clip(np.round(img), 0, 255).astype(np.uint8)
            yield np.repeat(g[:, :, None], 3, axis=2)

    return write_video(path, frames(), truth.f_fr_hz, crf=crf, preset="veryfast")
