"""solvers.lib.savgol against scipy.signal's Savitzky-Golay filter, which it stands in for at a solver's start."""

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.lib import savgol


@settings(max_examples=80, deadline=None)
@given(half=st.integers(0, 12), polyorder=st.integers(0, 5), deriv=st.integers(0, 4),
       delta=st.sampled_from([1.0, 1 / 30, 0.25]), extra=st.integers(0, 40), seed=st.integers(0, 2**31))
def test_savgol_matches_scipy_signal(half, polyorder, deriv, delta, extra, seed):
    window = 2 * half + 1
    polyorder = min(polyorder, window - 1)
    x = np.random.default_rng(seed).normal(size=window + extra) * 5 + np.linspace(0, 3, window + extra) ** 3
    want = scipy.signal.savgol_filter(x, window, polyorder, deriv=deriv, delta=delta)
    got = savgol.savgol_filter(x, window, polyorder, deriv=deriv, delta=delta)
    scale = max(np.abs(want).max(), 1e-12)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(savgol.savgol_coeffs(window, polyorder, deriv, delta),
                               scipy.signal.savgol_coeffs(window, polyorder, deriv=deriv, delta=delta),
                               rtol=0, atol=1e-9 * max(1.0, delta ** -deriv))


def test_savgol_keeps_a_polynomial_of_its_degree_and_differentiates_it():
    t = np.arange(40) / 30.0
    x = 2.0 - 3.0 * t + 0.5 * t**2 + 4.0 * t**3
    np.testing.assert_allclose(savgol.savgol_filter(x, 9, 3), x, atol=1e-10)
    np.testing.assert_allclose(savgol.savgol_filter(x, 9, 3, deriv=1, delta=1 / 30), -3.0 + t + 12.0 * t**2, atol=1e-8)
    np.testing.assert_allclose(savgol.savgol_filter(x, 9, 3, deriv=4, delta=1 / 30), 0.0, atol=1e-12)


@pytest.mark.parametrize("args, match", [((np.ones(10), 4, 2), "odd"), ((np.ones(10), 5, 5), "polyorder"),
                                         ((np.ones(4), 5, 2), "shorter"), ((np.ones((3, 9)), 5, 2), "1-D")])
def test_savgol_refuses_what_it_cannot_filter(args, match):
    with pytest.raises(ValueError, match=match):
        savgol.savgol_filter(*args)


def test_the_baselines_start_without_scipy_signal_interpolate_or_stats():
    """A sandboxed run is a fresh interpreter: what a baseline imports it pays on every video (about a second of
    CPU for scipy.signal, which imports scipy.stats, and as much for scipy.interpolate)."""
    import subprocess
    import sys

    code = ("import sys, solvers.c1_best, solvers.c1_single_frame, solvers.c1_frame_to_frame, solvers.c1_recursive, "
            "solvers.c2_unfold; print(sorted(m for m in ('scipy.signal', 'scipy.interpolate', 'scipy.stats') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
