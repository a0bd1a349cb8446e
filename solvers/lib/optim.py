"""Two small optimisers in NumPy: a bounded scalar minimum and a Levenberg-Marquardt least-squares fit.

They stand in for :func:`scipy.optimize.minimize_scalar` (``method="bounded"``) and
:func:`scipy.optimize.least_squares` in the C2 baseline, which needs nothing more of SciPy:
importing :mod:`scipy.optimize` (with :mod:`scipy.linalg`, :mod:`scipy.sparse` and SciPy's array-API
layer under it) costs about half a CPU-second at every solver's start (``docs/benchmarks.md``,
"A baseline's start: its imports"), more than the C2 analysis of a short video.

- :func:`minimize_bounded` is Brent's method (golden-section search with parabolic interpolation,
  Brent 1973, ch. 5), in the form of Forsythe, Malcolm and Moler's ``fmin`` (1977, Sec. 8.2), with
  SciPy's ``fminbound`` tolerance: ``sqrt(eps) |x| + xatol / 3``.
- :func:`levenberg_marquardt` minimises ``0.5 ||r(p)||^2`` with an analytic Jacobian (Marquardt 1963,
  scaled as More 1978: the step is taken in ``p / x_scale``). It iterates to a relative step of
  ``xtol``: a tighter minimum than ``least_squares``' defaults (cost change 1e-8), so the two differ in
  the digits below the fit's own uncertainty.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

__all__ = ["Bounded", "Fit", "levenberg_marquardt", "minimize_bounded"]

_SQRT_EPS = math.sqrt(np.finfo(float).eps)
_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))


class Bounded(NamedTuple):
    """A bounded scalar minimum: ``x`` and ``fun = f(x)``, ``n_eval`` calls of ``f``."""

    x: float
    fun: float
    n_eval: int


def minimize_bounded(f: Callable[[float], float], lo: float, hi: float, *, xatol: float = 1e-5,
                     max_eval: int = 500) -> Bounded:
    """The minimum of ``f`` on ``[lo, hi]`` (Brent's method; ``f`` need not be differentiable).

    ``f`` is never evaluated at the bounds themselves. For a unimodal ``f`` the minimum is found to
    about ``sqrt(eps) |x| + xatol / 3`` (twice that each side); for another, a local minimum.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    lo, hi : float
        The bounds, ``lo < hi``.
    xatol : float
        Absolute tolerance on ``x``.
    max_eval : int
        At most this many calls of ``f``.
    """
    if not lo < hi:
        raise ValueError(f"bounds {lo}, {hi}: want lo < hi")
    a, b = float(lo), float(hi)
    x = w = v = a + _GOLDEN * (b - a)
    fx = fw = fv = float(f(x))
    d = e = 0.0
    n = 1
    while n < max_eval:
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(x) + xatol / 3.0
        tol2 = 2.0 * tol1
        if abs(x - xm) <= tol2 - 0.5 * (b - a):
            break
        golden = True
        if abs(e) > tol1:  # try the parabola through (v, fv), (w, fw), (x, fx)
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            e_before, e = e, d
            if abs(p) < abs(0.5 * q * e_before) and q * (a - x) < p < q * (b - x):
                d = p / q
                u = x + d
                if u - a < tol2 or b - u < tol2:  # not too near a bound
                    d = tol1 if x < xm else -tol1
                golden = False
        if golden:
            e = (b - x) if x < xm else (a - x)
            d = _GOLDEN * e
        u = x + (d if abs(d) >= tol1 else math.copysign(tol1, d))
        fu = float(f(u))
        n += 1
        if fu <= fx:
            if u < x:
                b = x
            else:
                a = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
    return Bounded(x, fx, n)


class Fit(NamedTuple):
    """A least-squares fit: the parameters ``x``, ``cost = 0.5 ||r(x)||^2``, whether it converged
    (``success``) and in how many iterations (``n_iter``)."""

    x: np.ndarray
    cost: float
    success: bool
    n_iter: int


def levenberg_marquardt(residuals_and_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], x0,
                        x_scale, *, xtol: float = 1e-12, max_iter: int = 200) -> Fit:
    """The ``x`` that minimises ``0.5 ||r(x)||^2`` from ``x0``, by Levenberg-Marquardt steps.

    Each step solves ``(J^T J + lam diag(J^T J)) dx = -J^T r`` in the scaled parameters ``x / x_scale``;
    ``lam`` falls after a step that lowers the cost and rises after one that does not.

    Parameters
    ----------
    residuals_and_jacobian : callable
        ``f(x) -> (r, J)``: the residuals ``(m,)`` and their Jacobian ``(m, n)`` at ``x``.
    x0 : (n,) array
        The start.
    x_scale : (n,) array
        Each parameter's typical size (as ``least_squares``' ``x_scale``).
    xtol : float
        Converged when a step changes no scaled parameter by more than ``xtol`` (relative to its size,
        or absolute below 1).
    max_iter : int
        At most this many steps (then ``success`` is False).

    Raises
    ------
    ValueError
        When the residuals at ``x0`` are not finite.
    """
    scale = np.asarray(x_scale, float)
    s = np.asarray(x0, float) / scale
    r, jac = residuals_and_jacobian(s * scale)
    if not np.all(np.isfinite(r)):
        raise ValueError("the residuals at the start are not finite")
    cost = 0.5 * float(r @ r)
    lam = 1e-3
    for it in range(1, max_iter + 1):
        js = jac * scale
        a = js.T @ js
        g = js.T @ r
        damping = np.diag(np.maximum(np.diag(a), 1e-300))
        while True:
            try:
                step = np.linalg.solve(a + lam * damping, -g)
            except np.linalg.LinAlgError:
                step = None
            if step is not None and np.all(np.isfinite(step)):
                r_new, jac_new = residuals_and_jacobian((s + step) * scale)
                cost_new = 0.5 * float(r_new @ r_new) if np.all(np.isfinite(r_new)) else math.inf
                if cost_new <= cost:
                    break
            lam *= 10.0
            if lam > 1e16:  # no step lowers the cost: at the minimum to rounding
                return Fit(s * scale, cost, True, it)
        s, r, jac, cost = s + step, r_new, jac_new, cost_new
        lam = max(lam * 0.3, 1e-12)
        if np.all(np.abs(step) <= xtol * np.maximum(np.abs(s), 1.0)):
            return Fit(s * scale, cost, True, it)
    return Fit(s * scale, cost, False, max_iter)
