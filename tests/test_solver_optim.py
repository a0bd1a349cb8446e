"""solvers.lib.optim and solvers.lib.filters.moving_mean against the SciPy calls they stand in for in the C2 baseline."""

import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.ndimage
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.lib.filters import moving_mean
from solvers.lib.optim import levenberg_marquardt, minimize_bounded


@settings(max_examples=80, deadline=None)
@given(st.floats(-3, 3), st.floats(0.01, 4), st.floats(-0.5, 1.5), st.sampled_from([1e-5, 2e-5, 1e-3]),
       st.sampled_from(["square", "abs", "bump"]))
def test_the_bounded_minimum_is_scipys(lo, width, where, xatol, shape):
    hi, x_min = lo + width, lo + where * width  # the minimum inside, or beyond a bound (then at the bound)
    f = {"square": lambda x: (x - x_min) ** 2, "abs": lambda x: abs(x - x_min),
         "bump": lambda x: -math.exp(-((x - x_min) / width) ** 2 * 20)}[shape]
    want = scipy.optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    got = minimize_bounded(f, lo, hi, xatol=xatol)
    tol = 2 * (1.5e-8 * abs(got.x) + xatol / 3)  # each is within its tolerance of the minimum
    assert abs(got.x - want.x) <= 2 * tol and lo < got.x < hi
    assert got.n_eval <= want.nfev + 3


def test_a_bounded_search_refuses_empty_bounds():
    with pytest.raises(ValueError, match="lo < hi"):
        minimize_bounded(abs, 1.0, 1.0)


def _damped(t, p):
    f0, decay, amp = p
    e, arg = np.exp(-decay * t), 2 * np.pi * f0 * t
    y = amp * e * np.cos(arg)
    jac = np.column_stack([-amp * e * np.sin(arg) * 2 * np.pi * t, -t * y, e * np.cos(arg)])
    return y, jac


@settings(max_examples=40, deadline=None)
@given(st.floats(1, 8), st.floats(0.1, 3), st.floats(0.5, 3), st.integers(0, 2**32 - 1))
def test_levenberg_marquardt_reaches_least_squares_minimum(f0, decay, amp, seed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2, 300)
    y = _damped(t, (f0, decay, amp))[0] + 0.02 * rng.normal(size=t.size)
    start, scale = np.array([f0 * 1.02, decay * 1.3, amp * 0.8]), np.array([0.1, 0.1, 1.0])
    want = scipy.optimize.least_squares(lambda p: _damped(t, p)[0] - y, start, x_scale=scale,
                                        ftol=1e-14, xtol=1e-14, gtol=1e-14)
    got = levenberg_marquardt(lambda p: (_damped(t, p)[0] - y, _damped(t, p)[1]), start, scale)
    assert got.success
    np.testing.assert_allclose(got.x, want.x, rtol=1e-7)
    assert got.cost <= want.cost * (1 + 1e-9)


def test_levenberg_marquardt_refuses_a_start_that_is_not_finite():
    with pytest.raises(ValueError, match="not finite"):
        levenberg_marquardt(lambda p: (np.array([np.nan]), np.ones((1, 1))), [1.0], [1.0])


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 6), st.integers(1, 40), st.integers(1, 25), st.sampled_from(["constant", "reflect"]),
       st.sampled_from([0, -1]), st.sampled_from([np.float32, np.float64]), st.integers(0, 2**32 - 1))
def test_moving_mean_is_scipys_uniform_filter1d(rows, n, width, mode, axis, dtype, seed):
    y = np.random.default_rng(seed).normal(size=(rows, n)).astype(dtype)
    width = min(width, y.shape[axis])
    got = moving_mean(y, width, axis=axis, mode=mode)
    want = scipy.ndimage.uniform_filter1d(y, width, axis=axis, mode=mode)
    assert got.dtype == want.dtype and got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5 if dtype == np.float32 else 1e-12)


def test_the_c2_baseline_starts_without_scipy():
    """As the C1 baselines' (tests/test_solver_banded.py): scipy.optimize's import is about half a CPU-second."""
    code = "import sys, solvers.c2_unfold; print(sorted({m.split('.')[0] for m in sys.modules} & {'scipy'}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
