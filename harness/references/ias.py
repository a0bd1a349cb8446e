"""Angle law from edge angles, and the reference IAS of each video frame.

The angle law ``u(t)`` (unsigned, rev, increasing) is built run by run:

- inside a run, through the points ``(t_k, u_k)`` by a monotone cubic (PCHIP,
  the default: measured best, ``docs/references.md``), a cubic spline or the
  paper's linear interpolation;
- before a run's first edge and after its last, the rotor is starting or
  stopping: it moves less than one edge spacing ``s`` before the next edge it
  never reaches, so the law glides to a halt with ``u = u_L + v_L tau (1 - exp(-dt / tau))``,
  ``tau = s / (2 v_L)`` (continuous speed, half a spacing travelled);
  where a run is cut by the end of the recording instead, the law goes on at the end speed;
- between runs the rotor is still: ``u`` is constant, the IAS is 0.

The frame IAS is ``|u(t_j + lag + T/2) - u(t_j + lag - T/2)| / T``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate

INTERPOLATIONS = ("pchip", "cubic", "linear")


@dataclass
class RunLaw:
    """The angle law of one run."""

    t_s: np.ndarray
    u_rev: np.ndarray
    spacing_rev: float
    open_start: bool   # the run is cut by the start of the recording (no halt before it)
    open_end: bool
    interp: str

    def __post_init__(self):
        t, u = self.t_s, self.u_rev
        if t.size >= 3 and self.interp == "pchip":
            self._f = interpolate.PchipInterpolator(t, u, extrapolate=False)
        elif t.size >= 4 and self.interp == "cubic":
            self._f = interpolate.CubicSpline(t, u, extrapolate=False)
        else:
            self._f = lambda x: np.interp(x, t, u)
        if t.size >= 2:
            self.v_start = (u[1] - u[0]) / (t[1] - t[0])
            self.v_end = (u[-1] - u[-2]) / (t[-1] - t[-2])
        else:
            self.v_start = self.v_end = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        t, u = self.t_s, self.u_rev
        inside = (x >= t[0]) & (x <= t[-1])
        if inside.any():
            out[inside] = self._f(x[inside])
        after, before = x > t[-1], x < t[0]
        out[after] = u[-1] + self._tail(x[after] - t[-1], self.v_end, self.open_end)
        out[before] = u[0] - self._tail(t[0] - x[before], self.v_start, self.open_start)
        return out

    def _tail(self, dt: np.ndarray, v: float, open_: bool) -> np.ndarray:
        if open_:
            return v * dt
        if v <= 0:
            return np.zeros_like(dt)
        tau = self.spacing_rev / (2.0 * v)
        return v * tau * -np.expm1(-dt / tau)

    def total(self) -> float:
        """Angle travelled including the halts at both closed ends."""
        return float(self.u_rev[-1] - self.u_rev[0]
                     + (0 if self.open_end else 0.5 * self.spacing_rev)
                     + (0 if self.open_start else 0.5 * self.spacing_rev))


class AngleLaw:
    """The unsigned angle law over a whole recording: runs separated by still spans."""

    def __init__(self, runs: list[RunLaw]):
        self.runs = runs
        # offsets so that u is continuous: each run starts where the previous one's halt ended
        offsets, acc = [], 0.0
        for r in runs:
            head = 0.0 if r.open_start else 0.5 * r.spacing_rev
            offsets.append(acc + head - r.u_rev[0])
            acc += r.total()
        self.offsets = offsets
        # boundaries between runs: midpoint of each still gap
        self.cuts = [0.5 * (a.t_s[-1] + b.t_s[0]) for a, b in zip(runs[:-1], runs[1:])]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        which = np.searchsorted(np.asarray(self.cuts), x, side="right")
        out = np.empty_like(x)
        for r_i, (r, off) in enumerate(zip(self.runs, self.offsets)):
            sel = which == r_i
            if sel.any():
                out[sel] = r(x[sel]) + off
        return out


def frame_ias_hz(law, t_frames_s: np.ndarray, f_fr_hz: float, audio_lag_s: float) -> np.ndarray:
    """``|law(t + lag + T/2) - law(t + lag - T/2)| * f_fr`` for each frame time ``t``."""
    tau = np.asarray(t_frames_s, dtype=float) + audio_lag_s
    half = 0.5 / f_fr_hz
    return np.abs(law(tau + half) - law(tau - half)) * f_fr_hz
