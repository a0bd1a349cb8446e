"""The C2 solver (paper Sec. 4.2) on simulated beam-position matrices and small rendered videos."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.errors import HarnessError
from solvers.lib import c2_core as lib
from solvers.lib import savgol
from solvers import c2_unfold
from models.beam import render_video, simulate_views


def make_views(**kw):
    sims, truth = simulate_views(**kw)
    return [lib.View(n, w, x, truth.n_image_columns, truth.f_fr_hz) for n, w, x in sims], truth


@pytest.fixture(scope="module")
def rtl():
    return make_views()


def test_coherence_closed_form_matches_a_grid_over_alpha():
    rng = np.random.default_rng(3)
    At, pt = rng.random((40, 7)), rng.uniform(-9, 9, (40, 7))
    rho, alpha = lib.coherence(At, pt, rigid=False)  # the paper's rho
    grid = np.linspace(0, np.pi, 20001)
    energy = ((At[:, :, None] * np.cos(pt[:, :, None] + grid)) ** 2).sum(axis=0)
    np.testing.assert_allclose(rho, energy.max(axis=1) / (At ** 2).sum(axis=0), atol=1e-7)
    np.testing.assert_allclose(alpha, grid[energy.argmax(axis=1)], atol=1e-3)
    in_phase = np.full_like(pt, 0.3) + np.pi * (rng.random((40, 7)) > 0.5)
    np.testing.assert_allclose(lib.coherence(At, in_phase)[0], 1.0)
    # the rigid-motion-blind rho: a uniform complex offset (base motion) leaves a real ODS real
    z = At * np.exp(1j * in_phase) + (0.4 + 0.7j) * At.mean()
    assert lib.coherence(np.abs(z), np.angle(z), rigid=False)[0].max() < 0.99
    np.testing.assert_allclose(lib.coherence(np.abs(z), np.angle(z), rigid=True)[0], 1.0)


def test_phi2_is_the_second_cantilever_mode():
    from models.beam import phi2
    xi = np.linspace(0, 1, 2001)
    y = phi2(xi)
    assert y[0] == pytest.approx(0, abs=1e-12) and y[-1] == pytest.approx(1)
    assert np.count_nonzero(np.diff(np.sign(y[1:]))) == 1  # one node: the 2nd mode
    assert xi[2:][np.diff(np.sign(y[1:])) != 0][0] == pytest.approx(0.783, abs=0.002)


def analyse_and_check(views, truth, tol_hz=0.1):
    res = c2_unfold.analyse(views, truth.f_fr_hz)
    assert res["scan_direction"] == truth.direction
    assert res["shutter_hz"] == pytest.approx(truth.f_sh_hz, rel=0.01)
    for name in ("direct", "shadow"):
        assert (res["views"][name]["S"], res["views"][name]["N"]) == (-1, 2)
        assert res["modes_hz"][name] == pytest.approx(truth.modes_hz[name], abs=tol_hz)
    return res


def test_matrices_rtl_sn_fsh_and_modes(rtl):
    res = analyse_and_check(*rtl)
    # beyond the paper: the constant-drive fit beats the envelope peak during the sweep
    truth = rtl[1]
    for name in ("direct", "shadow"):
        v = res["views"][name]
        assert v["fit_ok"]
        assert abs(res["modes_hz"][name] - truth.modes_hz[name]) < abs(v["peak_hz"] - truth.modes_hz[name])
    # the flipped direction fits worse overall (and needs S = +1 to mimic 2 N f_fr - f)
    ds = res["direction_scores"]
    joint = {d: ds[d]["direct"]["rho"] + ds[d]["shadow"]["rho"] for d in ds}
    assert joint["ltr"] < joint["rtl"] - 0.005
    assert ds["ltr"]["direct"]["S"] == 1
    # ltr mimics f with 2 N f_fr - f: it needs a smaller readout (a larger f_sh), near c f / (2 N f_fr - f)
    assert ds["ltr"]["readout_fraction"] < ds["rtl"]["readout_fraction"] - 0.02


def test_rigid_blind_rho_and_gate_beat_the_papers_rho_under_base_motion():
    views, truth = make_views(base_px=0.4, n_image_columns=120, noise_px=0.02, seed=2)
    ours = c2_unfold.analyse(views, truth.f_fr_hz)
    paper = c2_unfold.analyse(views, truth.f_fr_hz, paper=True)
    err = {k: abs(r["shutter_hz"] / truth.f_sh_hz - 1) for k, r in (("ours", ours), ("paper", paper))}
    assert err["ours"] < 0.005 < err["paper"]


def test_matrices_ltr_other_shutter_and_modes():
    analyse_and_check(*make_views(direction="ltr", readout=0.87, modes_hz=(58.9, 55.4), n_image_columns=120,
                                  clamp_right=False, seed=5, noise_px=0.1))


def test_forcing_a_wrong_shutter_or_direction_does_worse(rtl):
    views, truth = rtl
    c_true = truth.f_fr_hz * truth.n_image_columns / truth.f_sh_hz
    good = lib.search(views)
    worse_fsh = lib.search(views, readouts=[c_true / 1.1], directions=("rtl",), refine=False)  # f_sh 10 % high
    flipped = lib.search(views, directions=("ltr",))
    assert good.score > worse_fsh.score + 0.01
    assert good.score > flipped.score + 0.005
    assert flipped.SN["direct"] != (-1, 2)

    def mode_error(cand):
        v = views[0]
        rho, _, At, pt = v.rho(*cand.SN["direct"], cand.direction, cand.readout)
        f = lib.instantaneous_frequency(At, pt, truth.f_fr_hz)
        return abs(lib.mode_frequency(At.mean(axis=0), f, truth.f_fr_hz)[0] - truth.modes_hz["direct"])

    assert mode_error(flipped) > 1.0  # 2 N f_fr - f: the mirror frequency


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    d = tmp_path_factory.mktemp("c2video")
    sims, truth = simulate_views(amp_px=0.06, noise_px=0.0, n_image_columns=128, duration_s=20.0,
                                 sweep=((0, 60), (2, 60), (19, 53.8)))
    return render_video(d / "C2.mp4", sims, truth, height=224), truth


@pytest.mark.slow
def test_video_end_to_end(video, tmp_path):
    path, truth = video
    c2_unfold.solve_c2(path, tmp_path)
    doc = json.loads((tmp_path / "C2.json").read_text())
    assert doc["scan_direction"] == "rtl"
    assert doc["shutter_hz"] == pytest.approx(truth.f_sh_hz, rel=0.01) and not doc["readout_at_bound"]
    for name in ("direct", "shadow"):
        assert (doc["views"][name]["S"], doc["views"][name]["N"]) == (-1, 2)
        assert doc["modes_hz"][name] == pytest.approx(truth.modes_hz[name], abs=0.1)
        sigma = doc["modes_sigma_hz"][name]  # the solver's own uncertainty: honest within 3 of it
        assert 0 < sigma < 0.5 and abs(doc["modes_hz"][name] - truth.modes_hz[name]) <= 3 * sigma
    assert doc["views"]["direct"]["center_row"] < doc["views"]["shadow"]["center_row"]
    assert doc["views"]["direct"]["passes"] == 1  # the narrow crops were enough
    lines = (tmp_path / "C2.csv").read_text().splitlines()
    assert lines[0] == "t,f_hz,view" and len(lines) == 1 + len(truth.f_frames_hz)
    t, f, view = zip(*(ln.split(",") for ln in lines[1:]))
    f, view = np.array(f, float), np.array(view)
    # where a view resonates, the per-frame frequency follows the drive
    moving = np.abs(np.array(f) - truth.f_frames_hz) < 0.5
    assert moving.mean() > 0.5
    assert set(view) == {"direct", "shadow"}


@pytest.mark.slow
def test_a_beam_outgrowing_the_narrow_crop_is_read_again_with_the_full_crop(tmp_path):
    # far from resonance at the start (64 Hz), the band is thin; at resonance the beam swings beyond it
    sims, truth = simulate_views(amp_px=0.25, noise_px=0.0, n_image_columns=128, duration_s=20.0,
                                 sweep=((0, 64), (2, 64), (19, 53.8)))
    path = render_video(tmp_path / "wide.mp4", sims, truth, height=320, rows=(0.3, 0.7), thickness_px=2.5)
    doc, _ = c2_unfold.solve(path)
    for name in ("direct", "shadow"):
        v = doc["views"][name]
        assert v["passes"] == 2 and v["fast_rows"] != v["rows"]
        assert (v["S"], v["N"]) == (-1, 2)
        assert doc["modes_hz"][name] == pytest.approx(truth.modes_hz[name], abs=0.1)
    assert doc["shutter_hz"] == pytest.approx(truth.f_sh_hz, rel=0.01)


@pytest.mark.slow
def test_cli(video, tmp_path, capsys):
    path, _ = video
    assert c2_unfold.main(["--video", str(path), "--out", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["solver"] == "c2_unfold"
    assert c2_unfold.main(["--video", str(tmp_path / "missing.mp4"), "--out", str(tmp_path)]) == 2


def test_uniform_gray_video_has_no_beam(tmp_path):
    sims, truth = simulate_views(n_image_columns=64, duration_s=4.0)
    path = render_video(tmp_path / "gray.mp4", sims, truth, height=96, blank=True)
    with pytest.raises(HarnessError, match="no beam found"):
        c2_unfold.solve_c2(path, tmp_path / "out")
    assert not (tmp_path / "out" / "C2.json").exists()


def test_still_beam_is_no_vibration(tmp_path):
    sims, truth = simulate_views(n_image_columns=96, duration_s=5.0, amp_px=0.0, noise_px=0.0)
    path = render_video(tmp_path / "still.mp4", sims, truth, height=128)
    with pytest.raises(HarnessError, match="no beam vibration found"):
        c2_unfold.solve_c2(path, tmp_path / "out")


def test_too_short_video(tmp_path):
    sims, truth = simulate_views(n_image_columns=64, duration_s=1.0)
    path = render_video(tmp_path / "short.mp4", sims, truth, height=96)
    with pytest.raises(HarnessError, match="too short"):
        c2_unfold.solve_c2(path, tmp_path / "out")


@pytest.mark.parametrize("direct_row, shadow_row", [(30, 70), (70, 30)])
def test_find_bands_darker_band_is_direct_wherever_it_lies(direct_row, shadow_row):
    img = np.full((4, 100, 80), 200, np.uint8)
    img[:, direct_row - 2:direct_row + 2, 10:70] = 40
    img[:, shadow_row - 3:shadow_row + 3, 8:68] = 150
    direct, shadow = c2_unfold.find_bands(img)
    assert (direct.name, shadow.name) == ("direct", "shadow")
    assert direct.center == pytest.approx(direct_row - 0.5, abs=0.6)
    assert shadow.center == pytest.approx(shadow_row - 0.5, abs=0.6)
    assert (direct.x0, direct.x1) == (10, 70) and (shadow.x0, shadow.x1) == (8, 68)
    assert direct.y0 <= direct_row - 10 and direct.y1 >= direct_row + 10 and shadow.y0 <= shadow_row - 10
    assert max(direct.y0, shadow.y0) >= min(direct.y1, shadow.y1)  # the crops do not overlap
    pos = c2_unfold.column_positions(img[0, direct.y0:direct.y1, direct.x0:direct.x1], direct)
    np.testing.assert_allclose(pos + direct.y0, direct_row - 0.5)


def test_jittered_frames_phase_consistent_with_their_real_times():
    # a 58.6 Hz column motion sampled at 30 fps with 0.5 ms RMS timestamp jitter: the Hilbert phase along the
    # frames keeps about half of 2 pi f e_j; corrected for {S, N} = (-1, 2) it follows the real times
    rng = np.random.default_rng(5)
    n, f = 1200, 58.6
    t = np.arange(n) / 30.0 + np.concatenate([[0.0], rng.normal(0, 5e-4, n - 1)])
    w = np.cos(2 * np.pi * f * t[None, :] + np.array([[0.3], [0.3 + np.pi]]))
    v = lib.View("direct", w, np.array([10.0, 20.0]), 64, 30.0, t_s=t)
    assert not v.regular and v.corrected(-1, 2) is not v
    inner = slice(100, -100)

    def phase_error(view):
        p = -view.phi[0] + 2 * np.pi * 2 * np.arange(n)  # unfolded: S = -1, N = 2
        r = (p - 2 * np.pi * f * t)[inner]
        return np.std(r - np.median(r))

    assert phase_error(v) > 0.1
    assert phase_error(v.corrected(-1, 2)) < 0.01
    regular = lib.View("direct", w, np.array([10.0, 20.0]), 64, 30.0)
    assert regular.regular and regular.corrected(-1, 2) is regular and np.all(regular.gain == 1.0)


def test_jitter_correction_holds_for_a_large_jitter_phase():
    # 125.3 Hz at 60 fps with 1 ms RMS jitter: beta = 2 pi f e_j ~0.8 rad RMS, peaks past 2 rad (where the
    # linearised fixed point it replaced diverged); the local fit at the real times is exact in beta
    rng = np.random.default_rng(6)
    n, f = 1200, 125.3
    t = np.arange(n) / 60.0 + np.clip(rng.normal(0, 1e-3, n), -1 / 240, 1 / 240)
    w = np.cos(2 * np.pi * f * t[None, :] + np.array([[0.3], [0.3 + np.pi]]))
    v = lib.View("direct", w, np.array([10.0, 20.0]), 64, 60.0, t_s=t)
    c = v.corrected(1, 2)
    assert 0.6 < c.jitter_phase_rms_rad < 1.0
    p = c.phi[0] + 2 * np.pi * 2 * np.arange(n)  # unfolded: S = +1, N = 2
    r = (p - 2 * np.pi * f * t)[100:-100]
    assert np.std(r - np.median(r)) < 0.01


def test_a_mode_sigma_is_the_track_noise_at_the_peak_and_the_fit_to_peak_distance():
    from solvers.lib.c2_sigma import mode_sigma_hz

    rng = np.random.default_rng(4)
    f = 58.0 + 0.2 * rng.standard_normal(600)
    assert mode_sigma_hz(f, 300, 30.0, 16, 58.0, 58.0) == pytest.approx(0.2 / 4, rel=0.25)
    assert mode_sigma_hz(np.full(600, 58.0), 300, 30.0, 16, 58.0, 58.3) == pytest.approx(0.3)


@pytest.mark.parametrize("n, window, seed", [(40, 15, 0), (600, 15, 1), (31, 31, 2), (200, 7, 3)])
def test_savgol_derivatives_match_scipy_and_are_exact_on_a_cubic(n, window, seed):
    from scipy.signal import savgol_filter

    dt = 1 / 30
    y = np.cumsum(np.random.default_rng(seed).normal(size=n))
    for k, d in enumerate(savgol.savgol_derivatives(y, window, 3, 3, dt)):
        ref = savgol_filter(y, window, 3, deriv=k, delta=dt)
        np.testing.assert_allclose(d, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    t = np.arange(n) * dt  # a cubic is its own fit, ends included: its derivatives exactly
    cubic = [2 - t + 0.5 * t ** 3, -1 + 1.5 * t ** 2, 3 * t]
    for d, want in zip(savgol.savgol_derivatives(cubic[0], window, 3, 3, dt), cubic):
        np.testing.assert_allclose(d, want, atol=1e-8 * np.abs(want).max())


def test_column_positions_weigh_the_darkness_below_the_rounded_level():
    # a column of background 200, threshold 9.6: level round(190.4) = 190; pixels 180 and 170 at rows 2 and 5
    band = c2_unfold.Band("direct", 0, 8, 0, 8, 0, 1, 3.0, 50.0, np.array([200.0], np.float32), 9.6)
    crop = np.full((8, 1), 195, np.uint8)
    crop[2], crop[5] = 180, 170  # weights 10 and 20; 195 is brighter than the level: weight 0
    assert c2_unfold.column_positions(crop, band)[0] == pytest.approx((2 * 10 + 5 * 20) / 30)
    assert np.isnan(c2_unfold.column_positions(np.full((8, 1), 191, np.uint8), band)[0])  # nothing below 190
