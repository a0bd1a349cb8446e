"""Savitzky-Golay smoothing and differentiation in NumPy alone.

The same numbers as :func:`scipy.signal.savgol_coeffs` and :func:`scipy.signal.savgol_filter` with
their default ``mode="interp"`` (to rounding), without importing :mod:`scipy.signal`: that package
pulls in :mod:`scipy.stats` (through its peak finding), about a second of CPU at each solver's start
on a fresh interpreter, which on a short video is more than its decoding. A sandboxed run starts a
new interpreter every time, so the baselines pay it on every video.

A Savitzky-Golay filter of odd ``window`` and degree ``polyorder`` fits, around each sample, the
polynomial of that degree to the ``window`` samples centred on it by least squares and takes its
value (or its ``deriv``-th derivative, scaled by ``delta ** -deriv``) at the centre: a fixed
convolution. Near the ends (``mode="interp"``) the polynomial fitted to the first (last) ``window``
samples is evaluated at each of the first (last) ``window // 2`` samples instead.
"""

from __future__ import annotations

import math

import numpy as np


def _check(window: int, polyorder: int, n: int | None = None) -> None:
    if window % 2 != 1 or window < 1:
        raise ValueError(f"window must be a positive odd number, got {window}")
    if not 0 <= polyorder < window:
        raise ValueError(f"polyorder must be in [0, window), got {polyorder} for window {window}")
    if n is not None and n < window:
        raise ValueError(f"the signal ({n} samples) is shorter than the window ({window})")


def _fit_operator(x: np.ndarray, polyorder: int) -> np.ndarray:
    """The ``(polyorder + 1, len(x))`` least-squares map from samples at abscissae ``x`` to the
    coefficients ``a_0 .. a_p`` of ``sum a_k x**k``."""
    vander = np.vander(x, polyorder + 1, increasing=True)
    return np.linalg.pinv(vander)


def _derivative_basis(t: np.ndarray, polyorder: int, deriv: int) -> np.ndarray:
    """``(len(t), polyorder + 1)``: the ``deriv``-th derivative of each monomial ``x**k`` at each ``t``."""
    powers = np.arange(polyorder + 1)
    scale = np.array([math.factorial(k) / math.factorial(k - deriv) if k >= deriv else 0.0 for k in powers])
    return scale * np.asarray(t, dtype=float)[:, None] ** np.maximum(powers - deriv, 0)


def savgol_coeffs(window: int, polyorder: int, deriv: int = 0, delta: float = 1.0) -> np.ndarray:
    """The convolution weights of a centred Savitzky-Golay filter (as :func:`scipy.signal.savgol_coeffs`
    with ``use="conv"``: ``np.convolve(x, c, mode="valid")`` gives the filtered samples).

    Parameters
    ----------
    window : int
        Odd number of samples.
    polyorder : int
        Degree of the fitted polynomial, below ``window``.
    deriv : int
        Order of the derivative (0: the smoothed value).
    delta : float
        Sample spacing (the derivative's unit).

    Returns
    -------
    (window,) array
    """
    _check(window, polyorder)
    half = window // 2
    if deriv > polyorder:
        return np.zeros(window)
    x = np.arange(-half, half + 1, dtype=float)
    weights = _fit_operator(x, polyorder)[deriv] * math.factorial(deriv) / delta**deriv
    return weights[::-1]


def savgol_derivatives(x: np.ndarray, window: int, polyorder: int, n_derivs: int,
                       delta: float = 1.0) -> list[np.ndarray]:
    """Savitzky-Golay derivatives ``0 .. n_derivs - 1`` of a 1-D signal (each as :func:`savgol_filter`), the
    end polynomials fitted once for all of them.

    Parameters
    ----------
    x : (n,) array
        The signal, ``n >= window``.
    window, polyorder, delta
        As :func:`savgol_coeffs`.
    n_derivs : int
        How many: the smoothed signal, its first derivative, ...

    Returns
    -------
    list of (n,) float arrays
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"savgol_filter takes a 1-D signal, got shape {x.shape}")
    _check(window, polyorder, x.size)
    half = window // 2
    # The polynomials fitted to the first and the last window (coefficients of 1, s, s^2, ... in samples).
    ends = _fit_operator(np.arange(window, dtype=float), polyorder) @ np.stack([x[:window], x[-window:]], axis=1)
    at = np.arange(half, dtype=float)
    out = []
    for deriv in range(n_derivs):
        d = np.empty_like(x)
        d[half:x.size - half] = np.convolve(x, savgol_coeffs(window, polyorder, deriv, delta), mode="valid")
        if half:
            d[:half] = _derivative_basis(at, polyorder, deriv) @ ends[:, 0] / delta**deriv
            d[x.size - half:] = _derivative_basis(at + window - half, polyorder, deriv) @ ends[:, 1] / delta**deriv
        out.append(d)
    return out


def savgol_filter(x: np.ndarray, window: int, polyorder: int, deriv: int = 0, delta: float = 1.0) -> np.ndarray:
    """Savitzky-Golay filtering of a 1-D signal, ends by polynomial fit (:func:`scipy.signal.savgol_filter`
    with ``mode="interp"``, its default).

    Parameters
    ----------
    x : (n,) array
        The signal, ``n >= window``.
    window, polyorder, deriv, delta
        As :func:`savgol_coeffs`.

    Returns
    -------
    (n,) float array
    """
    return savgol_derivatives(x, window, polyorder, deriv + 1, delta)[deriv]
