"""Long exposures of the synthetic C1 video: the blades smear into grey, integrated at each column's own time."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from c1_conditions import baseline_e
from test_synth_c1 import decoded_frame

from harness.conventions import scan_index
from harness.synth import c1
from harness.synth.c1_render import blade_edges_rev, ellipse_matrix, exposure_subsamples, sub_exposure_offsets_s

SPEED_HZ = -9.0


def steady(exposure_s: float, **knobs) -> c1.C1Params:
    """The tiny fan at a constant speed, its centre still, evenly lit, no autofocus: only the exposure smears."""
    return dataclasses.replace(c1.params_for("tiny", duration_s=0.5), speed_knots=((0.0, SPEED_HZ),),
                               ripple_rel=0.0, orbit_px=0.0, shift_x_px_per_hz=0.0, drift_y_px_per_s=0.0,
                               light_gradient_rel=(0.0, 0.0), autofocus_sigma_px=0.0, exposure_s=exposure_s, **knobs)


def gray_of(rgb) -> float:
    """The decoder's gray level of an RGB colour (as cv2.cvtColor computes it)."""
    return float(cv2.cvtColor(np.array([[rgb]], np.float32), cv2.COLOR_RGB2GRAY)[0, 0])


def ring_samples(p, gray: np.ndarray, j: int, r_rel: float = 0.8, n: int = 2048):
    """Gray levels along a circle of the rotor plane (through the perspective ellipse) and, for each sample,
    its rotor-plane angle and its column's time."""
    phi = np.arange(n) / n
    radius = r_rel * p.rotor_radius_px
    offs = ellipse_matrix(p) @ np.vstack([radius * np.cos(2 * np.pi * phi), radius * np.sin(2 * np.pi * phi)])
    xs, ys = p.centre_x_px + offs[0], p.centre_y_px - offs[1]
    values = cv2.remap(gray.astype(np.float32), xs.astype(np.float32)[None, :], ys.astype(np.float32)[None, :],
                       cv2.INTER_LINEAR)[0]
    scan = scan_index(p.width_px, p.scan_direction)
    t_col = j / p.f_fr_hz + scan[np.clip(np.rint(xs).astype(int), 0, p.width_px - 1)] / p.f_sh_hz
    return values, phi, t_col


def smeared_levels(p, phi: np.ndarray, t_mid_s: np.ndarray, exposure_s: float, r_px: float) -> np.ndarray:
    """The analytic gray level: the blade coverage averaged over an exposure of ``exposure_s`` centred on
    ``t_mid_s`` (the angle law evaluated densely over it), between the black and the blade's gray."""
    law = c1.angle_law(p)
    ccw, cw = blade_edges_rev(p, r_px)
    half = 0.5 * p.blade_duty / p.n_blades
    centre0 = np.mod(cw[0] + half, 1.0)
    u = (np.arange(400) + 0.5) / 400 - 0.5
    alpha = phi[:, None] - law(t_mid_s[:, None] + exposure_s * u[None, :])
    period = 1.0 / p.n_blades
    d = np.mod(alpha - centre0 + 0.5 * period, period) - 0.5 * period
    cover = (np.abs(d) < half).mean(axis=1)
    black, blade = gray_of(p.black_rgb), gray_of(p.blade_rgb)
    return black + cover * (blade - black)


@pytest.fixture(scope="module")
def smeared(tmp_path_factory):
    """Two short steady videos: an exposure smearing the blade edges by 0.04 rev, and 1/30 s (0.3 rev)."""
    out = tmp_path_factory.mktemp("c1_exposure")
    made = {}
    for name, exposure in (("ramp", 0.04 / abs(SPEED_HZ)), ("grey", 1.0 / 30.0)):
        p = steady(exposure)
        c1.generate(p, seed=3, video_path=out / f"{name}.mp4", truth_dir=out / name)
        made[name] = (p, out / f"{name}.mp4")
    return made


def test_sub_exposures_tile_the_exposure_around_its_middle():
    offsets = sub_exposure_offsets_s(0.02, 10)
    assert offsets.mean() == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(np.diff(offsets), 0.002)
    assert offsets[0] == pytest.approx(-0.009) and offsets[-1] == pytest.approx(0.009)
    assert exposure_subsamples(steady(0.00025)) == 1          # the presets' short exposure: one
    assert exposure_subsamples(steady(1.0 / 30.0)) == 17       # one per 2 ms
    assert exposure_subsamples(steady(1.0 / 30.0, exposure_subsamples=3)) == 3


def test_the_decoded_smear_is_the_blade_pattern_averaged_over_the_exposure_centred_on_the_column_time(smeared):
    """Along a ring, the decoded levels are the analytic smeared profile; an exposure starting (or ending) at
    the column time, or one of half the length, is far off."""
    p, video = smeared["ramp"]
    j = 10
    gray = cv2.cvtColor(decoded_frame(video, j), cv2.COLOR_RGB2GRAY)
    values, phi, t_col = ring_samples(p, gray, j)
    r_px = 0.8 * p.rotor_radius_px

    def rms(t_mid, exposure):
        return float(np.sqrt(np.mean((values - smeared_levels(p, phi, t_mid, exposure, r_px)) ** 2)))

    e = p.exposure_s
    middle = rms(t_col, e)
    assert middle < 4.0                                        # DN, through noise and H.264
    assert rms(t_col + e / 2, e) > 3 * middle                  # the exposure would start at t_ij
    assert rms(t_col - e / 2, e) > 3 * middle                  # ... or end there
    assert rms(t_col, e / 2) > 2 * middle                      # half the smear
    assert values.max() - values.min() > 150                   # the blades are still there, ramps between


def test_a_thirtieth_of_a_second_smears_the_blades_into_their_mean_grey(smeared):
    """0.3 rev of smear, three blade periods: the blade ring is uniform at black + duty (blade - black)."""
    p, video = smeared["grey"]
    gray = cv2.cvtColor(decoded_frame(video, 10), cv2.COLOR_RGB2GRAY)
    values, _, _ = ring_samples(p, gray, 10)
    black, blade = gray_of(p.black_rgb), gray_of(p.blade_rgb)
    assert np.mean(values) == pytest.approx(black + p.blade_duty * (blade - black), abs=3.0)
    assert np.std(values) < 3.0
    sharp = steady(0.00025)
    sharp_values, _, _ = ring_samples(sharp, cv2.cvtColor(c1.renderer(sharp, 3).frame(10), cv2.COLOR_RGB2GRAY), 10)
    assert np.std(sharp_values) > 60                          # the same ring with the presets' exposure


def test_more_sub_exposures_converge_to_the_automatic_count():
    """The automatic count (one per 2 ms) renders what four times as many do, within a DN; one alone does not."""
    p = steady(1.0 / 60.0)
    many = dataclasses.replace(p, exposure_subsamples=4 * exposure_subsamples(p), noise_std_dn=0.0)
    auto = dataclasses.replace(p, noise_std_dn=0.0)
    one = dataclasses.replace(auto, exposure_subsamples=1)
    box = [c1.renderer(q, 0).rotor_box(12).astype(float) for q in (many, auto, one)]
    assert np.sqrt(np.mean((box[1] - box[0]) ** 2)) < 1.0
    assert np.abs(box[1] - box[0]).max() < 12.0
    assert np.sqrt(np.mean((box[2] - box[0]) ** 2)) > np.sqrt(np.mean((box[1] - box[0]) ** 2))


@pytest.mark.slow
def test_a_thirtieth_of_a_second_degrades_the_single_frame_baseline(tmp_path):
    """At 1/30 s only smeared singular features are left: ``c1_single_frame``'s E on the tiny preset goes from
    1e-5 (the preset's 0.25 ms) to 1.7e-2 over 5 s (docs/benchmarks.md); below 2 % still, so no baseline breaks on
    exposure alone within a frame period."""
    assert baseline_e("c1_single_frame", tmp_path, exposure_s=1.0 / 30.0, duration_s=3.0) > 2e-3
