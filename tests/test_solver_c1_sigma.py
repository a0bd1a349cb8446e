"""The C1 baselines' self-reported uncertainty (solvers.lib.c1_sigma): its parts on known signals, and its
calibration on real synthetic videos (decoded mp4), still and shaken."""

import dataclasses
import json

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from harness import scoring
from harness.challenges.c1 import load_c1
from harness.synth import c1 as synth_c1
from solvers.lib import c1_sigma
from solvers.lib.c1_core import smoothing_spline_values
from solvers.lib.c1_speed import gain_standard_error

SOLVERS = ("c1_best", "c1_recursive", "c1_single_frame", "c1_frame_to_frame")


def test_scatter_gives_the_sigma_of_white_noise_on_a_smooth_speed():
    t = np.arange(900) / 30
    rng = np.random.default_rng(3)
    smooth = 5 + 3 * np.sin(2 * np.pi * 0.2 * t) + 0.3 * t
    for sigma in (0.002, 0.05):
        got = c1_sigma.scatter_sigma_hz(smooth + sigma * rng.standard_normal(t.size))
        assert np.median(got) == pytest.approx(sigma, rel=0.12)
    assert np.all(c1_sigma.scatter_sigma_hz(smooth) < 1e-3)  # a smooth speed alone has (almost) no scatter


def test_the_fans_once_a_turn_ripple_is_not_counted_as_the_speeds_error():
    """A speed ramping 2 -> 14 rev/s with a 0.7 % once-a-turn ripple (in angle, as the synthetic fan's) and white
    noise of 0.002 rev/s: the scatter alone reads the ripple (several times the noise), the scatter without its
    turn-locked part gives the noise."""
    f_fr, n = 30.0, 1200
    t = np.arange(n + 1) / f_fr                      # the frames' bounds
    base = 2.0 + 12.0 * t / t[-1]
    turns = np.cumsum(np.concatenate(([0.0], base[:-1] / f_fr)))
    angle = turns + 0.007 / (2 * np.pi) * np.sin(2 * np.pi * (turns + 0.15))
    ias = np.diff(angle) * f_fr + np.random.default_rng(1).normal(0, 0.002, n)
    plain = np.median(c1_sigma.scatter_sigma_hz(ias)[n // 2:])
    locked = np.median(c1_sigma.scatter_sigma_hz(ias, f_fr_hz=f_fr)[n // 2:])
    assert plain > 5 * 0.002 and locked == pytest.approx(0.002, rel=0.25)
    both = c1_sigma.frame_speed_sigma_hz(ias, f_fr)
    assert np.all(both >= c1_sigma.scatter_sigma_hz(ias, f_fr_hz=f_fr)) and np.median(both[n // 2:]) < 2 * 0.002


def test_what_the_single_frame_interpolation_loses_of_the_ripple_is_found_from_the_slopes():
    """A fan at 8 -> 14 rev/s with a 0.7 % once-a-turn ripple (in angle), seen as the single-frame baseline sees
    it: least-squares slopes of the angle over a circle's column times (radius 0.4 frame) about the centre
    column's time (0.46 frame after the frame's). Interpolated to the frame times, those slopes miss half
    the ripple; the model's loss is the true one to a few per cent, and nothing without a ripple or a turn."""
    f_fr, n, radius_s = 30.0, 900, 0.4 / 30.0
    t_fr = np.arange(n) / f_fr
    t_obs = t_fr + 0.46 / f_fr

    def turns(t):
        return 8.0 * t + 3.0 * t ** 2 / t_fr[-1]

    for ripple in (0.007, 0.0):
        def angle(t):
            return turns(t) + ripple / (2 * np.pi) * np.sin(2 * np.pi * (turns(t) + 0.15))

        phi = (np.arange(64) + 0.5) * np.pi / 64
        dt = radius_s * np.cos(phi)
        samples = np.stack([angle(t_obs + d) for d in dt])
        slopes = dt @ (samples - samples.mean(0)) / np.sum(dt ** 2)
        truth = (angle(t_fr + 0.5 / f_fr) - angle(t_fr - 0.5 / f_fr)) * f_fr
        lost = truth - np.interp(t_fr, t_obs, slopes)
        got = c1_sigma.interpolated_ripple_hz(t_obs, angle(t_obs), slopes, t_fr, radius_s, f_fr)
        inner = slice(15, -15)
        if ripple:
            assert np.sqrt(np.mean(lost[inner] ** 2)) > 0.2 * ripple * 11  # most of the ripple's speed is lost
            assert np.sqrt(np.mean((got - lost)[inner] ** 2)) < 0.05 * np.sqrt(np.mean(lost[inner] ** 2))
        else:
            assert np.sqrt(np.mean(got[inner] ** 2)) < 1e-5 * np.sqrt(np.mean(truth ** 2))
    # a still rotor (its angle constant) and noisy slopes: no turn to fit a ripple on, no loss
    noisy = np.random.default_rng(0).normal(0.0, 1e-3, n)
    assert not np.any(c1_sigma.interpolated_ripple_hz(t_obs, np.full(n, 0.3), noisy, t_fr, radius_s, f_fr))


def test_the_f_sh_gains_standard_error_is_that_of_mid_frame_speeds():
    """Mid-frame speeds (the mean of two frame-to-frame speeds, of white noise each) regressed on the slopes: the
    gain's spread over many draws is the standard error the regression reports (neighbours share half their noise,
    and a smooth speed's slopes are alike from one frame to the next)."""
    rng = np.random.default_rng(3)
    u = np.linspace(2e-4, 8e-4, 400)
    gains, errors = [], []
    for _ in range(300):
        w_f2f = rng.normal(0, 0.02, u.size + 1)
        w_mid = 4000.0 * u + 0.5 * (w_f2f[1:] + w_f2f[:-1])
        used = np.ones(u.size, bool)
        g = float(np.sum(w_mid * u) / np.sum(u ** 2))
        gains.append(g)
        errors.append(gain_standard_error(w_mid, u, used, g))
    assert np.median(errors) == pytest.approx(np.std(gains), rel=0.15)
    assert gain_standard_error(w_mid, u, np.zeros(u.size, bool), 4000.0) == np.inf


def test_the_angle_law_operator_is_the_spline_it_stands_for():
    rng = np.random.default_rng(1)
    t_obs = np.sort(rng.uniform(0, 3, 60))
    theta = np.cumsum(rng.uniform(0.05, 0.15, 60))
    frames, lam = np.arange(1, 89) / 30, 1e-4
    spline = CubicSpline(t_obs, smoothing_spline_values(t_obs, theta, lam), bc_type="natural")
    direct = (spline(frames + 1 / 60) - spline(frames - 1 / 60)) * 30
    assert c1_sigma.angle_law_operator(t_obs, lam, frames, 30.0) @ theta == pytest.approx(direct, abs=1e-9)


def test_the_angle_law_sigma_grows_with_the_noise_of_the_angles():
    rng = np.random.default_rng(2)
    t_obs = np.arange(150) / 30 + 0.01
    law = 2 * t_obs + 0.1 * np.sin(2 * np.pi * 0.5 * t_obs)
    frames = np.arange(150) / 30
    quiet, loud = (c1_sigma.angle_law_sigma_hz(t_obs, law + s * rng.standard_normal(150), frames, 30.0, 3.0)
                   for s in (1e-4, 1e-3))
    assert 5 < np.median(loud) / np.median(quiet) < 20


def test_an_error_locked_to_the_turn_is_found_in_the_residuals_and_white_noise_gives_little():
    """An angle law of 12 rev/s plus a once-a-turn term ``a sin(2 pi theta)``: fitted on the residuals of the
    smooth law, its per-frame IAS is the term's own, differenced over the frame period; on white noise of
    the same size the fitted term is about sqrt(2 / n) of it."""
    t_obs = np.arange(300) / 30 + 0.004
    frames = np.arange(300) / 30
    smooth = 12.0 * t_obs + 0.2 * np.sin(2 * np.pi * 0.3 * t_obs)
    a = 1e-3
    locked = c1_sigma.turn_locked_ias_hz(t_obs, smooth, a * np.sin(2 * np.pi * smooth), frames, 30.0)
    law = CubicSpline(t_obs, smooth)
    want = a * (np.sin(2 * np.pi * law(frames + 1 / 60)) - np.sin(2 * np.pi * law(frames - 1 / 60))) * 30
    assert np.sqrt(np.mean(want ** 2)) > 0.03               # 12 rev/s: the term is not smoothed away by a frame
    np.testing.assert_allclose(locked[1:-1], want[1:-1], atol=2e-3 * np.abs(want).max())
    noise = np.random.default_rng(3).standard_normal(300) * a / np.sqrt(2)
    white = c1_sigma.turn_locked_ias_hz(t_obs, smooth, noise, frames, 30.0)
    assert np.sqrt(np.mean(white ** 2)) < 0.25 * np.sqrt(np.mean(want ** 2))


@pytest.fixture(scope="module")
def shaken_runs(tmp_path_factory, tiny_contest):
    """Each C1 baseline run on the tiny contest's video (still) and on the tiny preset shaken by 1 and 3 px RMS
    over the checker background: ``{(condition, solver): (C1.csv read, C1.json, truth frames, truth f_sh)}``."""
    root = tmp_path_factory.mktemp("shaken")
    import importlib

    videos = {"still": (tiny_contest / "videos" / "C1_mute.mp4", tiny_contest / "truth")}
    for name, rms in (("shake1", 1.0), ("shake3", 3.0)):
        params = dataclasses.replace(synth_c1.params_for("tiny"), shake_rms_px=rms, background="checker")
        synth_c1.generate(params, seed=0, video_path=root / f"{name}.mp4", truth_dir=root / name)
        videos[name] = (root / f"{name}.mp4", root / name)
    out = {}
    for cond, (video, truth_dir) in videos.items():
        truth = np.genfromtxt(truth_dir / "C1_frames.csv", delimiter=",", names=True)
        f_sh = json.loads((truth_dir / "C1_params.json").read_text())["f_sh_hz"]
        for solver in SOLVERS:
            folder = root / cond / solver
            folder.mkdir(parents=True)
            importlib.import_module(f"solvers.{solver}").solve_c1(video, folder)
            out[cond, solver] = (load_c1(folder / "C1.csv"), json.loads((folder / "C1.json").read_text()), truth,
                                 f_sh)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("cond", ["still", "shake1"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_two_sigma_covers_90_to_99_percent_of_the_frames(shaken_runs, cond, solver):
    est, meta, truth, f_sh = shaken_runs[cond, solver]
    assert est["ias_sigma_hz"] is not None and est["ias_sigma_hz"].size == truth.size
    err = np.abs(est["ias_hz"]) - truth["ias_hz"]
    assert 0.90 <= scoring.coverage(err, est["ias_sigma_hz"]) <= 0.99
    assert abs(scoring.z_score(meta["f_sh_hz"], f_sh, meta["f_sh_sigma_hz"])) < 2
    assert meta["expect_e_above_2pct"] is False and meta["expected_e"] < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_the_quality_figure_says_so_where_e_exceeds_2_percent(shaken_runs, solver):
    est, meta, truth, _ = shaken_runs["shake3", solver]
    e = scoring.e_score(truth["ias_hz"], np.abs(est["ias_hz"]), scoring.trapezoid_weights(truth["t"]))
    assert e > 0.02  # the condition of the test: this baseline breaks at 3 px RMS of shake on the tiny frame
    assert meta["expect_e_above_2pct"] is True and meta["expect_e_above_2pct_because"]

