"""End-to-end tests of the C1 solvers on a tiny synthetic contest video (harness.synth.c1, preset "tiny").

Bounds are set to fail broken solvers: a flipped scan direction, ``f_sh``
off by 10 %, a tracker that does not unfold the wagon wheel, a singular-feature
tracker that unwraps its angle modulo one blade or puts it at the frame time
instead of its own column's.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from harness import io
from harness.errors import HarnessError
from harness.synth import c1 as synth_c1
from solvers import c1_best, c1_frame_to_frame, c1_recursive, c1_single_frame
from models.fan import FanModel, truth, write_model_video
from solvers.lib.c1_speed import lattice_fits, mark_speed_rough
from solvers.lib.c1_pipeline import analyse, main

SOLVERS = (c1_frame_to_frame, c1_recursive, c1_single_frame, c1_best)
#: E bounds (%) on the tiny video, where the solvers reach ~1.5e-2 % (frame to frame: the singular feature, a
#: screw mark of 2.4 px radius; 6e-2 % on the 25 fps variant below, whose feature is lost for 14 frames),
#: ~4e-4 % (recursive), ~1e-3 % (single frame), ~1e-4 % (best).
BOUNDS = {"c1_frame_to_frame": 0.15, "c1_recursive": 0.01, "c1_single_frame": 0.05, "c1_best": 0.002}


def truth_ias(m: FanModel, t) -> np.ndarray:
    """Signed reference IAS of the test model at the frame times ``t``."""
    return truth(m)[1][: len(t)]


def error_pct(candidate, ref) -> float:
    """The paper's E (Sec. 3.5) on the frame grid, candidate scored on its magnitude."""
    return float(np.sum((np.abs(candidate) - ref) ** 2) / np.sum(ref ** 2) * 100)


@pytest.fixture(scope="module")
def contest(synthetic_contest):
    d = synthetic_contest("tiny", seed=3, challenges=("c1",))
    frames = np.genfromtxt(d / "truth" / "C1_frames.csv", delimiter=",", names=True)
    truth = json.loads((d / "truth" / "C1_params.json").read_text())
    return d / "videos" / "C1.mp4", frames, truth


@pytest.fixture(scope="module")
def analyses(contest):
    video, _, _ = contest
    return {1: analyse(video, n_rings=1), c1_best.N_RINGS: analyse(video, n_rings=c1_best.N_RINGS, quadratic=True)}


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.NAME)
def test_solver_writes_outputs_within_bound(solver, contest, tmp_path):
    video, frames, truth = contest
    solver.solve_c1(video, tmp_path)
    out = np.genfromtxt(tmp_path / "C1.csv", delimiter=",", names=True)
    assert out.dtype.names == ("t", "ias_hz", "ias_sigma_hz") and np.all(out["ias_sigma_hz"] > 0)
    assert np.allclose(out["t"], io.frame_times_s(video), atol=1e-6)
    e = error_pct(out["ias_hz"], np.abs(frames["ias_hz"]))
    assert e <= BOUNDS[solver.NAME], f"{solver.NAME}: E = {e:.4f} %"
    meta = json.loads((tmp_path / "C1.json").read_text())
    assert meta["scan_direction"] == truth["scan_direction"]
    assert meta["n_blades"] == truth["n_blades"] and meta["n_holes"] == truth["n_holes"]
    assert meta["f_sh_hz"] == pytest.approx(truth["f_sh_hz"], rel=0.02)
    assert meta["solver"] == solver.NAME and solver.PAPER_SECTION
    assert (tmp_path / "C1_centre.csv").exists()


@pytest.mark.slow
def test_streaming_fits_equal_the_fits_after_the_stream(analyses):
    a = analyses[c1_best.N_RINGS]
    again = lattice_fits(a.track, a.geo, quadratic=True)
    assert np.array_equal(again.theta, a.fits.theta) and np.array_equal(again.curv, a.fits.curv)


@pytest.mark.slow
def test_estimated_parameters_and_centre(analyses, contest):
    video, frames, truth = contest
    a = analyses[c1_best.N_RINGS]
    assert a.direction == "rtl"
    assert a.f_sh_hz == pytest.approx(truth["f_sh_hz"], rel=0.015)
    centre = np.genfromtxt(video.parents[1] / "truth" / "C1_centre.csv", delimiter=",", names=True)
    err = np.hypot(a.track.centre[:, 0] - centre["x_px"], a.track.centre[:, 1] - centre["y_px"])
    assert np.median(err) < 0.6


@pytest.mark.slow
def test_single_frame_needs_the_right_f_sh_and_direction(analyses, contest):
    _, frames, _ = contest
    a = analyses[1]
    ref = np.abs(frames["ias_hz"])
    good = error_pct(c1_single_frame.single_frame_ias(a), ref)
    off = error_pct(c1_single_frame.single_frame_ias(a, f_sh_hz=1.1 * a.f_sh_hz), ref)
    assert off > 0.5 and off > 10 * good
    # A flipped scan direction flips the single-frame sign (|IAS| alone cannot see it, the
    # rotation sense from the singular mark does): the signed error is then huge.
    signed_ref = frames["omega_hz"] if "omega_hz" in frames.dtype.names else -ref
    flipped = c1_single_frame.single_frame_ias(a, direction="ltr")
    assert np.sum((flipped - signed_ref) ** 2) / np.sum(signed_ref ** 2) > 1.0
    assert np.sum((c1_single_frame.single_frame_ias(a) - signed_ref) ** 2) / np.sum(signed_ref ** 2) < 0.01


@pytest.mark.slow
def test_recursive_must_unfold_the_wagon_wheel(analyses, contest):
    _, frames, _ = contest
    ref = np.abs(frames["ias_hz"])
    naive = error_pct(c1_recursive.recursive_ias(analyses[1], unfold=False), ref)
    assert naive > 20


@pytest.mark.slow
def test_frame_to_frame_samples_the_angle_law_at_the_feature_s_own_time(analyses, contest, monkeypatch):
    """Each frame's feature angle lies on the true angle law at ``t_j + i / f_sh`` (rms 0.0055 rev measured),
    not at the frame time ``t_j`` (rms 0.056 rev: half a frame at the fan's speed). The IAS, a difference
    of the law, hardly sees a constant delay (E 0.020 % instead of 0.015 %: as the paper says of the screw,
    Sec. 3.3.1), the angle law does."""
    video = contest[0]
    law = np.genfromtxt(video.parents[1] / "truth" / "C1_angle.csv", delimiter=",", names=True)

    def rms_off_the_law(a):
        t = c1_frame_to_frame.feature_time_s(a.track, a.geo, a.direction, a.f_sh_hz)
        theta, kept = c1_frame_to_frame.unwrap_feature(t, a.track.mark_shift,
                                                       a.track.mark_quality > c1_frame_to_frame.MIN_QUALITY)
        r = (theta - np.interp(t, law["t"], law["theta_rev"]))[kept]
        return float(np.sqrt(np.mean((r - np.median(r)) ** 2)))

    bound = 0.03
    assert rms_off_the_law(analyses[1]) < bound
    monkeypatch.setattr(c1_frame_to_frame, "feature_time_s", lambda track, geo, direction, f_sh_hz: track.t_s)
    assert rms_off_the_law(analyses[1]) > bound


@pytest.mark.slow
def test_frame_to_frame_bound_fails_a_feature_unwrapped_modulo_a_blade(analyses, contest, monkeypatch):
    """The feature's angle unwrapped modulo ``1/B`` as if it were a blade: the wagon wheel aliases it (E 92 %)."""
    _, frames, _ = contest
    monkeypatch.setattr(c1_frame_to_frame, "unwrap_period_rev", lambda geo: 1.0 / geo.n_blades)
    e = error_pct(c1_frame_to_frame.frame_to_frame_ias(analyses[1])[0], np.abs(frames["ias_hz"]))
    assert e > 10 * BOUNDS["c1_frame_to_frame"], e


@pytest.mark.slow
def test_best_beats_the_paper_single_frame(analyses, contest):
    _, frames, _ = contest
    ref = np.abs(frames["ias_hz"])
    best, info = c1_best.best_ias(analyses[c1_best.N_RINGS])
    assert error_pct(best, ref) < 0.3 * error_pct(c1_single_frame.single_frame_ias(analyses[1]), ref)
    assert error_pct(best, ref) < 0.6 * error_pct(c1_recursive.recursive_ias(analyses[1]), ref)
    assert info["t_plus_half_T_inside_rotor_scan"]


VARIANTS = {
    "ltr": {"scan_direction": "ltr"},
    # nothing of the preset assumed: other frame rate, scan ratio, blade and hole counts
    "other_camera_and_fan": {"f_fr_hz": 25.0, "shutter_ratio": 0.8, "f_sh_hz": 25.0 * 128 / 0.8, "n_blades": 7,
                             "n_holes": 5},
    # no still start: the singular mark sets the wagon-wheel branch and votes for the direction
    "no_still_start": {"speed_knots": ((0.0, -2.0), (1.0, -4.0), (2.5, -8.0), (5.0, -8.0))},
}


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_camera_and_fan_parameters_are_estimated(variant, tmp_path):
    params = dataclasses.replace(synth_c1.params_for("tiny", duration_s=3.6), **VARIANTS[variant])
    synth_c1.generate(params, seed=5, video_path=tmp_path / "C1.mp4", truth_dir=tmp_path / "truth")
    ref = np.abs(np.genfromtxt(tmp_path / "truth" / "C1_frames.csv", delimiter=",", names=True)["ias_hz"])
    a = analyse(tmp_path / "C1.mp4", n_rings=c1_best.N_RINGS, quadratic=True)
    assert (a.direction, a.geo.n_blades, a.geo.n_holes) == (params.scan_direction, params.n_blades, params.n_holes)
    assert a.geo.fps_hz == params.f_fr_hz
    assert a.f_sh_hz == pytest.approx(params.f_sh_hz, rel=0.01)
    assert error_pct(c1_best.best_ias(a)[0], ref) < BOUNDS["c1_best"]
    assert error_pct(c1_recursive.recursive_ias(a), ref) < BOUNDS["c1_recursive"]
    f2f = analyse(tmp_path / "C1.mp4", n_rings=1)
    assert error_pct(c1_frame_to_frame.frame_to_frame_ias(f2f)[0], ref) < BOUNDS["c1_frame_to_frame"]


@pytest.mark.slow
def test_strong_ellipse_keeps_the_singular_mark(tmp_path):
    """A 6 % ellipse (noisy-tiny's view at scale 0.2, 2.5 s): the mark's rings are circles on the rotor.

    Sampled on image circles, the disc's round features gave a half-turn pattern fixed in the
    image that outweighed the mark: its shift jumped by half a turn, the direction vote fell
    to -0.18 and ``f_sh`` came out at -11 300 Hz (true 7 021), E = 41 %.
    """
    params = synth_c1.params_for("noisy-tiny", scale=0.2, duration_s=2.5)
    synth_c1.generate(params, seed=0, video_path=tmp_path / "C1.mp4", truth_dir=tmp_path / "truth")
    frames = np.genfromtxt(tmp_path / "truth" / "C1_frames.csv", delimiter=",", names=True)
    a = analyse(tmp_path / "C1.mp4", n_rings=c1_best.N_RINGS, quadratic=True)
    assert a.geo.ellipse_eps > 0.05
    assert a.direction == params.scan_direction and a.diagnostics["direction_vote"] <= -0.9
    # the mark's rough speed follows the truth through the start-up (never off by half a turn per frame)
    w = mark_speed_rough(a.track)
    moving = np.flatnonzero(np.abs(frames["ias_hz"]) > 1.0)[:30]
    assert np.median(np.abs(w[moving] - frames["omega_hz"][moving])) < 0.5
    assert a.f_sh_hz == pytest.approx(params.f_sh_hz, rel=0.01)
    assert error_pct(c1_best.best_ias(a)[0], np.abs(frames["ias_hz"])) < BOUNDS["c1_best"]


@pytest.mark.slow
def test_numpy_model_fan_other_geometry(tmp_path):
    """The test model's fan (narrower blades, other radii, holes and stain elsewhere) is read as well,
    beside a bright object larger than the rotor."""
    m = FanModel(duration_s=3.0, speeds_hz=(-3.0, -7.0), bright_box=(8, 2, 122, 60))
    a = analyse(write_model_video(m, tmp_path / "m.mp4"), n_rings=c1_best.N_RINGS, quadratic=True)
    t = np.arange(a.track.t_s.size) / m.fps_hz
    ref = np.abs(truth_ias(m, t))
    assert (a.geo.n_blades, a.geo.n_holes, a.direction) == (m.n_blades, m.n_holes, m.direction)
    assert error_pct(c1_best.best_ias(a)[0], ref) < 0.01


def test_uniform_video_is_no_rotor(tmp_path):
    video = write_model_video(FanModel(duration_s=0.5), tmp_path / "gray.mp4", blank=True)
    with pytest.raises(HarnessError, match="no rotor"):
        c1_best.solve_c1(video, tmp_path / "out")
    assert main(["--video", str(video), "--out", str(tmp_path / "out")], c1_best.solve_c1, "c1_best") == 2
    assert not (tmp_path / "out" / "C1.csv").exists()


def test_too_short_video(tmp_path):
    video = write_model_video(FanModel(duration_s=0.2), tmp_path / "short.mp4")
    with pytest.raises(HarnessError, match="too short"):
        c1_single_frame.solve_c1(video, tmp_path / "out")


def test_fan_that_never_turns(tmp_path):
    video = write_model_video(FanModel(duration_s=1.0, speeds_hz=(0.0,)), tmp_path / "still.mp4")
    with pytest.raises(HarnessError, match="never moves"):
        c1_frame_to_frame.solve_c1(video, tmp_path / "out")
