"""Radial lens distortion of the synthetic C1 video: every pixel rendered at its undistorted position."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pandas as pd
import pytest
from c1_conditions import baseline_e
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_synth_c1 import blade_edge_residuals_rev, decoded_frame
from test_synth_c1_camera import checker_edge_rows

from harness.synth import c1
from harness.synth.lens import Lens, frame_lens


@settings(max_examples=30, deadline=None)
@given(k1=st.floats(-0.12, 0.3), k2=st.floats(-0.02, 0.05), x=st.floats(0, 128), y=st.floats(0, 228),
       cx=st.floats(0.4, 0.6), cy=st.floats(0.4, 0.6))
def test_undistort_inverts_distort(k1, k2, x, y, cx, cy):
    """On every lens the renderer takes (one-to-one over the frame: a barrel lens whose distorted radius peaks
    inside the frame's farthest corner has no point that lands there, and is refused, as tested below)."""
    lens = frame_lens(k1, k2, (cx, cy), 128, 228)
    corner = max(np.hypot(px - lens.centre_px[0], py - lens.centre_px[1]) for px in (0, 128) for py in (0, 228))
    try:
        lens.check_monotonic(corner)
    except ValueError:
        assume(False)
    xu, yu = lens.undistort(x, y)
    xd, yd = lens.distort(xu, yu)
    assert (float(xd), float(yd)) == (pytest.approx(x, abs=1e-7), pytest.approx(y, abs=1e-7))


def test_the_brown_model_about_the_principal_point():
    lens = Lens(-0.1, 0.02, (64.0, 114.0), 100.0)
    # a point at r = 0.5 half-diagonals moves by k1 r^3 + k2 r^5 half-diagonals, radially
    x, y = lens.distort(64.0 + 50.0, 114.0)
    assert float(x) == pytest.approx(64.0 + 50.0 * (1 - 0.1 * 0.25 + 0.02 * 0.0625))
    assert float(y) == 114.0
    assert lens.distort(64.0, 114.0) == (64.0, 114.0)
    with pytest.raises(ValueError, match="folds"):
        c1.renderer(dataclasses.replace(c1.params_for("tiny", duration_s=0.2), lens_k1=-0.4), 0)


@pytest.fixture(scope="module")
def distorted(tmp_path_factory):
    """A short tiny video through a pincushion lens, the principal point off centre, the checker background."""
    out = tmp_path_factory.mktemp("c1_lens")
    p = dataclasses.replace(c1.params_for("tiny", duration_s=1.0), lens_k1=0.2, lens_k2=0.02,
                            lens_centre_rel=(0.35, 0.6), background="checker")
    c1.generate(p, seed=4, video_path=out / "C1.mp4", truth_dir=out)
    return p, out


def test_decoded_blade_edges_land_where_the_lens_puts_them(distorted):
    p, out = distorted
    lens = c1.lens_law(p)
    j = 25
    gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", j), cv2.COLOR_RGB2GRAY)
    tol = 0.4 / (2 * np.pi * 0.8 * p.rotor_radius_px)
    seen = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction, camera=lens)
    assert seen.size == 2 * p.n_blades
    assert np.sqrt(np.mean(seen ** 2)) < tol
    blind = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction)
    assert np.sqrt(np.mean(blind ** 2)) > 2 * tol


def test_decoded_checker_edges_bend_as_the_lens_bends_them(distorted):
    """The straight top edge of the lower checker strip is seen on the curve the lens maps it to."""
    p, out = distorted
    lens = c1.lens_law(p)
    r = c1.renderer(p, 4)
    side = p.width_px / 12.0
    top = r.y1 + side                                        # the strip's upper edge in the scene (checker_scene)
    gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", 10), cv2.COLOR_RGB2GRAY)
    xs_u = np.linspace(-20.0, p.width_px + 20.0, 4000)
    xd, yd = lens.distort(xs_u, np.full_like(xs_u, top))
    cols = np.arange(p.width_px)
    x_scene = np.interp(cols, xd, xs_u)
    y_pred = np.interp(cols, xd, yd)
    u = np.mod(x_scene / side, 2.0)
    inside = np.flatnonzero((u > 0.25) & (u < 0.75))
    y_meas = checker_edge_rows(gray, y_pred[inside], inside)
    assert np.count_nonzero(np.isfinite(y_meas)) > 0.9 * inside.size
    err = y_meas - y_pred[inside]
    assert np.sqrt(np.nanmean(err ** 2)) < 0.3
    assert np.ptp(y_pred[inside]) > 2.0                      # the edge is bent by more than 2 px


def test_the_truth_centre_is_where_it_is_seen(distorted):
    p, out = distorted
    centre = pd.read_csv(out / "C1_centre.csv")
    x, y = c1.lens_law(p).distort(*c1.centre_law(p)(centre.t.to_numpy()))
    np.testing.assert_allclose(centre.x_px, x, atol=1e-5)
    np.testing.assert_allclose(centre.y_px, y, atol=1e-5)
    ux, uy = c1.centre_law(p)(centre.t.to_numpy())
    assert np.max(np.hypot(centre.x_px - ux, centre.y_px - uy)) > 0.2


@pytest.mark.slow
def test_a_lens_off_the_rotation_centre_breaks_the_recursive_baseline(tmp_path):
    """Pincushion k1 = 0.2 about a principal point near the top left corner bends the rotor's image out of its
    ellipse: ``c1_recursive``'s E on the tiny preset passes 2 % (21 %, docs/benchmarks.md)."""
    assert baseline_e("c1_recursive", tmp_path, lens_k1=0.2, lens_centre_rel=(0.15, 0.25)) > 0.02
