"""The rotation centre's motion within frames (solvers.lib.c1_motion): known answers, then a shaken video end to end."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness.conventions import scan_index_of
from harness.synth import c1
from solvers import c1_best
from solvers.lib import c1_motion
from solvers.lib import c1_track
from solvers.lib.c1_core import TWO_PI, ray_offsets
from solvers.lib.c1_track import FrameStream, locate_rotor, track_video

#: E of c1_best on the shaken tiny video (2 px RMS, 2-8 Hz, plain background): 4.3e-6 measured; 1.3e-5 with the
#: centre tracked per frame only (the compensation within frames off), 0.53 with the earlier tracker, which lost
#: the centre (docs/benchmarks.md).
SHAKEN_TINY_MAX_E = 7e-6


def rays_of(offset, r_rim: float, r_tip: float, n: int = 96):
    """Rim and tip rays of an exact pair of outlines whose centre is ``offset(tau) -> (dx, dy)`` (px, y down)."""
    phi = (np.arange(n) + 0.5) / n
    out = []
    for kind, radius in ((c1_motion.RIM, r_rim), (c1_motion.TIP, r_tip)):
        w = 2 * np.pi * phi
        rad = np.full(n, radius)
        for _ in range(4):  # the crossing's column depends on the crossing: fixed point
            dx, dy = offset(rad * np.cos(w) / r_tip)
            ux, uy = np.cos(w), np.sin(w)
            d_dot_u, d_cross_u = dx * ux - dy * uy, dx * uy + dy * ux
            rad = d_dot_u + np.sqrt(radius ** 2 - d_cross_u ** 2)
        out.append((phi, rad, np.full(n, kind)))
    return [np.concatenate(parts) for parts in zip(*out)]


@settings(max_examples=30, deadline=None)
@given(coef=st.lists(st.floats(-3, 3), min_size=6, max_size=6), r_rim=st.floats(20, 120))
def test_the_centres_offset_within_a_frame_is_read_off_two_outlines(coef, r_rim):
    """A quadratic offset of the centre across the columns is found from the rim's and the tips' radii."""
    c = np.array(coef).reshape(2, 3)
    r_tip = 2.2 * r_rim
    phi, rad, kind = rays_of(lambda tau: (c[0] @ [np.ones_like(tau), tau, tau ** 2],
                                         c[1] @ [np.ones_like(tau), tau, tau ** 2]), r_rim, r_tip)
    fm = c1_motion.fit_frame_motion(phi, rad, kind, r_tip)
    assert fm.n_rays == phi.size
    np.testing.assert_allclose(fm.coef, c, atol=0.02)


def test_a_frame_seen_on_one_side_only_says_its_offset_is_unsure():
    """Rays on the rotor's right-hand columns only leave the offset at the left-hand ones unknown: a large
    standard error (the frame is then not used, :func:`solvers.lib.c1_motion.centre_motion`)."""
    phi, rad, kind = rays_of(lambda tau: (0.5 * tau, 0 * tau), 40.0, 90.0)
    rad = rad + 0.1 * np.random.default_rng(1).standard_normal(rad.size)  # 0.1 px of noise on the crossings
    whole = c1_motion.fit_frame_motion(phi, rad, kind, 90.0)
    assert whole.sigma_px < 0.1
    np.testing.assert_allclose(whole.coef, [[0, 0.5, 0], [0, 0, 0]], atol=0.1)
    half = np.cos(2 * np.pi * phi) > 0.3
    one_side = c1_motion.fit_frame_motion(phi[half], rad[half], kind[half], 90.0)
    assert one_side.n_rays == 0 or one_side.sigma_px > c1_motion.UNSURE_SIGMAS * whole.sigma_px


@settings(max_examples=50, deadline=None)
@given(phi=st.floats(0, 1), rho=st.floats(10, 300), dx=st.floats(-8, 8), dy=st.floats(-8, 8))
def test_a_ring_point_about_a_moved_centre(phi, rho, dx, dy):
    """The angle and radius of a ring point about a centre moved by (dx, dy) put it back where it is."""
    dphi, radius = c1_motion.moved_edges(np.array([phi]), rho, dx, dy)
    px, py = rho * np.cos(2 * np.pi * phi), -rho * np.sin(2 * np.pi * phi)  # image offsets from the frame's centre
    w = 2 * np.pi * (phi + dphi[0])
    assert dx + radius[0] * np.cos(w) == pytest.approx(px, abs=1e-9)
    assert dy - radius[0] * np.sin(w) == pytest.approx(py, abs=1e-9)


@pytest.fixture(scope="module")
def shaken_tiny(tmp_path_factory):
    """The tiny C1 video (5 s) shaken by 2 px RMS over 2-8 Hz on the plain background: generated once."""
    out = tmp_path_factory.mktemp("c1_shaken_tiny")
    p = dataclasses.replace(c1.params_for("tiny"), shake_rms_px=2.0)
    c1.generate(p, seed=0, video_path=out / "C1.mp4", truth_dir=out)
    return p, out


@pytest.mark.slow
def test_the_centre_is_found_at_each_columns_time_on_a_shaken_video(shaken_tiny):
    """Against the truth (C1_centre.csv: the centre, the camera's shift included, at t_j, the time of the first
    scanned column), the centre's offset within frames halves the error of one centre per frame."""
    p, out = shaken_tiny
    with FrameStream(out / "C1.mp4") as stream:
        geo = locate_rotor(out / "C1.mp4", n_rings=1, stream=stream)
        tr = track_video(out / "C1.mp4", geo, mark_all_frames=False, stream=stream)
    motion = c1_motion.centre_motion(tr.ray_frame, tr.ray_phi, tr.ray_radius, tr.ray_kind, tr.centre, geo.r_tip)
    assert motion.significant()
    truth = pd.read_csv(out / "C1_centre.csv")
    camera = pd.read_csv(out / "C1_camera.csv")
    assert np.sqrt(np.mean(camera.shift_x_px ** 2 + camera.shift_y_px ** 2)) > 2.0  # it did shake
    j = np.arange(tr.t_s.size)
    x_first = scan_index_of(0.0, p.width_px, p.scan_direction)  # the column of scan index 0: time t_j
    dx, dy = motion.offset(j, np.full(j.size, x_first))
    err = np.hypot(tr.centre[:, 0] + dx - truth.x_px, tr.centre[:, 1] + dy - truth.y_px)
    err_frame = np.hypot(tr.centre[:, 0] - truth.x_px, tr.centre[:, 1] - truth.y_px)
    rms, rms_frame = np.sqrt(np.mean(err ** 2)), np.sqrt(np.mean(err_frame ** 2))
    assert rms < 0.5 * rms_frame
    assert rms < 0.6


@pytest.mark.slow
def test_c1_best_holds_on_a_shaken_video(shaken_tiny, tmp_path):
    """End to end: c1_best on the shaken tiny video (E 0.53 and f_sh 7.7 % off without the compensation)."""
    p, out = shaken_tiny
    c1_best.solve_c1(out / "C1.mp4", tmp_path)
    est, truth = pd.read_csv(tmp_path / "C1.csv"), pd.read_csv(out / "C1_frames.csv")
    t, ref = truth.t.to_numpy(), truth.ias_hz.to_numpy()
    e = np.trapezoid((np.abs(est.ias_hz.to_numpy()) - ref) ** 2, t) / np.trapezoid(ref ** 2, t)
    meta = json.loads((tmp_path / "C1.json").read_text())
    assert e < SHAKEN_TINY_MAX_E
    assert meta["diagnostics"]["centre_motion_compensated"] is True
    assert meta["f_sh_hz"] == pytest.approx(p.f_sh_hz, rel=5e-4)


@pytest.fixture(scope="module")
def rolled_tiny(tmp_path_factory):
    """2 s of the tiny C1 video, the camera rolled by 1 degree RMS (0.5-5 Hz) before the checker background."""
    out = tmp_path_factory.mktemp("c1_rolled_tiny")
    p = dataclasses.replace(c1.params_for("tiny", duration_s=2.0), roll_rms_deg=1.0, background="checker")
    c1.generate(p, seed=0, video_path=out / "C1.mp4", truth_dir=out)
    return p, out


@pytest.mark.slow
def test_the_roll_is_read_on_the_static_background_at_each_columns_time(rolled_tiny):
    """The roll samples of the background's strips follow the camera's truth (up to the still frames' mean)."""
    p, out = rolled_tiny
    with FrameStream(out / "C1.mp4") as stream:
        geo = locate_rotor(out / "C1.mp4", n_rings=1, stream=stream)
        tr = track_video(out / "C1.mp4", geo, mark_all_frames=False, stream=stream)
    assert geo.strips is not None and tr.roll_rad.size > 5 * tr.t_s.size
    t = tr.t_s[tr.roll_frame] + scan_index_of(tr.roll_x, p.width_px, p.scan_direction) / p.f_sh_hz
    truth = c1.camera_law(p, seed=0).roll_rad(t)
    # the truth at the frame times, as written
    camera = pd.read_csv(out / "C1_camera.csv")
    np.testing.assert_allclose(np.radians(camera.roll_deg), c1.camera_law(p, seed=0).roll_rad(camera.t), atol=1e-8)
    err = tr.roll_rad - truth
    err -= err.mean()
    assert np.std(truth) > np.radians(0.3)
    assert np.std(err) < 0.12 * np.std(truth)
    assert c1_motion.roll_significant(tr.roll_frame, tr.roll_rad)[0]


def test_a_plain_background_shows_no_strip():
    mean = np.full((200, 120), 20.0)
    mean[60:140, 20:100] = 220.0  # a bright rotor, nothing else
    assert c1_motion.matched_strips(mean, 60.0, 100.0, 40.0) is None


def hub_image(cx: float, cy: float, r_disc: float = 40.0, r_out: float = 80.0, n_blades: int = 10) -> np.ndarray:
    """A still rotor (uint8, 240x240): a white hub of radius ``r_disc`` with six holes, blades of duty 0.5 out to
    ``r_out``, on black."""
    y, x = np.mgrid[0:240, 0:240].astype(float)
    dx, dy = x - cx, cy - y
    r, a = np.hypot(dx, dy), np.mod(np.arctan2(dy, dx) / TWO_PI, 1.0)
    white = (r < r_disc) | ((r < r_out) & (np.mod(a * n_blades, 1.0) < 0.5))
    for k in range(6):
        white &= np.hypot(x - cx - 25 * np.cos(TWO_PI * k / 6), y - cy + 25 * np.sin(TWO_PI * k / 6)) > 5
    return np.where(white, 225, 20).astype(np.uint8)


def rim_rays(r_disc: float, half_px: float) -> tuple:
    phi, r, dx, dy = ray_offsets(r_disc, half_px, 96, dr=1.0)
    return c1_track.RimTracker(phi, r, 120.0), dx.astype(np.float32), dy.astype(np.float32), float(r[-1] - r_disc)


HUB_CENTRE = (120.3, 119.6)
HUB = hub_image(*HUB_CENTRE)
PRECISE, WIDE = rim_rays(40.0, 3.0), rim_rays(40.0, 10.0)


@settings(max_examples=60, deadline=None)
@given(dx=st.floats(-40, 40), dy=st.floats(-40, 40))
def test_a_rim_search_from_afar_finds_the_centre_or_nothing(dx, dy):
    """From a wrong centre a few rim rays still cross an edge (a hole's, a blade's); a fit on so few of the usual
    count is no rim: the search finds the true centre or says it found nothing (with a circle fit's own least of 8
    rays, 195 of 300 random starts within 40 px found a wrong centre)."""
    steady = c1_track._rim_search(HUB, HUB_CENTRE, (PRECISE,), 8, steady=True)
    assert steady[0] and np.hypot(steady[1] - HUB_CENTRE[0], steady[2] - HUB_CENTRE[1]) < 0.1
    least = c1_track.rim_least_rays([steady[5].size] * 5)
    found, cx, cy, *_ = c1_track._rim_search(HUB, (HUB_CENTRE[0] + dx, HUB_CENTRE[1] + dy), (WIDE, PRECISE), least)
    if found:
        assert np.hypot(cx - HUB_CENTRE[0], cy - HUB_CENTRE[1]) < 0.2
    if max(abs(dx), abs(dy)) < 5:  # within the wide rays' reach
        assert found


@settings(max_examples=30, deadline=None)
@given(slope_rad_per_px=st.floats(-1e-5, 1e-5), seed=st.integers(0, 1000))
def test_the_still_frames_roll_along_the_columns_is_taken_off_the_roll(slope_rad_per_px, seed):
    """Samples measured against still frames that rolled during their scan carry one line along the columns in every
    frame; a roll whose rate averages out over the video keeps its own lines, the common one goes."""
    rng = np.random.default_rng(seed)
    n_frames, per = 60, 12
    frame = np.repeat(np.arange(n_frames), per)
    x = np.tile(np.linspace(20, 520, per), n_frames)  # the strips' edges, at the same columns in every frame
    rate = rng.normal(0, 3e-6, n_frames)
    rate -= rate.mean()  # the roll's own within-frame slopes, averaging out
    true = rng.normal(0, 0.01, n_frames)[frame] + rate[frame] * (x - 270)
    measured = true + slope_rad_per_px * (x - 270) + 0.003
    got = c1_motion.without_reference_roll(frame, x, measured)
    resid = got - true
    assert np.std(resid - resid.mean()) < 1e-12


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), reach=st.floats(1.0, 30.0))
def test_a_strips_edges_are_the_nearest_crossings_of_their_sign_within_reach(seed, reach):
    rng = np.random.default_rng(seed)
    n = 200
    profile = np.repeat(rng.choice([20.0, 150.0], n // 10), 10) + rng.normal(0, 3, n)
    edges = np.sort(rng.uniform(0, n - 1, 12))
    strip = c1_motion.Strip(0, 4, edges, rng.random(12) < 0.5, 85.0)
    predicted = edges + rng.normal(0, 8, 12)
    got = c1_motion.strip_edges(profile, strip, predicted, reach)
    x, rising = c1_motion.profile_crossings(profile, strip.level)
    for k in range(12):
        cand = x[rising == strip.rising[k]]
        d = np.abs(cand - predicted[k]) if cand.size else np.array([np.inf])
        if d.min() < reach:
            assert got[k] == cand[int(np.argmin(d))]
        else:
            assert np.isnan(got[k])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n_frames=st.integers(2, 6))
def test_the_strips_edges_of_many_frames_at_once_are_each_frames_own(seed, n_frames):
    """The one pass over every frame's crossings keeps each frame's edges to its own crossings: a frame
    without a crossing of some sign, or with crossings only far away, changes no other frame."""
    rng = np.random.default_rng(seed)
    n = 120
    profiles = np.repeat(rng.choice([20.0, 150.0], (n_frames, n // 10)), 10, axis=1) + rng.normal(0, 3, (n_frames, n))
    profiles[rng.integers(n_frames)] = 20.0 + rng.normal(0, 1, n)  # a frame with no crossing at all
    edges = np.sort(rng.uniform(0, n - 1, 8))
    strip = c1_motion.Strip(0, 4, edges, rng.random(8) < 0.5, 85.0)
    predicted = edges[None, :] + rng.normal(0, 8, (n_frames, 8))
    got = c1_motion.frames_strip_edges(profiles, strip, predicted, 12.0)
    each = np.array([c1_motion.strip_edges(profiles[j], strip, predicted[j], 12.0) for j in range(n_frames)])
    np.testing.assert_array_equal(got, each)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_line_spreads_are_each_groups_rms_about_its_polyfit_line(seed):
    rng = np.random.default_rng(seed)
    group = np.sort(rng.integers(0, 30, 300))
    y = rng.normal(0, 1e-3, group.size) + 1e-4 * group
    want = []
    for j in np.unique(group):
        v = y[group == j]
        if v.size >= 4:
            k = np.arange(v.size)
            want.append(np.std(v - np.polyval(np.polyfit(k, v, 1), k)))
    np.testing.assert_allclose(c1_motion.line_spreads(group, y), want, rtol=1e-12, atol=1e-18)


def test_the_streamed_motion_fits_are_fit_motions_on_all_the_rays():
    rng = np.random.default_rng(3)
    n_frames, r_tip = 300, 40.0
    stream = c1_motion.MotionStream(r_tip)
    frame, phi, radius, kind = [], [], [], []
    for j in range(n_frames):
        parts = []
        for k, r0, n in ((c1_motion.RIM, 20.0, rng.integers(0, 40)), (c1_motion.TIP, r_tip, rng.integers(0, 60))):
            p = np.sort(rng.random(n))
            d = rng.normal(0, 0.3, 2)
            rad = r0 + d[0] * np.cos(TWO_PI * p) + d[1] * np.sin(TWO_PI * p) + rng.normal(0, 0.05, n)
            parts.append((p, rad, k))
            frame.append(np.full(n, j))
            phi.append(p)
            radius.append(rad)
            kind.append(np.full(n, k, np.int8))
        stream.add(*parts)
    want = c1_motion.fit_motions(np.concatenate(frame), np.concatenate(phi), np.concatenate(radius),
                                 np.concatenate(kind), n_frames, r_tip)
    for got, w in zip(stream.result(), want):
        np.testing.assert_array_equal(got, w)
