"""The hand-held camera of the synthetic C1 video: band-limited shift and roll, seen per column, exact truth."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_synth_c1 import blade_edge_residuals_rev, decoded_frame

from harness.conventions import scan_index
from harness.synth import c1
from harness.synth.camera import band_limited, camera_motion
from harness.synth.c1_render import GREY_RGB


def test_a_band_limited_motion_has_its_rms_and_its_band():
    rng = np.random.default_rng(5)
    m = band_limited(3.0, (2.0, 8.0), rng)
    t = np.arange(0.0, 400.0, 1e-2)
    x = m(t)
    assert m.rms == pytest.approx(3.0)
    assert np.sqrt(np.mean(x ** 2)) == pytest.approx(3.0, rel=0.05)
    power = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(t.size, 1e-2)
    assert power[(f >= 2.0) & (f <= 8.0)].sum() > 0.99 * power.sum()
    # the derivative is the rate of the same motion
    np.testing.assert_allclose(m.rate(t[1000:1010]), (m(t[1000:1010] + 1e-6) - m(t[1000:1010] - 1e-6)) / 2e-6,
                               rtol=1e-5, atol=1e-6)


def test_a_still_axis_leaves_the_others_as_they_were():
    moving = camera_motion(2.0, (2.0, 8.0), 1.0, (0.5, 5.0), (64.0, 112.0), seed=4)
    no_shift = camera_motion(0.0, (2.0, 8.0), 1.0, (0.5, 5.0), (64.0, 112.0), seed=4)
    t = np.linspace(0, 5, 101)
    np.testing.assert_array_equal(no_shift.shift_x_px(t), 0.0)
    np.testing.assert_array_equal(no_shift.roll_rad(t), moving.roll_rad(t))
    assert not camera_motion(0.0, (2.0, 8.0), 0.0, (0.5, 5.0), (0.0, 0.0), seed=4).moves
    other = camera_motion(2.0, (2.0, 8.0), 1.0, (0.5, 5.0), (64.0, 112.0), seed=5)
    assert not np.allclose(other.shift_x_px(t), moving.shift_x_px(t))


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-500, 1500), y=st.floats(-500, 2500), t=st.floats(0, 60), seed=st.integers(0, 2 ** 16))
def test_scene_to_image_and_back(x, y, t, seed):
    cam = camera_motion(6.0, (2.0, 8.0), 2.0, (0.5, 5.0), (540.0, 960.0), seed)
    xi, yi = cam.to_image(x, y, t)
    xs, ys = cam.to_scene(xi, yi, t)
    assert (xs, ys) == (pytest.approx(x, abs=1e-6), pytest.approx(y, abs=1e-6))
    # a positive roll turns the scene counter-clockwise as displayed: a point right of the axis goes up
    roll = float(cam.roll_rad(t))
    xr, yr = cam.to_image(540.0 + 100.0, 960.0, t)
    assert np.sign(960.0 + float(cam.shift_y_px(t)) - yr) == np.sign(roll) or abs(roll) < 1e-12


@pytest.fixture(scope="module")
def shaken(tmp_path_factory):
    """A short tiny C1 video, the camera shaken and rolled, the checker background behind: generated once."""
    out = tmp_path_factory.mktemp("c1_shaken")
    p = dataclasses.replace(c1.params_for("tiny", duration_s=2.0), shake_rms_px=3.0, roll_rms_deg=2.0,
                            background="checker")
    c1.generate(p, seed=7, video_path=out / "C1.mp4", truth_dir=out)
    return p, out


def checker_edge_rows(gray: np.ndarray, y_guess: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Sub-pixel row of the black-to-grey edge (downwards) in each column ``cols``, searched near ``y_guess``."""
    level = 0.5 * (c1.C1Params.black_rgb[1] + GREY_RGB[1])
    rows = np.full(cols.size, np.nan)
    for k, (x, y0) in enumerate(zip(cols, y_guess)):
        lo = int(np.floor(y0)) - 4
        prof = gray[lo:lo + 9, x].astype(float)
        i = np.flatnonzero((prof[:-1] < level) & (prof[1:] >= level))
        if i.size == 1:
            a, b = prof[i[0]], prof[i[0] + 1]
            rows[k] = lo + i[0] + (level - a) / (b - a)
    return rows


def test_the_static_background_moves_with_the_camera_at_each_columns_time(shaken):
    """The top checker strip's upper edge, found in every grey column of a decoded frame, is where the camera puts it."""
    p, out = shaken
    cam = c1.camera_law(p, seed=7)
    side = p.width_px / 12.0
    scan = scan_index(p.width_px, p.scan_direction)
    truth = pd.read_csv(out / "C1_camera.csv")
    errors, motion = [], []
    for j in (5, 23, 41):
        gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", j), cv2.COLOR_RGB2GRAY)
        t_col = truth.t[j] + scan / p.f_sh_hz
        x_img = np.arange(p.width_px, dtype=float)
        xs, _ = cam.to_scene(x_img, side, t_col)          # the scene column seen there (roll is small)
        for _ in range(3):
            xs = xs - (cam.to_image(xs, side, t_col)[0] - x_img)
        _, y_pred = cam.to_image(xs, side, t_col)
        u = np.mod(xs / side, 2.0)
        cols = np.flatnonzero((u > 0.25) & (u < 0.75))   # well inside a grey square
        y_meas = checker_edge_rows(gray, y_pred[cols], cols)
        assert np.count_nonzero(np.isfinite(y_meas)) > 0.9 * cols.size
        errors.append(y_meas - y_pred[cols])
        still = side - 0.5                                # where a still camera would show it (edge between rows)
        motion.append(y_pred[cols] - still)
    err, mov = np.concatenate(errors), np.concatenate(motion)
    assert np.sqrt(np.nanmean(err ** 2)) < 0.25
    assert np.sqrt(np.mean(mov ** 2)) > 1.0                # the camera did move it


def test_the_rotor_is_seen_through_the_camera(shaken):
    """Blade edges read through the camera's motion follow the angle law; ignoring the roll and shift does not."""
    p, out = shaken
    cam = c1.camera_law(p, seed=7)
    j = int(round(1.8 * p.f_fr_hz))
    gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", j), cv2.COLOR_RGB2GRAY)
    tol = 0.4 / (2 * np.pi * 0.8 * p.rotor_radius_px)
    seen = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction, camera=cam)
    assert np.sqrt(np.mean(seen ** 2)) < tol
    blind = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction)
    assert np.sqrt(np.mean(blind ** 2)) > 2 * tol


def test_the_truth_gives_the_camera_and_the_centre_it_moves(shaken):
    p, out = shaken
    cam = c1.camera_law(p, seed=7)
    motion = pd.read_csv(out / "C1_camera.csv")
    centre = pd.read_csv(out / "C1_centre.csv")
    np.testing.assert_allclose(motion.shift_x_px, cam.shift_x_px(motion.t), atol=1e-6)
    np.testing.assert_allclose(np.radians(motion.roll_deg), cam.roll_rad(motion.t), atol=1e-9)
    x, y = cam.to_image(*c1.centre_law(p)(centre.t.to_numpy()), centre.t.to_numpy())
    np.testing.assert_allclose(centre.x_px, x, atol=1e-5)
    np.testing.assert_allclose(centre.y_px, y, atol=1e-5)
    assert motion.shift_x_px.std() > 1.0 and motion.roll_deg.std() > 0.5


@pytest.mark.slow
def test_a_shaken_camera_breaks_the_best_baseline(shaken, tmp_path):
    """``c1_best`` fits one centre per frame: with the camera shaken by 3 px RMS at 128x228 its E is far off."""
    from solvers import c1_best

    p, out = shaken
    c1_best.solve_c1(out / "C1.mp4", tmp_path)
    est = pd.read_csv(tmp_path / "C1.csv")
    truth = pd.read_csv(out / "C1_frames.csv")
    n = min(len(est), len(truth))
    t, ref = truth.t.to_numpy()[:n], truth.ias_hz.to_numpy()[:n]
    e = np.trapezoid((np.abs(est.ias_hz.to_numpy()[:n]) - ref) ** 2, t) / np.trapezoid(ref ** 2, t)
    assert e > 0.02
