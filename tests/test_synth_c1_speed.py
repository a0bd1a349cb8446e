"""The exact angle law of a piecewise-linear speed with a once-per-revolution ripple."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness.synth.speed_profile import AngleLaw, drill_knots

speeds = st.lists(st.floats(-20, 20), min_size=2, max_size=8)


@settings(max_examples=40, deadline=None)
@given(speeds, st.floats(0.0, 0.02), st.floats(0.0, 1.0), st.floats(-3.0, 3.0))
def test_law_is_continuous_and_its_derivative_is_the_speed(w, ripple, phase, theta0):
    knots = tuple((float(k), v) for k, v in enumerate(w))
    law = AngleLaw(knots, theta0_rev=theta0, ripple_rel=ripple, ripple_phase_rev=phase)
    assert law(np.array(0.0)) == pytest.approx(theta0, abs=1e-12)
    tk = np.array([k[0] for k in knots])
    eps = 1e-9
    np.testing.assert_allclose(law(tk - eps), law(tk + eps), atol=1e-7)  # continuous at the knots
    t = np.linspace(-1.0, len(w) + 1.0, 2001)
    h = 1e-6
    fd = (law(t + h) - law(t - h)) / (2 * h)
    np.testing.assert_allclose(fd, law.speed_hz(t), atol=1e-4)


def test_base_angle_matches_the_trapezoid_of_each_segment():
    knots = ((0.0, 0.0), (1.0, 0.0), (2.0, -4.0), (5.0, -4.0), (6.0, -10.0))
    law = AngleLaw(knots)
    # closed form: 0, then -2 over the ramp, -12 over the hold, -7 over the last ramp, then -10 rev/s
    assert law(np.array([1.0, 2.0, 5.0, 6.0, 7.0])) == pytest.approx([0.0, -2.0, -14.0, -21.0, -31.0], abs=1e-12)


def test_drill_knots():
    knots = drill_knots(1.0, (-3.0, -6.0), (2.0, 1.0), (0.5, 0.5), sag_rel=(0.1, 0.0))
    assert knots == ((0.0, 0.0), (1.0, 0.0), (1.5, -3.0), (3.5, pytest.approx(-3.3)), (4.0, -6.0), (5.0, -6.0))
    with pytest.raises(ValueError):
        drill_knots(1.0, (-3.0,), (2.0, 1.0), (0.5,))
    with pytest.raises(ValueError):
        AngleLaw(((1.0, 0.0), (1.0, 2.0)))
