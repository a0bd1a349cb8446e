"""Symmetric positive definite band systems of half-bandwidth 1 or 2 (tridiagonal, pentadiagonal).

The solves of :func:`scipy.linalg.solveh_banded` and the factor of :func:`scipy.linalg.cholesky_banded`
for the only band matrices the C1 baselines meet (the smoothing spline's Reinsch system, the natural
cubic spline's), without importing :mod:`scipy.linalg`: that import, with the array-API layer SciPy
loads under it, is about a third of a CPU-second at each solver's start (``docs/benchmarks.md``,
"A baseline's start: its imports"), more than the whole C1 analysis of a short video.

The factorisation is ``A = L D L^T`` without pivoting, stable for a symmetric positive definite
``A`` (Golub and Van Loan, Matrix Computations, Sec. 4.3). It runs once down the band, O(m); every
array may carry trailing axes, which broadcast: one matrix and ``k`` right-hand sides, or ``k``
matrices (one per smoothing) and one right-hand side. A 1-D problem runs on Python floats, whose
arithmetic costs a tenth of NumPy's on scalars.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["BandLDL", "ldl", "solve", "solve_ldl"]


class BandLDL(NamedTuple):
    """``A = L D L^T`` of a band matrix: ``d[j] = D[j, j]``, ``l1[j] = L[j + 1, j]``, ``l2[j] = L[j + 2, j]``."""

    d: np.ndarray
    l1: np.ndarray
    l2: np.ndarray


def _rows(a: np.ndarray) -> list:
    """The rows of ``a`` along its first axis: Python floats for a 1-D array, arrays otherwise."""
    return a.tolist() if a.ndim == 1 else list(a)


def _stacked(rows: list, n: int, trailing: tuple) -> np.ndarray:
    """The first ``n`` rows as one ``(n, *trailing)`` array (rows of smaller shapes broadcast)."""
    if not trailing or not n:
        return np.array(rows[:n], dtype=float).reshape((n,) + trailing)
    return np.stack([np.broadcast_to(r, trailing) for r in rows[:n]]).astype(float, copy=False)


def ldl(d0, d1, d2=None) -> BandLDL:
    """``A = L D L^T`` of the symmetric positive definite band matrix with the given diagonals.

    Parameters
    ----------
    d0 : (m, ...) array
        The diagonal, ``A[j, j]``.
    d1 : (m - 1, ...) array
        The first super-diagonal, ``A[j, j + 1]``.
    d2 : (m - 2, ...) array, optional
        The second super-diagonal, ``A[j, j + 2]`` (a tridiagonal matrix without it).

    Returns
    -------
    BandLDL
        Of the shapes of ``d0``, ``d1`` and ``d2`` (the broadcast trailing shape of the three).

    Raises
    ------
    ValueError
        When a pivot is not positive (the matrix is not positive definite, or holds a NaN), as
        ``cholesky_banded``.
    """
    d0, d1 = np.asarray(d0, float), np.asarray(d1, float)
    m = d0.shape[0]
    d2 = np.zeros((max(m - 2, 0),) + d0.shape[1:]) if d2 is None else np.asarray(d2, float)
    if d1.shape[0] != max(m - 1, 0) or d2.shape[0] != max(m - 2, 0):
        raise ValueError(f"band lengths {m}, {d1.shape[0]}, {d2.shape[0]}: want m, m - 1, m - 2")
    trailing = np.broadcast_shapes(d0.shape[1:], d1.shape[1:], d2.shape[1:])
    a0, a1, a2 = _rows(d0), _rows(d1) + [0.0], _rows(d2) + [0.0, 0.0]
    d, l1, l2 = [], [], []
    d_1 = l1_1 = 0.0  # D[j - 1], L[j, j - 1]
    d_2 = l2_2 = 0.0  # D[j - 2], L[j, j - 2]
    l2_1 = 0.0  # L[j + 1, j - 1]
    not_definite = ValueError("the band matrix is not positive definite (a pivot of its LDL^T is not positive)")
    try:
        with np.errstate(divide="raise", invalid="raise"):
            for j in range(m):
                dj = a0[j] - d_1 * l1_1 * l1_1 - d_2 * l2_2 * l2_2
                lj1 = (a1[j] - l2_1 * d_1 * l1_1) / dj
                lj2 = a2[j] / dj
                d.append(dj)
                l1.append(lj1)
                l2.append(lj2)
                d_2, l2_2 = d_1, l2_1
                d_1, l1_1, l2_1 = dj, lj1, lj2
    except (ZeroDivisionError, FloatingPointError):
        raise not_definite from None
    f = BandLDL(_stacked(d, m, trailing), _stacked(l1, max(m - 1, 0), trailing),
                _stacked(l2, max(m - 2, 0), trailing))
    if not np.all(f.d > 0):
        raise not_definite
    return f


def solve_ldl(f: BandLDL, b) -> np.ndarray:
    """``x`` with ``L D L^T x = b``: forward substitution, scaling, back substitution.

    Parameters
    ----------
    f : BandLDL
        From :func:`ldl`.
    b : (m, ...) array
        Right-hand side(s), finite; its trailing axes broadcast with the factor's.

    Raises
    ------
    ValueError
        When ``b`` has not ``m`` rows or holds a NaN or an infinity (as ``solveh_banded``).
    """
    b = np.asarray(b, float)
    m = b.shape[0]
    if m != f.d.shape[0]:
        raise ValueError(f"a right-hand side of {m} rows for a matrix of {f.d.shape[0]}")
    if not np.all(np.isfinite(b)):
        raise ValueError("the right-hand side holds a NaN or an infinity")
    trailing = np.broadcast_shapes(b.shape[1:], f.d.shape[1:])
    d, l1, l2, rhs = _rows(f.d), _rows(f.l1) + [0.0], _rows(f.l2) + [0.0, 0.0], _rows(b)
    z, z_1, z_2 = [], 0.0, 0.0  # z[j - 1], z[j - 2]
    l1_1, l2_2, l2_1 = 0.0, 0.0, 0.0  # L[j, j - 1], L[j, j - 2], L[j + 1, j - 1]
    for j in range(m):
        zj = rhs[j] - l1_1 * z_1 - l2_2 * z_2
        z.append(zj / d[j])
        z_2, z_1 = z_1, zj
        l2_2, l1_1, l2_1 = l2_1, l1[j], l2[j]
    x = [0.0] * m
    x1 = x2 = 0.0  # x[j + 1], x[j + 2]
    for j in range(m - 1, -1, -1):
        xj = z[j] - l1[j] * x1 - l2[j] * x2
        x[j] = xj
        x2, x1 = x1, xj
    return _stacked(x, m, trailing)


def solve(b, d0, d1, d2=None) -> np.ndarray:
    """``x`` with ``A x = b`` for the symmetric positive definite band matrix ``A`` of :func:`ldl`'s diagonals.

    :func:`scipy.linalg.solveh_banded` with ``ab`` in upper form (``ab[-1]`` the diagonal,
    ``ab[-2, 1:]`` the first super-diagonal, ``ab[-3, 2:]`` the second): the same to rounding.
    """
    return solve_ldl(ldl(d0, d1, d2), b)
