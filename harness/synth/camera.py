"""A hand-held phone's motion: translation and roll about the optical axis, band-limited and exactly known.

A phone held by hand (or on a table next to a drill) moves by a few pixels at
a few hertz; a hand also turns it a little about its optical axis (roll).
Both are modelled as stationary random processes with a flat spectrum over a
band: sums of many sinusoids with stratified random frequencies and random
phases, so that the motion has a closed form at any time. The rolling shutter
exposes each column at its own time, so the renderer evaluates the motion at
every column's time, and the truth is exact at any time, not only at frame
times.

Geometry (``docs/conventions.md``): image pixels ``(x right, y down)``; the
camera maps a static scene point ``s`` to the image point
``o + R(roll) (s - o) + shift`` where ``o`` is the frame's centre (the optical
axis), ``shift = (shift_x_px, shift_y_px)`` and ``R(roll)`` turns
counter-clockwise as displayed (y up) for a positive roll. A rotor angle read
in the image is the rotor's own angle plus ``roll / 2 pi`` rev: the roll adds
its speed to every apparent angular speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Sinusoids in a band-limited motion: enough for a Gaussian-looking, flat-spectrum process.
N_COMPONENTS = 48


@dataclass(frozen=True)
class BandLimited:
    """A zero-mean motion ``sum_k a_k cos(2 pi f_k t + phi_k)`` (vectorised over ``t``).

    Attributes
    ----------
    freqs_hz, amps, phases_rad : ndarray
        The components; the mean square of the process is ``sum a_k^2 / 2``.
    """

    freqs_hz: np.ndarray
    amps: np.ndarray
    phases_rad: np.ndarray

    def __call__(self, t_s) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        if not self.amps.any():
            return np.zeros_like(t)
        arg = 2 * np.pi * np.multiply.outer(t, self.freqs_hz) + self.phases_rad
        return np.cos(arg) @ self.amps

    def rate(self, t_s) -> np.ndarray:
        """The derivative with respect to time (units per second)."""
        t = np.asarray(t_s, dtype=float)
        if not self.amps.any():
            return np.zeros_like(t)
        arg = 2 * np.pi * np.multiply.outer(t, self.freqs_hz) + self.phases_rad
        return np.sin(arg) @ (-2 * np.pi * self.freqs_hz * self.amps)

    @property
    def rms(self) -> float:
        """The process's RMS (over all time)."""
        return float(np.sqrt(np.sum(self.amps ** 2) / 2))


def band_limited(rms: float, band_hz: tuple[float, float], rng: np.random.Generator,
                 n_components: int = N_COMPONENTS) -> BandLimited:
    """A flat-spectrum motion of RMS ``rms`` over ``band_hz``: one frequency drawn in each of equal sub-bands.

    The draws do not depend on ``rms`` (0 gives zero amplitudes), so that the other motions drawn after
    this one from the same generator stay the same when only this one's RMS changes.

    Parameters
    ----------
    rms : float
        RMS of the process (0: no motion, no component).
    band_hz : (float, float)
        Lowest and highest frequency, Hz, ``0 < lo <= hi``.
    rng : numpy.random.Generator
        Draws the frequencies and phases.
    n_components : int
        Number of sinusoids.
    """
    lo, hi = (float(b) for b in band_hz)
    if not 0 < lo <= hi:
        raise ValueError(f"a motion band must satisfy 0 < low <= high, not {band_hz}")
    if rms < 0:
        raise ValueError(f"a motion's RMS must be >= 0, not {rms}")
    edges = np.linspace(lo, hi, n_components + 1)
    freqs = edges[:-1] + rng.random(n_components) * np.diff(edges)
    phases = rng.uniform(0, 2 * np.pi, n_components)
    return BandLimited(freqs, np.full(n_components, rms * np.sqrt(2.0 / n_components)), phases)


@dataclass(frozen=True)
class Pose:
    """The camera's shift (px) and roll (rad) at some times, about the optical axis ``centre_px``."""

    shift_x_px: np.ndarray
    shift_y_px: np.ndarray
    roll_rad: np.ndarray
    centre_px: tuple[float, float]

    def to_image(self, x_px, y_px) -> tuple[np.ndarray, np.ndarray]:
        """Image position of the static scene point ``(x_px, y_px)`` (broadcast with the pose's times)."""
        ox, oy = self.centre_px
        dx, dy_up = np.asarray(x_px) - ox, oy - np.asarray(y_px)
        c, s = np.cos(self.roll_rad), np.sin(self.roll_rad)
        return ox + c * dx - s * dy_up + self.shift_x_px, oy - (s * dx + c * dy_up) + self.shift_y_px

    def to_scene(self, x_px, y_px) -> tuple[np.ndarray, np.ndarray]:
        """The static scene point seen at image position ``(x_px, y_px)``: the inverse of :meth:`to_image`."""
        ox, oy = self.centre_px
        dx = np.asarray(x_px) - self.shift_x_px - ox
        dy_up = oy - (np.asarray(y_px) - self.shift_y_px)
        c, s = np.cos(self.roll_rad), np.sin(self.roll_rad)
        return ox + c * dx + s * dy_up, oy - (-s * dx + c * dy_up)


@dataclass(frozen=True)
class CameraMotion:
    """The camera's motion: shift (px, image axes, y down) and roll (rad, counter-clockwise as displayed).

    Attributes
    ----------
    shift_x_px, shift_y_px, roll_rad : BandLimited
        The three motions.
    centre_px : (float, float)
        The optical axis in the image, ``(x, y)`` px: the frame's centre.
    """

    shift_x_px: BandLimited
    shift_y_px: BandLimited
    roll_rad: BandLimited
    centre_px: tuple[float, float]

    @property
    def moves(self) -> bool:
        """Whether the camera moves at all."""
        return any(m.amps.any() for m in (self.shift_x_px, self.shift_y_px, self.roll_rad))

    def pose(self, t_s) -> Pose:
        """The camera's pose at the times ``t_s`` (evaluate once, map many points)."""
        return Pose(self.shift_x_px(t_s), self.shift_y_px(t_s), self.roll_rad(t_s), self.centre_px)

    def to_image(self, x_px, y_px, t_s) -> tuple[np.ndarray, np.ndarray]:
        """Image position at ``t_s`` of the static scene point ``(x_px, y_px)`` (broadcast together)."""
        return self.pose(t_s).to_image(x_px, y_px)

    def to_scene(self, x_px, y_px, t_s) -> tuple[np.ndarray, np.ndarray]:
        """The static scene point seen at image position ``(x_px, y_px)`` at ``t_s``: the inverse of :meth:`to_image`."""
        return self.pose(t_s).to_scene(x_px, y_px)

    def reach_px(self, t_s: np.ndarray, radius_px: float) -> float:
        """The largest displacement over the times ``t_s`` of any point within ``radius_px`` of the optical axis."""
        shift = np.hypot(self.shift_x_px(t_s), self.shift_y_px(t_s))
        roll = np.abs(self.roll_rad(t_s))
        return float(np.max(shift + radius_px * roll)) if np.size(t_s) else 0.0


def camera_motion(shift_rms_px: float, shift_band_hz: tuple[float, float], roll_rms_deg: float,
                  roll_band_hz: tuple[float, float], centre_px: tuple[float, float], seed: int) -> CameraMotion:
    """The camera motion of a contest: each of x, y shift of RMS ``shift_rms_px`` and a roll of RMS ``roll_rms_deg``.

    The draws are their own stream of ``seed`` (the same seed, the same motion), independent of the
    sensor noise and the soundtrack.
    """
    rng = np.random.default_rng([int(seed), 0xC1, 0xCA3E])
    return CameraMotion(band_limited(shift_rms_px, shift_band_hz, rng), band_limited(shift_rms_px, shift_band_hz, rng),
                        band_limited(np.radians(roll_rms_deg), roll_band_hz, rng),
                        (float(centre_px[0]), float(centre_px[1])))
