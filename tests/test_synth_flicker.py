"""Mains flicker in the synthetic videos: bands across the columns, at each column's exposure time, in the decoded file."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pandas as pd
import pytest
from test_synth_c1 import decoded_frame

from harness.conventions import scan_index
from harness.synth import c1, c2
from harness.synth.lighting import flicker_gain


def test_the_gain_is_the_light_averaged_over_the_exposure():
    t = np.linspace(0.0, 0.05, 2001)
    short = flicker_gain(t, 100.0, 0.4, 0.1, 1e-6)
    np.testing.assert_allclose(short, 1 + 0.4 * np.cos(2 * np.pi * (100.0 * t + 0.1)), atol=1e-6)
    # an exposure of one flicker period sees the mean light: no banding ("anti-banding" exposures)
    np.testing.assert_allclose(flicker_gain(t, 100.0, 0.4, 0.1, 0.01), 1.0, atol=1e-12)
    # a 1/200 s exposure: the average of the pulse over it, computed by brute force
    e = 1 / 200
    sub = t[:, None] + np.linspace(-e / 2, e / 2, 4001)[None, :]
    np.testing.assert_allclose(flicker_gain(t, 100.0, 0.4, 0.1, e),
                               np.trapezoid(1 + 0.4 * np.cos(2 * np.pi * (100.0 * sub + 0.1)), dx=1.0, axis=1) / 4000,
                               atol=1e-6)
    np.testing.assert_array_equal(flicker_gain(t, 100.0, 0.0, 0.1, 1e-3), 1.0)


def fitted_band(column_means: np.ndarray, t_col_s: np.ndarray, f_hz: float) -> tuple[float, float]:
    """Least-squares ``a + b cos(2 pi f t) + c sin(2 pi f t)`` of column means: relative amplitude, phase (rev)."""
    design = np.column_stack([np.ones_like(t_col_s), np.cos(2 * np.pi * f_hz * t_col_s), np.sin(2 * np.pi * f_hz * t_col_s)])
    a, b, c = np.linalg.lstsq(design, column_means, rcond=None)[0]
    return float(np.hypot(b, c) / a), float(np.arctan2(-c, b) / (2 * np.pi))


@pytest.fixture(scope="module")
def flickering_c1(tmp_path_factory):
    out = tmp_path_factory.mktemp("c1_flicker")
    p = dataclasses.replace(c1.params_for("tiny", duration_s=1.0), flicker_hz=100.0, flicker_depth=0.3,
                            flicker_phase_rev=0.2)
    c1.generate(p, seed=2, video_path=out / "C1.mp4", truth_dir=out)
    return p, out


def test_c1_background_bands_follow_the_lamp_at_the_column_times(flickering_c1):
    p, out = flickering_c1
    r = c1.renderer(p, 2)
    truth = pd.read_csv(out / "C1_frames.csv")
    for j in (4, 17):
        gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", j), cv2.COLOR_RGB2GRAY).astype(float)
        rows = np.r_[0:max(r.y0 - 2, 1), min(r.y1 + 2, p.height_px - 1):p.height_px]  # outside the rotor
        t_col = truth.t[j] + scan_index(p.width_px, p.scan_direction) / p.f_sh_hz
        depth, phase = fitted_band(gray[rows].mean(axis=0), t_col, p.flicker_hz)
        assert depth == pytest.approx(0.3, rel=0.15)
        assert abs((phase - p.flicker_phase_rev + 0.5) % 1.0 - 0.5) < 0.03
        # the phase holds at each column's time in the scan's direction; read the other way it does not
        t_wrong = truth.t[j] + scan_index(p.width_px, "ltr" if p.scan_direction == "rtl" else "rtl") / p.f_sh_hz
        _, phase_wrong = fitted_band(gray[rows].mean(axis=0), t_wrong, p.flicker_hz)
        assert abs((phase_wrong - p.flicker_phase_rev + 0.5) % 1.0 - 0.5) > 0.1
    steady = dataclasses.replace(p, flicker_depth=0.0)
    assert not c1.renderer(steady, 2).flickers


@pytest.mark.slow
def test_c2_background_bands_follow_the_lamp(tmp_path):
    p = dataclasses.replace(c2.params_for("tiny", duration_s=0.5), flicker_hz=120.0, flicker_depth=0.25,
                            flicker_phase_rev=0.7)
    c2.generate(p, seed=1, video_path=tmp_path / "C2.mp4", truth_dir=tmp_path)
    model = c2.C2Model(p)
    gray = cv2.cvtColor(decoded_frame(tmp_path / "C2.mp4", 7), cv2.COLOR_RGB2GRAY).astype(float)
    band = c2._Renderer(model).band
    rows = np.r_[0:max(band[0] - 2, 1), band[1] + 2:p.height_px]
    # display values are gamma-encoded: the light's relative amplitude is gamma times the values'
    depth, phase = fitted_band(gray[rows].mean(axis=0), model.column_times_s(7), p.flicker_hz)
    assert depth * p.gamma == pytest.approx(0.25, rel=0.15)
    assert abs((phase - p.flicker_phase_rev + 0.5) % 1.0 - 0.5) < 0.03


@pytest.mark.slow
def test_a_strong_flicker_breaks_the_best_baseline(tmp_path):
    """At 70 % flicker the bands cut the white disc that ``c1_best`` locates the rotor by: it refuses the video."""
    from solvers import c1_best

    p = dataclasses.replace(c1.params_for("tiny", duration_s=2.0), flicker_depth=0.7)
    c1.generate(p, seed=0, video_path=tmp_path / "C1.mp4", truth_dir=tmp_path)
    (tmp_path / "out").mkdir()
    with pytest.raises(Exception, match="no rotor found"):
        c1_best.solve_c1(tmp_path / "C1.mp4", tmp_path / "out")
