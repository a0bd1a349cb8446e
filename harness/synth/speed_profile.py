"""Exact angle laws for synthetic rotors: a piecewise-linear speed profile plus a once-per-revolution ripple.

The base angle ``theta0(t)`` is the exact integral of a speed that is linear
between knots ``(t_k, omega_k)`` and constant outside them (the first knot's
speed before, the last one's after): a piecewise quadratic, evaluated in
closed form. A once-per-revolution fluctuation (an unbalance, a bent shaft)
is added as

    theta(t) = theta0(t) + A [sin(2 pi theta0(t) + phi) - sin(2 pi theta0(t_first) + phi)]
    A = ripple_rel / (2 pi)

so that the instantaneous speed is ``omega0 (1 + ripple_rel cos(2 pi theta0 + phi))``:
the relative ripple is ``ripple_rel`` at every speed, and vanishes when the rotor
is still; the constant keeps ``theta(t_first) = theta0_rev`` (``t_first`` the first knot's time).
A torque ripple at the driving motor's frequency (``motor_ratio`` pulses per
rotor revolution: a gear ratio times the motor's torque pulses per turn) is a
second such term, ``motor_rel / (2 pi m) [sin(2 pi m theta0 + phi_m) - ...]``, whose
derivative adds ``omega0 motor_rel cos(2 pi m theta0 + phi_m)`` to the speed.
Angles in revolutions, speeds in rev/s (signed, ``docs/conventions.md``).

A hand on a drill's trigger (:func:`trigger_knots`) eases off and squeezes
again: a V-shaped dip of the speed at a given acceleration, added to the knots
(the speed stays piecewise linear, the angle exact).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AngleLaw:
    """A vectorised, exact angle law ``theta_rev(t_s)`` (call the object).

    Parameters
    ----------
    knots : sequence of (t_s, omega_hz)
        Speed knots, ``t_s`` strictly increasing.
    theta0_rev : float
        Angle at ``t = knots[0][0]``.
    ripple_rel : float
        Relative once-per-revolution speed fluctuation.
    ripple_phase_rev : float
        Its phase ``phi / (2 pi)``.
    motor_rel : float
        Relative speed fluctuation at the motor's frequency (``motor_ratio`` times the rotor's).
    motor_ratio : float
        Ripple periods per rotor revolution (> 0).
    motor_phase_rev : float
        Its phase ``phi_m / (2 pi)``.
    """

    knots: tuple[tuple[float, float], ...]
    theta0_rev: float = 0.0
    ripple_rel: float = 0.0
    ripple_phase_rev: float = 0.0
    motor_rel: float = 0.0
    motor_ratio: float = 1.0
    motor_phase_rev: float = 0.0

    def __post_init__(self):
        t = np.array([k[0] for k in self.knots], dtype=float)
        if t.size < 1 or np.any(np.diff(t) <= 0):
            raise ValueError("speed knots need strictly increasing times")

    @property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.array([k[0] for k in self.knots], dtype=float)
        w = np.array([k[1] for k in self.knots], dtype=float)
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))))
        return t, w, cum

    def base_rev(self, t_s) -> np.ndarray:
        """The angle without ripple, ``theta0(t)``: exact integral of the piecewise-linear speed."""
        tk, wk, cum = self._arrays
        t = np.asarray(t_s, dtype=float)
        k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, max(tk.size - 2, 0))
        if tk.size == 1:
            return self.theta0_rev + wk[0] * (t - tk[0])
        t0, w0 = tk[k], wk[k]
        slope = (wk[k + 1] - w0) / (tk[k + 1] - t0)
        dt = t - t0
        inside = self.theta0_rev + cum[k] + w0 * dt + 0.5 * slope * dt * dt
        before = self.theta0_rev + wk[0] * (t - tk[0])
        after = self.theta0_rev + cum[-1] + wk[-1] * (t - tk[-1])
        return np.where(t < tk[0], before, np.where(t > tk[-1], after, inside))

    def base_speed_hz(self, t_s) -> np.ndarray:
        """The speed without ripple, ``omega0(t)`` (piecewise linear, constant outside the knots)."""
        tk, wk, _ = self._arrays
        return np.interp(np.asarray(t_s, dtype=float), tk, wk)

    def _amplitude_rev(self) -> float:
        return self.ripple_rel / (2.0 * np.pi)

    def __call__(self, t_s) -> np.ndarray:
        base = self.base_rev(t_s)
        theta = base
        if self.ripple_rel != 0:
            phase = 2.0 * np.pi * self.ripple_phase_rev
            ripple = np.sin(2.0 * np.pi * base + phase) - np.sin(2.0 * np.pi * self.theta0_rev + phase)
            theta = base + self._amplitude_rev() * ripple
        if self.motor_rel != 0:
            m, phase = self.motor_ratio, 2.0 * np.pi * self.motor_phase_rev
            motor = np.sin(2.0 * np.pi * m * base + phase) - np.sin(2.0 * np.pi * m * self.theta0_rev + phase)
            theta = theta + self.motor_rel / (2.0 * np.pi * m) * motor
        return theta

    def speed_hz(self, t_s) -> np.ndarray:
        """The exact instantaneous speed ``d theta / dt`` in rev/s."""
        base = self.base_rev(t_s)
        w0 = self.base_speed_hz(t_s)
        gain = 1.0 + self.ripple_rel * np.cos(2.0 * np.pi * (base + self.ripple_phase_rev))
        if self.motor_rel != 0:
            gain = gain + self.motor_rel * np.cos(2.0 * np.pi * (self.motor_ratio * base + self.motor_phase_rev))
        return w0 * gain


def drill_knots(still_s: float, set_points_hz: Sequence[float], hold_s: Sequence[float],
                ramp_s: Sequence[float], sag_rel: Sequence[float] | None = None) -> tuple[tuple[float, float], ...]:
    """Speed knots of a drill driven by hand: still, then ramps between held set points.

    Parameters
    ----------
    still_s : float
        Duration of the still start.
    set_points_hz : sequence of float
        Speeds held one after the other (signed).
    hold_s : sequence of float
        How long each set point is held (same length).
    ramp_s : sequence of float
        Duration of the ramp into each set point (same length).
    sag_rel : sequence of float, optional
        Relative drift of each set point while it is held (a hand on a trigger is not steady):
        the speed goes linearly from ``w`` to ``w * (1 + sag)`` over the hold.

    Returns
    -------
    tuple of (t_s, omega_hz)
        Knots starting at ``(0, 0)``.
    """
    sag_rel = [0.0] * len(set_points_hz) if sag_rel is None else sag_rel
    if not len(set_points_hz) == len(hold_s) == len(ramp_s) == len(sag_rel):
        raise ValueError("set_points_hz, hold_s and ramp_s need the same length")
    knots = [(0.0, 0.0), (float(still_s), 0.0)]
    t = float(still_s)
    for w, hold, ramp, sag in zip(set_points_hz, hold_s, ramp_s, sag_rel):
        t += float(ramp)
        knots.append((t, float(w)))
        t += float(hold)
        knots.append((t, float(w) * (1.0 + float(sag))))
    return tuple(knots)


def trigger_knots(knots: Sequence[tuple[float, float]], accel_hz_per_s: float, dip_rel: float, period_s: float,
                  start_s: float, end_s: float) -> tuple[tuple[float, float], ...]:
    """Speed knots with a hand's trigger transients added: a V-shaped dip every ``period_s``.

    At each event time ``t_e = start_s, start_s + period_s, ...`` (before ``end_s``) where the
    fan turns, the speed loses ``dip_rel`` of its value ``w_e = omega(t_e)`` at the acceleration
    ``accel_hz_per_s`` (rev/s^2) and regains it at the same rate: ``|w_e| dip_rel / accel`` s down,
    as long up. The dips are added to the piecewise-linear speed, which stays piecewise linear (the
    angle law stays exact); events whose dips would overlap the next are shortened to
    ``period_s / 2`` each way (the same acceleration, a shallower dip).

    Parameters
    ----------
    knots : sequence of (t_s, omega_hz)
        The speed without transients.
    accel_hz_per_s : float
        Acceleration of the transients (> 0; 0 returns ``knots`` unchanged).
    dip_rel : float
        Relative speed lost at each transient (0..1).
    period_s, start_s, end_s : float
        Time between transients, first one, and the end of the video.

    Returns
    -------
    tuple of (t_s, omega_hz)
    """
    knots = tuple((float(t), float(w)) for t, w in knots)
    if accel_hz_per_s <= 0 or dip_rel <= 0 or period_s <= 0:
        return knots
    tk = np.array([k[0] for k in knots])
    wk = np.array([k[1] for k in knots])
    dips = []  # (t_start, t_bottom, t_end, delta_hz)
    for t_e in np.arange(start_s, end_s, period_s):
        w_e = float(np.interp(t_e, tk, wk))
        half_s = min(abs(w_e) * dip_rel / accel_hz_per_s, 0.5 * period_s)
        if half_s > 0:
            dips.append((t_e, t_e + half_s, t_e + 2 * half_s, -np.sign(w_e) * accel_hz_per_s * half_s))
    if not dips:
        return knots
    times = np.unique(np.concatenate([tk, np.array([d[:3] for d in dips]).ravel()]))
    speed = np.interp(times, tk, wk)
    for t0, t1, t2, delta in dips:
        speed += np.interp(times, [t0, t1, t2], [0.0, delta, 0.0], left=0.0, right=0.0)
    return tuple((float(t), float(w)) for t, w in zip(times, speed))
