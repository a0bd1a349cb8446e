"""The cantilever beam of C2: its second bending mode shape and a lightly damped modal response.

Each bending mode ``m`` of the beam is a single-degree-of-freedom oscillator

    q_m'' + 2 zeta_m omega_m q_m' + omega_m^2 q_m = u(t),     omega_m = 2 pi f_m,

driven by the shaker force ``u(t) = cos(2 pi phase(t))`` (paper, Sec. 4.1). The
response is computed on a uniform grid by the *exact* discretisation of the
ODE for a force that is linear between grid samples (first-order hold), with
the complex modal coordinate ``z' = lambda z + u``, ``lambda = -zeta omega + i
omega_d``, ``q = Im(z) / omega_d``, ``q' = Im(lambda z) / omega_d``. Between grid
samples ``q`` is the cubic Hermite interpolant of ``(q, q')``, whose error is
``(omega h)^4 / 384`` of the amplitude (1e-8 at 24 kHz for 60 Hz).

The response is normalised by the steady-state resonant amplitude ``1 / (2
zeta omega^2)``: ``q_hat = 1`` is the amplitude at resonance once settled, so
that a view's gain in pixels is directly its resonant amplitude.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: beta L of the cantilever's second bending mode (root of 1 + cos(bL) cosh(bL) = 0).
BETA_L_MODE2 = 4.694091132974175


def _sigma(beta_l: float) -> float:
    return (np.cosh(beta_l) + np.cos(beta_l)) / (np.sinh(beta_l) + np.sin(beta_l))


def _raw_shape(xi: np.ndarray, beta_l: float) -> np.ndarray:
    b = beta_l * xi
    return np.cosh(b) - np.cos(b) - _sigma(beta_l) * (np.sinh(b) - np.sin(b))


def _raw_slope(xi: np.ndarray, beta_l: float) -> np.ndarray:
    b = beta_l * xi
    return beta_l * (np.sinh(b) + np.sin(b) - _sigma(beta_l) * (np.cosh(b) - np.cos(b)))


def mode_shape(xi: np.ndarray, beta_l: float = BETA_L_MODE2) -> np.ndarray:
    """Cantilever bending mode shape, clamped at ``xi = 0``, free at ``xi = 1``, normalised to +1 at the tip.

    ``phi(xi) = cosh(b xi) - cos(b xi) - sigma (sinh(b xi) - sin(b xi))``,
    ``sigma = (cosh b + cos b) / (sinh b + sin b)``, ``b = beta L``, divided by
    ``phi(1)``. The tip is the point of maximum deflection (``|phi| <= 1``); the
    second mode has one node, at ``xi = 0.7834``.

    Parameters
    ----------
    xi : ndarray
        Position along the beam, 0 at the clamp, 1 at the tip.
    beta_l : float
        ``beta L`` of the mode (4.694 for the second one).

    Returns
    -------
    ndarray
        ``phi(xi)`` (the formula, also outside ``[0, 1]``: callers mask).
    """
    return _raw_shape(np.asarray(xi, dtype=float), beta_l) / _raw_shape(np.array(1.0), beta_l)


def mode_slope(xi: np.ndarray, beta_l: float = BETA_L_MODE2) -> np.ndarray:
    """``d phi / d xi`` of :func:`mode_shape` (same normalisation)."""
    return _raw_slope(np.asarray(xi, dtype=float), beta_l) / _raw_shape(np.array(1.0), beta_l)


def steady_state(f_hz: float, zeta: float, forcing_hz: float, phase0_cycles: float = 0.0) -> complex:
    """Complex modal coordinate ``z`` of the settled response to ``cos(2 pi (forcing t) + phase0)`` at ``t = 0``.

    ``u = (e^{i a} + e^{-i a}) / 2`` with ``a = 2 pi phase``, so the particular
    solution of ``z' = lambda z + u`` is ``(e^{i a} / (i W - lambda) +
    e^{-i a} / (-i W - lambda)) / 2``, ``W = 2 pi forcing_hz``.
    """
    lam = _pole(f_hz, zeta)
    w = 2.0 * np.pi * forcing_hz
    a = 2.0 * np.pi * phase0_cycles
    return 0.5 * (np.exp(1j * a) / (1j * w - lam) + np.exp(-1j * a) / (-1j * w - lam))


def _pole(f_hz: float, zeta: float) -> complex:
    omega = 2.0 * np.pi * f_hz
    return complex(-zeta * omega, omega * np.sqrt(1.0 - zeta * zeta))


class ModalResponse:
    """Normalised response ``q_hat(t)`` of one mode to ``cos(2 pi phase(t))``, exact on a grid, Hermite between.

    Parameters
    ----------
    f_hz, zeta : float
        Natural frequency and damping ratio of the mode.
    phase_cycles : callable
        Shaker phase law ``phase(t_s) -> cycles`` (vectorised, defined for ``t < 0`` too).
    t_start_s, t_stop_s : float
        Time span to integrate; the beam is settled at ``t_start_s`` on the
        shaker's frequency there (the generator ran before the recording).
    rate_hz : float
        Integration grid rate.
    forcing_hz_at_start : float
        Shaker frequency at ``t_start_s`` (for the settled initial state).
    """

    def __init__(self, f_hz: float, zeta: float, phase_cycles: Callable[[np.ndarray], np.ndarray],
                 t_start_s: float, t_stop_s: float, rate_hz: float, forcing_hz_at_start: float):
        if not 0.0 < zeta < 1.0:
            raise ValueError(f"damping ratio must be in (0, 1), not {zeta}")
        self.f_hz, self.zeta, self.rate_hz, self.t_start_s = float(f_hz), float(zeta), float(rate_hz), float(t_start_s)
        n = int(np.ceil((t_stop_s - t_start_s) * rate_hz)) + 2
        t = t_start_s + np.arange(n) / rate_hz
        u = np.cos(2.0 * np.pi * phase_cycles(t))
        lam = _pole(f_hz, zeta)
        h = 1.0 / rate_hz
        e = np.exp(lam * h)
        i0 = (e - 1.0) / lam
        i1 = (e - 1.0) / lam**2 - h / lam  # integral of e^{lambda (h - s)} s ds over [0, h]
        b = np.array([i1 / h, i0 - i1 / h])
        z0 = steady_state(f_hz, zeta, forcing_hz_at_start, float(phase_cycles(np.array(t_start_s))))
        zi = np.array([z0 - b[0] * u[0]])  # filter state such that z[0] = z0
        from scipy import signal  # here: importing the synthesis (its presets, a sweep's knobs) need not pay for scipy

        z, _ = signal.lfilter(b, np.array([1.0, -e]), u.astype(complex), zi=zi)
        omega_d = lam.imag
        norm = 2.0 * zeta * (2.0 * np.pi * f_hz) ** 2  # 1 / steady resonant amplitude
        self._q = z.imag * (norm / omega_d)
        self._dq = (lam * z).imag * (norm / omega_d)

    def max_abs(self) -> tuple[float, float]:
        """Largest ``|q_hat|`` and ``|q_hat'|`` (1/s) on the grid (the Hermite interpolant overshoots by < 1e-7)."""
        return float(np.abs(self._q).max()), float(np.abs(self._dq).max())

    def __call__(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q_hat(t), q_hat'(t))`` at times ``t_s`` (any shape), ``q_hat'`` in 1/s."""
        cells = self._cells(t_s)
        s, s2, s3, q0, d0, q1, d1, h = cells
        q = _hermite_value(*cells[:7])
        dq = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * d0 + (-6 * s2 + 6 * s) * q1 + (3 * s2 - 2 * s) * d1) / h
        return q, dq

    def displacement(self, t_s: np.ndarray) -> np.ndarray:
        """``q_hat(t)`` alone (the first of :meth:`__call__`'s pair, the same values), for the renderer."""
        return _hermite_value(*self._cells(t_s)[:7])

    def _cells(self, t_s: np.ndarray) -> tuple:
        """The Hermite cell of each time: its fraction ``s`` (and ``s^2``, ``s^3``), the end values and scaled
        slopes ``q0, d0, q1, d1``, and the grid step ``h``."""
        t_s = np.asarray(t_s, dtype=float)
        pos = (t_s - self.t_start_s) * self.rate_hz
        k = np.floor(pos).astype(np.int64)
        if k.size and (k.min() < 0 or k.max() >= len(self._q) - 1):
            raise ValueError("time outside the integrated span")
        s = pos - k
        h = 1.0 / self.rate_hz
        q0, q1 = self._q[k], self._q[k + 1]
        d0, d1 = self._dq[k] * h, self._dq[k + 1] * h
        return s, s * s, s * s * s, q0, d0, q1, d1, h


def _hermite_value(s, s2, s3, q0, d0, q1, d1):
    """The cubic Hermite interpolant at fraction ``s`` of a cell (``s2``, ``s3`` its powers) with end values
    ``q0, q1`` and slopes times the step ``d0, d1``."""
    return (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * d0 + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * d1
