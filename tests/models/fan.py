"""A small numpy model of the SURVISHNO fan, to test the C1 solvers without the synthetic contest.

A white rotor on black: ``n_blades`` straight blades around an inner disc
with ``n_holes`` holes, a grey hexagonal screw with a dark mark, and a grey
stain on the disc. Frames are rendered column by column with a rolling
shutter (column ``x`` of frame ``j`` shows the rotor at
``t = t_j + i(x) / f_sh``, ``harness.conventions``), 2 x 2 supersampled.
The angle law is still for ``t_still_s``, then negative speed through
ramps and set points, with a once-per-revolution ripple; the centre orbits
once per revolution. This is a test model only: the contest generator is
``harness.synth.c1``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from harness.conventions import SURVISHNO_READOUT_FRACTION, column_times_s, mean_speed_over_frames_hz


@dataclasses.dataclass(frozen=True)
class FanModel:
    """Geometry, motion and camera of the test fan (pixels, seconds, rev)."""

    width: int = 128
    height: int = 224
    cx: float = 61.3
    cy: float = 118.6
    r_out: float = 54.0
    r_disc: float = 25.0
    n_blades: int = 10
    blade_duty: float = 0.45
    n_holes: int = 6
    r_holes: float = 17.0
    hole_radius: float = 3.6
    screw_radius: float = 6.0
    mark_r: float = 3.2
    mark_size: float = 1.4
    stain_r: float = 10.5
    stain_angle_rev: float = 0.31
    stain_size: float = 2.0
    ellipse: float = 1.0          # y scale of the rotor image
    orbit_px: float = 0.8         # once-per-rev centre orbit
    fps_hz: float = 30.0
    shutter_ratio: float = SURVISHNO_READOUT_FRACTION  # f_sh = fps * width / ratio
    direction: str = "rtl"
    duration_s: float = 4.0
    t_still_s: float = 0.6
    speeds_hz: tuple = (-2.5, -6.0, -9.5)   # set points
    ramp_s: float = 0.55
    hold_s: float = 0.5
    ripple_rev: float = 0.004
    noise: float = 2.0
    background: float = 18.0
    white: float = 225.0
    screw_gray: float = 150.0
    stain_gray: float = 120.0
    bright_box: tuple | None = None   # (x0, y0, x1, y1): a bright object beside the fan (a stand, a drill)

    @property
    def f_sh_hz(self) -> float:
        return self.fps_hz * self.width / self.shutter_ratio


def base_speed_hz(m: FanModel, t: np.ndarray) -> np.ndarray:
    """Set-point speed law (no ripple): still, then ramps and holds."""
    t = np.asarray(t, float)
    knots_t, knots_w = [0.0, m.t_still_s], [0.0, 0.0]
    for w in m.speeds_hz:
        knots_t += [knots_t[-1] + m.ramp_s, knots_t[-1] + m.ramp_s + m.hold_s]
        knots_w += [w, w]
    return np.interp(t, knots_t, knots_w)


def angle_law(m: FanModel):
    """``theta_rev(t)``: integral of the set-point law plus a once-per-rev ripple."""
    grid = np.linspace(-1.0, m.duration_s + 1.0, 20001)
    w = base_speed_hz(m, grid)
    th = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(grid))])
    th -= np.interp(0.0, grid, th)

    def theta_rev(t):
        b = np.interp(np.asarray(t, float), grid, th)
        return b + m.ripple_rev * np.sin(2 * np.pi * b) * np.minimum(1.0, np.abs(b) / 0.5)

    return theta_rev


def _body_value(m: FanModel, r, psi):
    """Rotor brightness at radius ``r`` and body angle ``psi`` (rev)."""
    v = np.full(r.shape, m.background)
    blade = (r >= m.r_disc) & (r < m.r_out) & (np.mod(psi * m.n_blades, 1.0) < m.blade_duty)
    v[blade] = m.white
    disc = r < m.r_disc
    v[disc] = m.white
    ang = 2 * np.pi * psi
    px, py = r * np.cos(ang), r * np.sin(ang)
    for k in range(m.n_holes):
        a = 2 * np.pi * (k + 0.5) / m.n_holes
        hole = (px - m.r_holes * np.cos(a)) ** 2 + (py - m.r_holes * np.sin(a)) ** 2 < m.hole_radius ** 2
        v[hole] = m.background
    a = 2 * np.pi * m.stain_angle_rev
    stain = (px - m.stain_r * np.cos(a)) ** 2 + (py - m.stain_r * np.sin(a)) ** 2 < m.stain_size ** 2
    v[stain] = m.stain_gray
    hex_r = m.screw_radius * np.cos(np.pi / 6) / np.cos((np.mod(psi * 6, 1.0) - 0.5) * np.pi / 3)
    screw = r < hex_r
    v[screw] = m.screw_gray
    mark = (px - m.mark_r) ** 2 + py ** 2 < m.mark_size ** 2
    v[mark] = m.background
    return v


def render_frame(m: FanModel, j: int, theta_rev, rng: np.random.Generator | None = None) -> np.ndarray:
    """Gray frame ``j`` (float, height x width) with the rolling shutter, 2 x 2 supersampled."""
    t_col = column_times_s(j, m.width, m.fps_hz, m.f_sh_hz, m.direction)
    th = theta_rev(t_col)
    ox = m.cx + m.orbit_px * np.cos(2 * np.pi * th)
    oy = m.cy + m.orbit_px * np.sin(2 * np.pi * th)
    acc = np.zeros((m.height, m.width))
    for sx in (-0.25, 0.25):
        for sy in (-0.25, 0.25):
            x = np.arange(m.width)[None, :] + sx
            y = np.arange(m.height)[:, None] + sy
            dx = x - ox[None, :]
            dy = (oy[None, :] - y) / m.ellipse
            r = np.hypot(dx, dy)
            psi = np.arctan2(dy, dx) / (2 * np.pi) - th[None, :]
            acc += _body_value(m, r, psi)
    img = acc / 4
    if m.bright_box is not None:
        x0, y0, x1, y1 = m.bright_box
        img[y0:y1, x0:x1] = m.white
    if rng is not None and m.noise:
        img = img + rng.normal(0.0, m.noise, img.shape)
    return img


def truth(m: FanModel):
    """Frame times, signed reference IAS (rev/s) and the angle law."""
    theta = angle_law(m)
    t = np.arange(int(round(m.duration_s * m.fps_hz))) / m.fps_hz
    return t, mean_speed_over_frames_hz(theta, t, m.fps_hz), theta


def write_model_video(m: FanModel, path: str | Path, *, seed: int = 0, blank: bool = False) -> Path:
    """Render the model to an H.264 video (``blank``: a uniform grey video of the same size)."""
    from harness import io

    t, _, theta = truth(m)
    rng = np.random.default_rng(seed)

    def frames():
        for j in range(len(t)):
            g = np.full((m.height, m.width), 128.0) if blank else render_frame(m, j, theta, rng)
            g8 = np.clip(np.rint(g), 0, 255).astype(np.uint8)
            yield np.repeat(g8[:, :, None], 3, axis=2)

    return io.write_video(path, frames(), m.fps_hz, crf=16, preset="veryfast")
