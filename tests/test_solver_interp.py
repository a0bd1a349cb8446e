"""solvers.lib.interp against scipy.interpolate, whose two curves it stands in for at a solver's start."""

import numpy as np
import pytest
import scipy.interpolate
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.lib import interp

knots = st.integers(2, 30).flatmap(lambda n: st.tuples(
    st.lists(st.floats(0.01, 3.0), min_size=n - 1, max_size=n - 1),
    st.lists(st.floats(-50, 50), min_size=n, max_size=n)))


def _grid(t: np.ndarray) -> np.ndarray:
    """Points inside, on and beyond the knots (by up to a fifth of the span each side)."""
    span = t[-1] - t[0]
    return np.concatenate([np.linspace(t[0] - span / 5, t[-1] + span / 5, 97), t])


@settings(max_examples=80, deadline=None)
@given(knots, st.floats(-5, 5))
def test_natural_cubic_spline_matches_scipy(data, t0):
    steps, y = data
    t = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    y = np.asarray(y)
    x = _grid(t)
    want = scipy.interpolate.CubicSpline(t, y, bc_type="natural")(x)
    np.testing.assert_allclose(interp.natural_cubic_spline(t, y)(x), want, rtol=1e-9,
                               atol=1e-9 * max(1.0, np.abs(want).max()))


@settings(max_examples=80, deadline=None)
@given(knots, st.floats(-5, 5), st.booleans())
def test_pchip_matches_scipy(data, t0, monotone):
    steps, y = data
    t = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    y = np.cumsum(np.abs(y)) if monotone else np.asarray(y)
    x = _grid(t)
    want = scipy.interpolate.PchipInterpolator(t, y, extrapolate=True)(x)
    np.testing.assert_allclose(interp.pchip(t, y)(x), want, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_fewest_knots_give_scipys_spline(n):
    t, y = np.arange(n, dtype=float) ** 1.5, np.array([0.0, 2.0, -1.0, 0.5])[:n]
    x = np.linspace(-1, n + 1, 30)
    np.testing.assert_allclose(interp.natural_cubic_spline(t, y)(x),
                               scipy.interpolate.CubicSpline(t, y, bc_type="natural")(x), atol=1e-12)
    np.testing.assert_allclose(interp.pchip(t, y)(x), scipy.interpolate.PchipInterpolator(t, y)(x), atol=1e-12)


def test_several_curves_on_the_same_knots_are_each_their_own_spline():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 10, 25))
    y = rng.normal(size=(25, 4))
    x = np.linspace(-1, 11, 50)
    np.testing.assert_allclose(interp.natural_cubic_spline(t, y)(x),
                               scipy.interpolate.CubicSpline(t, y, bc_type="natural", axis=0)(x), atol=1e-10)


def test_a_natural_spline_is_exact_on_a_line_and_pchip_keeps_a_step_flat():
    t = np.array([0.0, 0.5, 2.0, 2.2, 5.0])
    np.testing.assert_allclose(interp.natural_cubic_spline(t, 3 - 2 * t)(np.array([-1.0, 1.0, 6.0])), [5, 1, -9])
    step = interp.pchip(t, np.array([0.0, 0.0, 1.0, 1.0, 1.0]))
    assert np.all(np.diff(step(np.linspace(0, 5, 200))) >= -1e-15)


@pytest.mark.parametrize("t, y, match", [([0, 0, 1], [1, 2, 3], "increasing"), ([0], [1], "n >= 2"),
                                         ([0, 1, 2], [1, 2], "shape")])
def test_bad_knots_are_refused(t, y, match):
    with pytest.raises(ValueError, match=match):
        interp.natural_cubic_spline(np.asarray(t, float), np.asarray(y, float))
