"""Natural cubic splines and PCHIP interpolation in NumPy.

The same curves as :class:`scipy.interpolate.CubicSpline` with ``bc_type="natural"`` and
:class:`scipy.interpolate.PchipInterpolator` (to rounding), extrapolation included: each end
interval's cubic goes on beyond its knot, as SciPy's do by default. They stand in for SciPy's at a
solver's start: :mod:`scipy.interpolate` imports :mod:`scipy.optimize` and :mod:`scipy.spatial`, about
a second of CPU on each fresh interpreter, i.e. on every sandboxed run, where the baselines only ever
evaluate these two curves.

Both return a :class:`PiecewiseCubic`: per interval ``[t_i, t_{i+1}]`` the cubic
``y_i + d_i s + c2_i s^2 + c3_i s^3`` in ``s = x - t_i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solvers.lib import banded


@dataclass(frozen=True)
class PiecewiseCubic:
    """A piecewise cubic on knots ``t``; calling it evaluates it (the end cubics extrapolate).

    Attributes
    ----------
    t : (n,) array
        Strictly increasing knots.
    coeffs : (4, n - 1, ...) array
        Per interval, the coefficients of ``1, s, s^2, s^3`` in ``s = x - t_i``; trailing axes are the
        values' own (several curves on the same knots).
    """

    t: np.ndarray
    coeffs: np.ndarray

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        i = np.clip(np.searchsorted(self.t, x, side="right") - 1, 0, self.t.size - 2)
        s = (x - self.t[i]).reshape(x.shape + (1,) * (self.coeffs.ndim - 2))
        c0, c1, c2, c3 = (c[i] for c in self.coeffs)
        return c0 + s * (c1 + s * (c2 + s * c3))


def _knots(t, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.size < 2 or y.shape[:1] != t.shape:
        raise ValueError(f"need n >= 2 knots and values of shape (n, ...), got {t.shape} and {y.shape}")
    h = np.diff(t)
    if not np.all(h > 0):
        raise ValueError("the knots must be strictly increasing")
    return t, y, h


def _hermite(t: np.ndarray, y: np.ndarray, h: np.ndarray, slope: np.ndarray) -> PiecewiseCubic:
    """The cubic Hermite interpolant of values ``y`` and derivatives ``slope`` at the knots ``t``."""
    hh = h.reshape(h.shape + (1,) * (y.ndim - 1))
    m = np.diff(y, axis=0) / hh
    c2 = (3 * m - 2 * slope[:-1] - slope[1:]) / hh
    c3 = (slope[:-1] + slope[1:] - 2 * m) / hh**2
    return PiecewiseCubic(t, np.stack([y[:-1], slope[:-1], c2, c3]))


def natural_cubic_spline(t, y) -> PiecewiseCubic:
    """The interpolating cubic spline of ``(t, y)`` with zero second derivative at both ends.

    ``y`` may be ``(n,)`` or ``(n, k)`` (``k`` curves on the same knots, as ``CubicSpline(..., axis=0)``).
    The second derivatives ``M`` at the knots solve the symmetric tridiagonal system
    ``h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (m_i - m_{i-1})`` (``m`` the chords'
    slopes), ``M_0 = M_{n-1} = 0``.
    """
    t, y, h = _knots(t, y)
    hh = h.reshape(h.shape + (1,) * (y.ndim - 1))
    m = np.diff(y, axis=0) / hh
    second = np.zeros_like(y)
    if t.size >= 3:
        second[1:-1] = banded.solve(6 * np.diff(m, axis=0), 2 * (h[:-1] + h[1:]), h[1:-1])
    slope = np.empty_like(y)
    slope[:-1] = m - hh * (2 * second[:-1] + second[1:]) / 6
    slope[-1] = m[-1] + hh[-1] * (second[-2] + 2 * second[-1]) / 6
    return _hermite(t, y, h, slope)


def pchip(t, y) -> PiecewiseCubic:
    """The monotone piecewise cubic Hermite interpolant of ``(t, y)`` (Fritsch and Carlson; SciPy's
    :class:`~scipy.interpolate.PchipInterpolator`, its end derivatives included), ``y`` of shape ``(n,)``.

    Interior derivatives are 0 where the neighbouring chords' slopes differ in sign or one is zero, else
    their weighted harmonic mean (weights ``2 h_k + h_{k-1}`` and ``h_k + 2 h_{k-1}``); at each end the
    three-point estimate, set to 0 when its sign differs from the end chord's and limited to three times
    that chord's slope when the first two chords differ in sign.
    """
    t, y, h = _knots(t, y)
    if y.ndim != 1:
        raise ValueError(f"pchip takes values of shape (n,), got {y.shape}")
    m = np.diff(y) / h
    if t.size == 2:
        return _hermite(t, y, h, np.array([m[0], m[0]]))
    slope = np.zeros_like(y)
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    same = (np.sign(m[1:]) == np.sign(m[:-1])) & (m[1:] != 0) & (m[:-1] != 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / m[:-1] + w2 / m[1:])
    slope[1:-1] = np.where(same, harmonic, 0.0)
    slope[0] = _pchip_end(h[0], h[1], m[0], m[1])
    slope[-1] = _pchip_end(h[-1], h[-2], m[-1], m[-2])
    return _hermite(t, y, h, slope)


def _pchip_end(h0: float, h1: float, m0: float, m1: float) -> float:
    """The end derivative of a PCHIP: a one-sided three-point estimate, kept monotone."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3 * m0):
        return 3 * m0
    return float(d)
