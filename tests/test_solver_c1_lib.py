"""Unit tests of the C1 building blocks on frames rendered by the numpy fan model (no video)."""

from __future__ import annotations

import numpy as np
import pytest

from solvers.lib import c1_core as lib
from models.fan import FanModel, angle_law, render_frame


@pytest.fixture(scope="module")
def still():
    m = FanModel(orbit_px=0.0, noise=0.0)
    return m, render_frame(m, 0, angle_law(m)).astype(np.float32)


def test_otsu_splits_two_levels():
    v = np.concatenate([np.full(500, 20.0), np.full(300, 220.0)])
    assert 20 < lib.otsu_threshold(v) < 220


def test_inscribed_circle_finds_the_centre(still):
    m, img = still
    thr = lib.otsu_threshold(img)
    cx, cy, r = lib.inscribed_circle(img, (m.cx + 3, m.cy - 2), thr, search_px=6, r_max=40, step_px=0.5)
    assert abs(cx - m.cx) < 0.4 and abs(cy - m.cy) < 0.4
    assert m.r_disc - 2 < r <= m.r_disc + 0.5


def test_dominant_count_of_blades_and_holes(still):
    m, img = still
    for rho, expected in ((40.0, m.n_blades), (m.r_holes, m.n_holes)):
        th, dx, dy = lib.circle_offsets(rho, lib.n_samples_for(rho))
        k, share = lib.dominant_count(lib.sample_bilinear(img, m.cx + dx, m.cy + dy))
        assert k == expected and share > 0.6


def test_ring_edges_are_sub_pixel():
    n = 200
    true = np.array([0.1234, 0.3987])
    k = np.arange(n) / n
    # edges two samples wide, as a bilinear ring sees a sharp image edge
    prof = 100 * (np.clip((k - true[0]) * n / 2 + 0.5, 0, 1) - np.clip((k - true[1]) * n / 2 + 0.5, 0, 1))
    th, pol = lib.ring_edges(prof, 50.0)
    assert list(pol) == [1, -1]
    assert np.allclose(th, true, atol=0.05 / n)


def test_fit_lattice_recovers_angle_and_slope_without_labels():
    rng = np.random.default_rng(3)
    b, slope, theta = 10, 2.3e-3, 0.0371
    x = rng.uniform(-60, 60, 40)
    lab = rng.integers(-5, 5, 40)
    th = np.mod(theta + lab / b + slope * x + rng.normal(0, 2e-4, 40), 1.0)
    t0, s, rms, n = lib.fit_lattice(th, x, b, slope_prior=0.8 * slope)
    assert n == 40 and rms < 5e-4
    assert abs(s - slope) < 2e-5
    assert abs(lib.wrap_half(t0 - theta, 1 / b)) < 2e-4


def test_unwrap_lattice_unfolds_the_wagon_wheel():
    t = np.arange(60) / 30
    true = -0.5 * 7.0 * t ** 2                      # up to 14 rev/s, far beyond f_fr / (2B)
    wrapped = np.mod(true, 0.1)
    prior = np.diff(true) * (1 + 0.05)               # a rough speed, 5 % off
    out = lib.unwrap_lattice(wrapped, 0.1, prior)
    assert np.allclose(out - out[0], true - true[0], atol=1e-9)


def test_circular_shift_of_a_singular_feature():
    n = 256
    rng = np.random.default_rng(0)
    rings = rng.normal(size=(3, n))
    shifted = np.roll(rings, 37, axis=1)
    s, q = lib.circular_shift(np.fft.rfft(rings, axis=1), np.fft.rfft(shifted, axis=1), n)
    assert abs(s - 37 / n) < 1e-6 and q > 0.99


def test_single_frame_slope_gives_the_speed_on_a_skewed_frame():
    """Sec. 3.4 on one rendered rolling-shutter frame: slope * f_sh = Omega (rtl: minus sign)."""
    m = FanModel(orbit_px=0.0, noise=0.0, speeds_hz=(-8.0,), t_still_s=0.0, ramp_s=0.01, hold_s=10.0,
                 ripple_rev=0.0)
    law = angle_law(m)
    j = 30
    img = render_frame(m, j, law).astype(np.float32)
    thr = lib.otsu_threshold(img)
    th_all, x_all = [], []
    for rho in (32.0, 40.0, 48.0):
        th, dx, dy = lib.circle_offsets(rho, lib.n_samples_for(rho))
        e, pol = lib.ring_edges(lib.sample_bilinear(img, m.cx + dx, m.cy + dy), thr)
        e = e[pol > 0]                                    # rising edges: one per blade
        th_all.append(e)
        x_all.append(m.cx + rho * np.cos(2 * np.pi * e))
    t0, slope, rms, n = lib.fit_lattice(np.concatenate(th_all), np.concatenate(x_all), m.n_blades,
                                        slope_prior=8.0 / m.f_sh_hz)
    omega = -slope * m.f_sh_hz
    assert n >= 25
    assert omega == pytest.approx(-8.0, rel=0.01)


def test_rim_rays_give_the_centre_and_the_ellipse():
    """A white disc squashed 3 % at 0.1 rev, shifted by (0.4, -0.3) px: rim fit and ellipse fit."""
    h, w, cx, cy, r0, eps, tilt = 120, 120, 60.4, 59.7, 30.0, 0.03, 0.1
    yy, xx = np.mgrid[:h, :w].astype(float)
    dx, dy = xx - cx, cy - yy
    a = 2 * np.pi * tilt
    u, v = dx * np.cos(a) + dy * np.sin(a), -dx * np.sin(a) + dy * np.cos(a)
    rr = np.hypot(u / (1 + eps / 2), v / (1 - eps / 2))
    img = (20 + 200 * np.clip(r0 - rr + 0.5, 0, 1)).astype(np.float32)
    phi, r, ox, oy = lib.ray_offsets(r0, 5.0, 96, dr=1.0)
    prof = lib.sample_bilinear(img, 60.0 + ox, 60.0 + oy)
    valid, rad = lib.outward_edges(prof, r, 120.0)
    assert valid.all()
    e, t, big_r = lib.fit_rim_ellipse(phi, rad)
    assert e == pytest.approx(eps, abs=0.004) and abs(lib.wrap_half(t - tilt, 0.5)) < 0.02
    ex, ey, _, n = lib.fit_circle_shift(phi, rad - lib.ellipse_radius_term(phi, e, t, big_r))
    assert n > 80 and abs(ex - 0.4) < 0.05 and abs(ey - 0.3) < 0.05      # ey: y up
    # rectification undoes the squash: points of the ellipse at body angles 0.2, 0.7 rev
    body = np.array([0.2, 0.7])
    pu = np.cos(2 * np.pi * (body - tilt)) * (1 + eps / 2)
    pv = np.sin(2 * np.pi * (body - tilt)) * (1 - eps / 2)
    seen = tilt + np.arctan2(pv, pu) / (2 * np.pi)
    assert np.allclose(lib.wrap_half(lib.rectify_angles(seen, eps, tilt) - body), 0, atol=1e-9)


def test_plane_offsets_invert_the_rectification():
    """Points of a rotor-plane circle seen through a 6 % ellipse: rectified back to their plane angles."""
    eps, tilt = 0.06, 0.21
    theta = np.linspace(0, 1, 37)
    dx, dy = lib.plane_offsets(10.0, theta, eps, tilt)
    seen = np.arctan2(-dy, dx) / (2 * np.pi)  # y up
    assert np.allclose(lib.wrap_half(lib.rectify_angles(seen, eps, tilt) - theta), 0, atol=1e-12)
    assert np.hypot(*lib.plane_offsets(10.0, np.array([tilt, tilt + 0.25]), eps, tilt)) == pytest.approx([10.3, 9.7])
    th, cx, cy = lib.circle_offsets(10.0, 64)  # no ellipse: the image circle
    assert np.allclose(np.hypot(cx, cy), 10.0) and np.allclose(lib.wrap_half(np.arctan2(-cy, cx) / (2 * np.pi) - th), 0, atol=1e-12)


def test_layout_edges_of_several_rings_at_once():
    prof_a = np.where((np.arange(100) >= 10) & (np.arange(100) < 30), 200.0, 20.0)
    prof_b = np.where((np.arange(60) >= 50) | (np.arange(60) < 5), 200.0, 20.0)   # wraps round
    lay = lib.RingLayout([100, 60], [110.0, 110.0])
    ring, th, rising = lib.layout_edges(np.concatenate([prof_a, prof_b]), lay)
    assert list(ring) == [0, 0, 1, 1]
    assert list(rising) == [True, False, False, True]
    assert np.allclose(th, [9.5 / 100, 29.5 / 100, 4.5 / 60, 49.5 / 60])


def test_f_sh_estimate_is_kept_only_when_physical():
    from solvers.lib.c1_speed import checked_f_sh

    full = 30.0 * 960
    f_sh, info = checked_f_sh(full / 0.923, full, 900)
    assert f_sh == full / 0.923 and info["f_sh_estimated"] and info["f_sh_ratio_fr_nc_over_fsh"] == 0.923
    for bad in (-full / 0.923, full / 1.3, full / 0.1, 0.0):
        f_sh, info = checked_f_sh(bad, full, 900)
        assert f_sh == full and not info["f_sh_estimated"], bad
        assert ("negative" in info["f_sh_note"]) == (bad < 0)


def test_smoothing_spline_values_equal_scipy():
    from scipy.interpolate import make_smoothing_spline

    rng = np.random.default_rng(0)
    t = np.arange(300) / 30 + rng.uniform(0, 0.004, 300)
    y = np.sin(3 * t) * t + rng.normal(0, 0.01, 300)
    for lam in (1e-7, 1e-4, 1e-1):
        assert np.allclose(lib.smoothing_spline_values(t, y, lam), make_smoothing_spline(t, y, lam=lam)(t),
                           rtol=0, atol=1e-9)


def test_smoothing_spline_trace_is_the_hat_matrix_trace_at_irregular_times():
    rng = np.random.default_rng(2)
    t = np.arange(40) / 30 + rng.normal(0, 7e-4, 40)  # a phone's wandering timestamps
    lams = [1e-9, 1e-6, 1e-4]
    hat_traces = [np.trace(np.array([lib.smoothing_spline_values(t, e, lam) for e in np.eye(t.size)]))
                  for lam in lams]
    assert np.allclose(lib.smoothing_spline_trace(t, lams), hat_traces, rtol=1e-9)


def test_the_recursion_predicts_with_the_real_time_steps():
    from solvers.lib.c1_speed import unwrap_recursive, unwrap_seeded

    rng = np.random.default_rng(0)
    t = np.arange(200) / 60 + rng.normal(0, 1.5e-3, 200)  # wander large next to a blade's period
    theta = 4.0 * np.clip(t - 0.3, 0, None) ** 2  # still, then up to 24 rev/s: 0.4 rev a frame
    period = 1 / 7
    wrapped = np.mod(theta, period)
    no_seeds = np.full(199, np.nan)
    for unwrapped in (unwrap_recursive(wrapped, period, t_s=t), unwrap_seeded(wrapped, period, no_seeds, t_s=t)):
        assert np.allclose(unwrapped - unwrapped[0], theta - theta[0], atol=1e-9)
    # predicted by the previous increment (frames taken 1/f_fr apart), the recursion slips
    assert not np.allclose(unwrap_seeded(wrapped, period, no_seeds) - wrapped[0], theta - theta[0], atol=1e-3)


def test_the_stain_follower_tracks_a_peak_across_wraps_and_coasts_when_it_fades():
    from solvers.lib.c1_stain import N_PHI, StainFollower, wrap_rev

    step_rev = 0.23                                   # more than a fifth of a turn per frame: wraps often
    k = np.arange(N_PHI)
    follower = StainFollower()
    for j in range(40):
        faint = j == 25                               # the stain lost; a faint spot 0.1 rev off: coast
        centre = (0.1 + j * step_rev + (0.1 if faint else 0.0)) % 1.0 * N_PHI
        d = wrap_rev((k - centre) / N_PHI) * N_PHI
        follower.update((0.3 if faint else 1.0) * np.exp(-0.5 * (d / 4.0) ** 2))
    angles = np.array(follower.angles_rev)
    expected = 0.1 + np.arange(40) * step_rev
    np.testing.assert_allclose(angles, expected, atol=1.0 / N_PHI)
    assert np.all(np.abs(wrap_rev(np.linspace(-3, 3, 101))) <= 0.5)
