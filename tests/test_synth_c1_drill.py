"""Hand-drill speed of the synthetic C1 fan: trigger transients and a torque ripple at the motor's frequency."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pandas as pd
import pytest
from c1_conditions import baseline_e
from hypothesis import given, settings
from hypothesis import strategies as st
from test_synth_c1 import blade_edge_residuals_rev, decoded_frame

from harness.conventions import mean_speed_over_frames_hz
from harness.synth import c1
from harness.synth.speed_profile import AngleLaw, trigger_knots


def drill(**knobs) -> c1.C1Params:
    """The tiny preset (2 s) with the drill's transients at 50 rev/s^2 and a 5 % ripple at 3 periods a turn."""
    knobs = {"trigger_accel_hz_per_s": 50.0, "trigger_start_s": 1.2, "trigger_period_s": 0.5,
             "motor_ripple_rel": 0.05, "motor_ratio": 3.0, **knobs}
    return dataclasses.replace(c1.params_for("tiny", duration_s=2.0), **knobs)


def test_trigger_transients_dip_at_their_acceleration_and_come_back():
    base = ((0.0, 0.0), (1.0, 0.0), (2.0, -9.0), (6.0, -9.0))
    knots = trigger_knots(base, 50.0, 0.4, 1.0, 2.5, 6.0)
    t = np.array([k[0] for k in knots])
    w = np.array([k[1] for k in knots])
    slopes = np.diff(w) / np.diff(t)
    assert np.max(np.abs(slopes)) == pytest.approx(50.0)
    law = AngleLaw(knots)
    for t_e in (2.5, 3.5, 4.5, 5.5):
        half = 0.4 * 9.0 / 50.0
        assert float(law.base_speed_hz(t_e + half)) == pytest.approx(-9.0 * 0.6)     # the dip's bottom
        assert float(law.base_speed_hz(t_e + 2 * half + 1e-9)) == pytest.approx(-9.0)  # back
    assert trigger_knots(base, 0.0, 0.4, 1.0, 2.5, 6.0) == base
    # at rest nothing happens; overlapping dips are cut to half a period each way (the same acceleration)
    assert trigger_knots(base, 50.0, 0.4, 1.0, 0.2, 0.9) == base
    short = trigger_knots(base, 10.0, 0.9, 0.2, 2.5, 3.0)
    assert np.max(np.abs(np.diff([k[1] for k in short]) / np.diff([k[0] for k in short]))) == pytest.approx(10.0)


@settings(max_examples=30, deadline=None)
@given(rel=st.floats(0.0, 0.3), ratio=st.floats(0.5, 20.0), phase=st.floats(0, 1), ripple=st.floats(0, 0.05),
       accel=st.floats(5.0, 60.0), t=st.floats(0.0, 5.0))
def test_the_speed_is_the_angle_laws_derivative(rel, ratio, phase, ripple, accel, t):
    p = dataclasses.replace(c1.params_for("tiny"), motor_ripple_rel=rel, motor_ratio=ratio, motor_phase_rev=phase,
                            ripple_rel=ripple, trigger_accel_hz_per_s=accel)
    law = c1.angle_law(p)
    h = 1e-6
    numeric = (law(t + h) - law(t - h)) / (2 * h)
    # a knot within h makes the central difference one-sided in part: allow for the speed's kink there
    assert float(law.speed_hz(t)) == pytest.approx(float(numeric), abs=1e-5 + 60.0 * h)


def test_the_ripple_is_at_the_motors_frequency():
    """At a steady speed the speed oscillates motor_ratio times per turn by motor_ripple_rel of it."""
    p = dataclasses.replace(drill(trigger_accel_hz_per_s=0.0, motor_ratio=7.0), speed_knots=((0.0, -8.0),),
                            ripple_rel=0.0)
    law = c1.angle_law(p)
    t = np.arange(0.0, 4.0, 1e-4)
    w = law.speed_hz(t)
    assert (w.max() - w.min()) / 2 == pytest.approx(0.05 * 8.0, rel=1e-3)
    spectrum = np.abs(np.fft.rfft(w - w.mean()))
    f = np.fft.rfftfreq(t.size, 1e-4)
    assert f[np.argmax(spectrum)] == pytest.approx(7.0 * 8.0, abs=0.3)


@pytest.fixture(scope="module")
def drilled(tmp_path_factory):
    out = tmp_path_factory.mktemp("c1_drill")
    p = drill()
    c1.generate(p, seed=2, video_path=out / "C1.mp4", truth_dir=out)
    return p, out


def test_the_truth_is_the_exact_law(drilled):
    """C1_frames.csv: theta at t_j and the frame-mean IAS of the law with its transients and ripple."""
    p, out = drilled
    law = c1.angle_law(p)
    truth = pd.read_csv(out / "C1_frames.csv")
    t = truth.t.to_numpy()
    np.testing.assert_allclose(truth.theta_rev, law(t), atol=1e-11)
    ias = np.abs(mean_speed_over_frames_hz(law, t, p.f_fr_hz))
    np.testing.assert_allclose(truth.ias_hz, ias, atol=1e-8)
    # the frame mean is the integral of the exact speed over the frame period (quadrature of speed_hz)
    T = 1.0 / p.f_fr_hz
    u = (np.arange(2000) + 0.5) / 2000 - 0.5
    quad = np.abs(law.speed_hz(t[:, None] + T * u[None, :]).mean(axis=1))
    np.testing.assert_allclose(truth.ias_hz, quad, atol=1e-5)
    plain = c1.angle_law(dataclasses.replace(p, trigger_accel_hz_per_s=0.0, motor_ripple_rel=0.0))
    assert np.max(np.abs(np.abs(mean_speed_over_frames_hz(plain, t, p.f_fr_hz)) - truth.ias_hz)) > 0.5


def test_decoded_blade_edges_follow_the_drills_law(drilled):
    """In a frame during a transient, blade edges sit where the law with the transient and ripple puts them;
    the law without them misplaces them."""
    p, out = drilled
    j = int(round(1.76 * p.f_fr_hz))                       # 60 ms into the transient at 1.7 s
    gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", j), cv2.COLOR_RGB2GRAY)
    tol = 0.4 / (2 * np.pi * 0.8 * p.rotor_radius_px)
    res = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction)
    assert res.size == 2 * p.n_blades
    assert np.sqrt(np.mean(res ** 2)) < tol
    plain = dataclasses.replace(p, trigger_accel_hz_per_s=0.0, motor_ripple_rel=0.0)
    off = blade_edge_residuals_rev(plain, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction)
    assert np.sqrt(np.mean(off ** 2)) > 3 * tol


@pytest.mark.slow
def test_strong_trigger_transients_break_the_recursive_baseline(tmp_path):
    """A hand's trigger at 50 rev/s^2 (40 % dips every second) on the tiny preset: ``c1_recursive``'s tracking
    filter lags the transients, its E passes 2 % (1e-5 % without them, docs/benchmarks.md)."""
    assert baseline_e("c1_recursive", tmp_path, trigger_accel_hz_per_s=50.0) > 0.02


@pytest.mark.slow
def test_a_strong_low_order_motor_ripple_breaks_the_recursive_baseline(tmp_path):
    """A 20 % ripple at 2 periods a turn (18 Hz at 9 rev/s: aliased between frames) on the tiny preset:
    ``c1_recursive``'s E passes 2 % (8.9 %, docs/benchmarks.md)."""
    assert baseline_e("c1_recursive", tmp_path, motor_ripple_rel=0.2, motor_ratio=2.0) > 0.02
