"""Angle law from edge angles, and the reference IAS of each video frame.

The angle law ``u(t)`` (unsigned, rev, increasing) is built run by run:

- inside a run, through the points ``(t_k, u_k)`` by a monotone cubic (PCHIP,
  the default: measured best, ``docs/references.md``), a cubic spline or the
  paper's linear interpolation;
- before a run's first edge and after its last, the rotor is starting or
  stopping: a quadratic through the last four edges gives the speed ``v`` at
  the last edge and the deceleration ``a``; the law goes on at that constant
  deceleration until it halts, ``v^2 / (2 a)`` later. The rotor cannot travel
  the whole stripe ``s`` beyond the edge (it would have made an edge; ``s`` from
  the tape geometry, the odd mark's stripes included), so the halt distance is
  kept within ``[0.05 s, 0.95 s]``. The start is the same in reverse;
  where a run is cut by the end of the recording instead (the next edge is not yet
  overdue: less than 1.5 last intervals have passed), the law goes on at the end speed;
- between runs the rotor is still: ``u`` is constant, the IAS is 0; except across a dropout (a run cut
  where edges were lost), where the angle travelled is known from the tape and a cubic Hermite with the
  speeds of both sides joins the runs.

The frame IAS is ``|u(t_j + lag + T/2) - u(t_j + lag - T/2)| / T``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate


@dataclass
class RunLaw:
    """The angle law of one run.

    ``spacing_rev``: the stripe before the first edge and the one after the last (rev), or one value for both.
    """

    t_s: np.ndarray
    u_rev: np.ndarray
    spacing_rev: float | tuple[float, float]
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
        s_start, s_end = np.broadcast_to(np.asarray(self.spacing_rev, dtype=float), (2,))
        self.v_start, self.a_start = _end_kinematics(t[:4] - t[0], u[:4] - u[0], s_start, start=True)
        self.v_end, self.a_end = _end_kinematics(t[-4:] - t[-1], u[-4:] - u[-1], s_end, start=False)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        out = np.empty_like(x)
        t, u = self.t_s, self.u_rev
        inside = (x >= t[0]) & (x <= t[-1])
        if inside.any():
            out[inside] = self._f(x[inside])
        after, before = x > t[-1], x < t[0]
        out[after] = u[-1] + self._tail(x[after] - t[-1], self.v_end, self.a_end, self.open_end)
        out[before] = u[0] - self._tail(t[0] - x[before], self.v_start, self.a_start, self.open_start)
        return out

    @staticmethod
    def _tail(dt: np.ndarray, v: float, a: float, open_: bool) -> np.ndarray:
        if open_:
            return v * dt
        if v <= 0 or a <= 0:
            return np.zeros_like(dt)
        d = np.minimum(dt, v / a)
        return v * d - 0.5 * a * d ** 2

    def halt_rev(self, start: bool) -> float:
        """Angle travelled between a closed end's halt and its extreme edge."""
        if (self.open_start if start else self.open_end):
            return 0.0
        v, a = (self.v_start, self.a_start) if start else (self.v_end, self.a_end)
        return 0.5 * v * v / a if v > 0 and a > 0 else 0.0

    def total(self) -> float:
        """Angle travelled including the halts at both closed ends."""
        return float(self.u_rev[-1] - self.u_rev[0] + self.halt_rev(True) + self.halt_rev(False))


def _end_kinematics(dt: np.ndarray, du: np.ndarray, spacing: float, start: bool) -> tuple[float, float]:
    """Speed at a run's extreme edge and the deceleration towards the halt beyond it.

    ``dt, du``: the extreme edges relative to the extreme one (at 0). Returns ``(v, a)`` with ``v >= 0`` the
    speed at the extreme edge and ``a > 0`` the constant deceleration (away from the run) that halts the rotor
    within ``[0.05, 0.95]`` edge spacings.
    """
    if dt.size < 2:
        return 0.0, 1.0
    if dt.size >= 3:
        c = np.polyfit(dt, du, 2)  # du = c0 dt^2 + c1 dt + c2
        v, acc = c[1], 2 * c[0]
    else:
        v, acc = du[-1] / dt[-1] if not start else du[1] / dt[1], 0.0
    if v <= 0:
        v = float(np.ptp(du) / max(np.ptp(dt), 1e-12))
    # towards the halt, time runs forward after the end and backward before the start
    decel = -acc if not start else acc
    d_stop = 0.5 * v * v / decel if decel > 0 else np.inf
    d_stop = float(np.clip(d_stop, 0.05 * spacing, 0.95 * spacing))
    return float(v), float(0.5 * v * v / d_stop)


class AngleLaw:
    """The unsigned angle law over a whole recording: runs separated by still spans."""

    def __init__(self, runs: list[RunLaw], joins: list[float | None] | None = None):
        self.runs = runs
        joins = joins if joins is not None else [None] * (len(runs) - 1)
        # boundaries between runs: midpoint of each gap (a still span, or a dropout the runs were cut at)
        self.cuts = [0.5 * (a.t_s[-1] + b.t_s[0]) for a, b in zip(runs[:-1], runs[1:])]
        # offsets so that u is continuous at each boundary: after a halt (still span); across a dropout the
        # angle travelled is known from the tape (``joins``), and a cubic Hermite joins the two runs
        offsets = [runs[0].halt_rev(True) - runs[0].u_rev[0]]
        self.bridges = []
        for a, b, cut, travel in zip(runs[:-1], runs[1:], self.cuts, joins):
            if travel is None:
                at = np.array([cut])
                offsets.append(offsets[-1] + float(a(at)[0]) - float(b(at)[0]))
            else:
                start = a.u_rev[-1] + offsets[-1]
                offsets.append(start + travel - b.u_rev[0])
                self.bridges.append(interpolate.CubicHermiteSpline(
                    [a.t_s[-1], b.t_s[0]], [start, start + travel], [a.v_end, b.v_start]))
        self.offsets = offsets

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        which = np.searchsorted(np.asarray(self.cuts), x, side="right")
        out = np.empty_like(x)
        for r_i, (r, off) in enumerate(zip(self.runs, self.offsets)):
            sel = which == r_i
            if sel.any():
                out[sel] = r(x[sel]) + off
        for bridge in self.bridges:
            lo, hi = bridge.x
            sel = (x > lo) & (x < hi)
            if sel.any():
                out[sel] = bridge(x[sel])
        return out


def frame_ias_hz(law, t_frames_s: np.ndarray, f_fr_hz: float, audio_lag_s: float) -> np.ndarray:
    """``|law(t + lag + T/2) - law(t + lag - T/2)| * f_fr`` for each frame time ``t``."""
    tau = np.asarray(t_frames_s, dtype=float) + audio_lag_s
    half = 0.5 / f_fr_hz
    return np.abs(law(tau + half) - law(tau - half)) * f_fr_hz
