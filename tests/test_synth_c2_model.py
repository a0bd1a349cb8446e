"""C2 synthesis, pure parts: shaker phase, mode shape, modal response, coverage, presets (no video)."""

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from harness.synth import beam, c2


def test_mode_shape_is_the_cantilever_second_mode():
    xi = np.linspace(0.0, 1.0, 200001)
    phi = beam.mode_shape(xi)
    assert phi[0] == pytest.approx(0.0, abs=1e-12)           # clamped: no deflection...
    assert beam.mode_slope(np.array(0.0)) == pytest.approx(0.0, abs=1e-12)  # ...and no slope
    assert phi[-1] == pytest.approx(1.0) and np.abs(phi).max() == pytest.approx(1.0)  # tip = max deflection
    interior = np.flatnonzero(np.diff(np.sign(phi[1:])) != 0)
    assert len(interior) == 1 and xi[1:][interior[0]] == pytest.approx(0.7834, abs=2e-4)  # one node
    # free end: no moment, no shear (phi'' and phi''' vanish at the tip), by finite differences of the slope
    h = 1e-4
    d2 = (beam.mode_slope(np.array(1.0)) - beam.mode_slope(np.array(1.0 - h))) / h
    assert abs(d2) < 1e-2 * beam.BETA_L_MODE2 ** 2
    assert 1 + np.cos(beam.BETA_L_MODE2) * np.cosh(beam.BETA_L_MODE2) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow
def test_modal_response_matches_a_reference_integrator_through_a_frequency_step():
    f0, zeta = 58.6, 0.005
    knots = ((0.0, 60.0), (0.3, 60.0), (0.3, 58.6), (1.0, 57.0))  # a jump then a sweep
    p = dataclasses.replace(c2.params_for("tiny"), shaker_knots=knots)
    phase = c2.shaker_phase(p)
    m = beam.ModalResponse(f0, zeta, phase, -0.2, 1.3, 24000.0, 60.0)
    w = 2 * np.pi * f0
    norm = 2 * zeta * w * w
    q0, dq0 = m(np.array(-0.2))
    sol = solve_ivp(lambda t, y: [y[1], np.cos(2 * np.pi * phase(t)) - 2 * zeta * w * y[1] - w * w * y[0]],
                    (-0.2, 1.3), [q0 / norm, dq0 / norm], method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
    t = np.linspace(-0.19, 1.29, 4001)
    q, dq = m(t)
    ref = sol.sol(t) * norm
    assert np.abs(q - ref[0]).max() < 1e-4
    assert np.abs(dq - ref[1]).max() / w < 1e-4
    # settled at the start on 60 Hz: constant amplitude |H(60)| before the jump
    r = 60.0 / f0
    expected = 2 * zeta / np.hypot(1 - r * r, 2 * zeta * r)
    before = (t > -0.19) & (t < 0.3)
    assert np.hypot(q[before], dq[before] / (2 * np.pi * 60)).max() == pytest.approx(expected, rel=1e-3)


def test_normalised_response_is_one_at_resonance_once_settled():
    p = dataclasses.replace(c2.params_for("tiny"), shaker_knots=((0.0, 55.0),))
    m = beam.ModalResponse(55.0, 0.006, c2.shaker_phase(p), 0.0, 6.0, 24000.0, 30.0)  # starts off-tune, settles
    t = np.linspace(5.0, 5.9, 3000)
    q, dq = m(t)
    assert np.hypot(q, dq / (2 * np.pi * 55.0)).mean() == pytest.approx(1.0, rel=2e-3)


@settings(max_examples=30, deadline=None)
@given(t=st.floats(-1.0, 16.0))
def test_shaker_phase_derivative_is_the_frequency(t):
    p = c2.params_for("tiny")
    phase = c2.shaker_phase(p)
    h = 1e-6
    knots = np.array([k[0] for k in p.shaker_knots])
    if np.min(np.abs(knots - t)) < 2 * h:
        return
    f = (phase(np.array(t + h)) - phase(np.array(t - h))) / (2 * h)
    assert f == pytest.approx(float(c2.shaker_frequency_hz(p, t)), abs=1e-5)


def test_shaker_phase_is_continuous_across_knots_and_jumps():
    p = dataclasses.replace(c2.params_for("tiny"), shaker_knots=((0.0, 60.0), (1.0, 60.0), (1.0, 55.0), (2.0, 57.0)))
    phase = c2.shaker_phase(p)
    assert phase(np.array(0.0)) == 0.0
    for tk in (1.0, 2.0):
        assert phase(np.array(tk - 1e-9)) == pytest.approx(phase(np.array(tk + 1e-9)), abs=1e-6)
    assert phase(np.array(1.0)) == pytest.approx(60.0)
    assert phase(np.array(2.0)) == pytest.approx(60.0 + 56.0)
    assert phase(np.array(-0.5)) == pytest.approx(-30.0)  # the generator ran before the recording
    assert c2.shaker_frequency_hz(p, 1.0) == 55.0 and c2.shaker_frequency_hz(p, 3.0) == 57.0


@pytest.mark.parametrize("preset,scale,size", [("survishno2019", None, (1080, 1920)), ("survishno2019", 0.5, (540, 960)),
                                               ("tiny", None, (130, 230))])
def test_presets(preset, scale, size):
    p = c2.params_for(preset, scale=scale)
    assert (p.width_px, p.height_px) == size
    assert p.width_px / p.f_sh_hz * p.f_fr_hz == pytest.approx(0.923)  # the scan lasts 0.923 of a frame period
    assert p.scan_direction == "rtl" and p.f_fr_hz == 30.0 and p.audio_lag_s == 0.127
    t = np.arange(p.n_frames) / p.f_fr_hz
    f = c2.frame_frequencies_hz(p, t)
    assert np.abs(f[t < 1.5] - 60.0).max() < 1e-9           # the still start at 2 f_fr
    assert f.max() < 60.0 + 1e-9 and f.min() < p.mode_shadow_hz < p.mode_direct_hz < 60.0  # passes both resonances
    assert np.all(np.abs(f - 2 * p.f_fr_hz) < 0.5 * p.f_fr_hz)   # aliased frequency stays small
    json.dumps(dataclasses.asdict(p))
    if preset == "survishno2019":
        assert p.duration_s == 50.0 and (scale is not None or round(p.f_sh_hz) == 35103)
        m = c2.C2Model(p)
        tab = c2.truth_table(p, m)
        t_peak_d = tab["t"][np.argmax(tab["amp_direct_px"])]
        t_peak_s = tab["t"][np.argmax(tab["amp_shadow_px"])]
        assert 11.0 < t_peak_d < 16.0 and 40.0 < t_peak_s < 45.0  # Fig. 13 left: 13 s and 42 s
        assert 0.8 * p.amp_direct_px < tab["amp_direct_px"].max() < 1.1 * p.amp_direct_px


def test_duration_override_keeps_the_still_start():
    p = c2.params_for("survishno2019", duration_s=20.0)
    assert p.n_frames == 600 and p.shaker_knots[-1][0] == pytest.approx(20.0)
    assert c2.shaker_frequency_hz(p, 3.9) == 60.0


@settings(max_examples=40, deadline=None)
@given(centre=st.floats(5.0, 15.0), thick=st.floats(0.3, 6.0), sigma=st.sampled_from([0.0, 0.5, 1.3, 3.0]))
def test_bar_coverage_conserves_area_and_centre(centre, thick, sigma):
    rows = np.arange(-20.0, 41.0)
    cov = c2.bar_coverage(rows, centre - thick / 2, centre + thick / 2, sigma)
    assert np.all(cov >= -1e-12) and np.all(cov <= 1 + 1e-12)
    assert cov.sum() == pytest.approx(thick, rel=1e-9, abs=1e-9)
    if sigma > 0:  # pixel sampling biases the centroid of a blurred bar by ~exp(-2 pi^2 sigma^2) / pi only
        assert (cov * rows).sum() / cov.sum() == pytest.approx(centre, abs=5e-3)
    if sigma > 0.4:  # the renderer's table agrees with the formula
        table = c2.EdgeTable(sigma)
        assert np.abs(table.bar(rows, centre - thick / 2, centre + thick / 2) - cov).max() < 1e-5


def test_sensor_noise_statistics_and_seeding():
    z = c2.sensor_noise(c2.frame_rng(3, 7), (300, 400), 1.2)
    assert z.dtype == np.float32 and abs(z.mean()) < 0.02 and z.std() == pytest.approx(1.2, rel=0.02)
    assert np.array_equal(z, c2.sensor_noise(c2.frame_rng(3, 7), (300, 400), 1.2))
    assert not np.array_equal(z, c2.sensor_noise(c2.frame_rng(3, 8), (300, 400), 1.2))


def test_rendered_frame_shows_the_beam_where_the_model_puts_it():
    """Before any codec: the darkness centroid of each beam column is the model's centre row (exact render)."""
    p = dataclasses.replace(c2.params_for("tiny"), noise_std_dn=0.0, gamma=1.0, exposure_s=0.0,
                            exposure_subsamples=1, vignetting=0.0, light_gradient=0.0)
    m = c2.C2Model(p)
    j = int(np.argmax(c2.truth_table(p, m)["amp_direct_px"]))
    img = next(c2.render_frames(p, seed=0, model=m, start=j, stop=j + 1)).astype(float)[..., 1]
    g = m.geometry["direct"]
    cols = np.arange(int(g["tip_x_px"]) + 2, int(g["clamp_x_px"]) - 1)
    r0, r1 = int(g["row_px"] - 14), int(g["row_px"] + 15)
    dark = np.clip(img[r0:r1, cols].max(axis=0) - img[r0:r1, cols], 0, None)
    rows = np.arange(r0, r1)[:, None]
    centroid = (dark * rows).sum(0) / dark.sum(0)
    truth = m.centre_row_px("direct", cols, m.column_times_s(j)[cols])
    assert np.abs(centroid - truth).max() < 0.08  # 8-bit rounding only
