"""solvers.lib.banded and solvers.lib.filters against the SciPy calls they stand in for in the C1 baselines."""

import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg
import scipy.ndimage
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.lib import banded
from solvers.lib.filters import moving_mean, running_median


def _spd_bands(rng: np.random.Generator, m: int, penta: bool, k: int | None = None):
    """Diagonals of a random diagonally dominant (so positive definite) band matrix; ``k`` of them stacked."""
    shape = (m,) if k is None else (m, k)
    d1 = rng.normal(size=(m - 1,) + shape[1:])
    d2 = rng.normal(size=(max(m - 2, 0),) + shape[1:]) if penta else np.zeros((max(m - 2, 0),) + shape[1:])
    row_sum = np.zeros(shape)  # each row's off-diagonal magnitudes: |A[j, j +- 1]| and |A[j, j +- 2]|
    row_sum[:-1] += np.abs(d1)
    row_sum[1:] += np.abs(d1)
    row_sum[:-2] += np.abs(d2)
    row_sum[2:] += np.abs(d2)
    return row_sum + rng.uniform(0.1, 3.0, size=shape), d1, (d2 if penta else None)


def _upper_form(d0, d1, d2) -> np.ndarray:
    ab = np.zeros((2 if d2 is None else 3, d0.size))
    ab[-1], ab[-2, 1:] = d0, d1
    if d2 is not None:
        ab[0, 2:] = d2
    return ab


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 40), st.booleans(), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_solve_matches_scipys_solveh_banded(m, penta, n_rhs, seed):
    rng = np.random.default_rng(seed)
    d0, d1, d2 = _spd_bands(rng, m, penta)
    b = rng.normal(size=(m,) if n_rhs == 0 else (m, n_rhs))
    ab = _upper_form(d0, d1, d2)
    want = scipy.linalg.solveh_banded(ab, b) if m > 1 else b / d0[0]
    np.testing.assert_allclose(banded.solve(b, d0, d1, d2), want, rtol=1e-10, atol=1e-12)
    assert banded.solve(b, d0, d1, d2).shape == b.shape


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 40), st.booleans(), st.integers(0, 2**32 - 1))
def test_the_factor_is_scipys_cholesky_and_many_matrices_solve_at_once(m, penta, seed):
    rng = np.random.default_rng(seed)
    d0, d1, d2 = _spd_bands(rng, m, penta, k=4)
    b = rng.normal(size=m)
    f = banded.ldl(d0, d1, d2)
    x = banded.solve_ldl(f, b)
    for i in range(4):
        column = (d0[:, i], d1[:, i], None if d2 is None else d2[:, i])
        u = scipy.linalg.cholesky_banded(_upper_form(*column))  # A = U^T U: U[j, j] = sqrt(D[j])
        np.testing.assert_allclose(u[-1] ** 2, f.d[:, i], rtol=1e-10)
        np.testing.assert_allclose(u[-2, 1:] / u[-1, :-1], f.l1[:, i], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(x[:, i], scipy.linalg.solveh_banded(_upper_form(*column), b), rtol=1e-10,
                                   atol=1e-12)


def test_a_matrix_that_is_not_positive_definite_is_refused():
    with pytest.raises(ValueError, match="not positive definite"):
        banded.solve(np.ones(3), np.array([1.0, 1.0, 1.0]), np.array([2.0, 0.0]))
    with pytest.raises(ValueError, match="not positive definite"):
        banded.solve(np.ones(2), np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="band lengths"):
        banded.solve(np.ones(3), np.ones(3), np.ones(3))


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=60), st.integers(1, 35))
def test_running_filters_match_scipy_ndimage_nearest(values, width):
    x = np.asarray(values)
    width = min(width, x.size)
    np.testing.assert_array_equal(running_median(x, width), scipy.ndimage.median_filter(x, size=width,
                                                                                        mode="nearest"))
    np.testing.assert_allclose(moving_mean(x, width, mode="nearest"), scipy.ndimage.uniform_filter1d(x, width, mode="nearest"),
                               rtol=1e-12, atol=1e-9)


def test_the_c1_baselines_start_without_scipy():
    """A sandboxed run is a fresh interpreter: SciPy's import (its array-API layer and scipy.linalg or
    scipy.ndimage, about a third of a CPU-second) would be paid on every video, more than a short one's analysis."""
    for solver in ("c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive"):
        code = f"import sys, solvers.{solver}; print(sorted({{m.split('.')[0] for m in sys.modules}} & {{'scipy'}}))"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        assert out.stdout.strip() == "[]", solver


def test_a_right_hand_side_of_the_wrong_length_or_not_finite_is_refused():
    d0, d1 = np.full(3, 4.0), np.ones(2)
    for b, match in ((np.ones(2), "2 rows for a matrix of 3"), (np.ones(4), "4 rows"),
                     (np.array([1.0, np.nan, 1.0]), "NaN"), (np.array([1.0, np.inf, 1.0]), "NaN or an infinity")):
        with pytest.raises(ValueError, match=match):
            banded.solve(b, d0, d1)
    with pytest.raises(ValueError, match="not positive definite"):
        banded.solve(np.ones(3), np.array([4.0, np.nan, 4.0]), d1)
