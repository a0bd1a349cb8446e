"""C2 synthesis, end to end: decode the generated tiny video and its soundtrack and check them on the truth."""

import csv
import json

import numpy as np
import pytest
from scipy import signal

from harness import io
from harness.synth import c2


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny C2 video (14 s, 130x230) with its truth, decoded once: gray frames and the soundtrack."""
    out = tmp_path_factory.mktemp("c2tiny")
    p = c2.params_for("tiny")
    table = c2.generate(p, seed=5, video_path=out / "C2.mp4", truth_dir=out / "truth")
    frames = np.stack([img for _, _, img in io.iter_frames(out / "C2.mp4", gray=True)])
    return {"params": p, "model": c2.C2Model(p), "table": table, "dir": out, "frames": frames,
            "audio": io.read_audio(out / "C2.mp4")}


def _centroids(frames: np.ndarray, model: c2.C2Model, view: str, gamma: float):
    """Sub-pixel darkness centroid of each beam column within a view's band, per decoded frame.

    What a solver can measure: luma back to linear light, darkness below the column's median, centroid.
    """
    g = model.geometry[view]
    amp, _ = model.max_abs_px(view)
    reach = amp + g["thickness_px"] + 4 * g["blur_px"] + 1
    r0, r1 = int(np.floor(g["row_px"] - reach)), int(np.ceil(g["row_px"] + reach)) + 1
    lo, hi = sorted((g["tip_x_px"], g["clamp_x_px"]))
    cols = np.arange(int(np.ceil(lo + 1)), int(np.floor(hi - 1)) + 1)
    y = frames[:, r0:r1][:, :, cols].astype(float)
    lin = (np.clip((y - 16.0) / 219.0, 0.0, 1.0)) ** gamma  # limited-range luma -> display value -> linear
    dark = np.clip(np.median(lin, axis=1, keepdims=True) - lin, 0.0, None)
    dark = np.where(dark > 0.15 * dark.max(axis=1, keepdims=True), dark, 0.0)
    rows = np.arange(r0, r1)[None, :, None]
    return cols, (dark * rows).sum(axis=1) / dark.sum(axis=1)


def _truth_rows(model, view, cols, n_frames, column_times):
    return np.stack([model.centre_row_px(view, cols, column_times(j)[cols]) for j in range(n_frames)])


@pytest.mark.slow
def test_beam_position_per_column_is_the_rolling_shutter_model(tiny):
    p, m, frames = tiny["params"], tiny["model"], tiny["frames"]
    assert frames.shape == (p.n_frames, p.height_px, p.width_px)
    i_rtl = p.width_px - 1 - np.arange(p.width_px)
    wrong = {"true": m.column_times_s,
             "ltr": lambda j: j / p.f_fr_hz + np.arange(p.width_px) / p.f_sh_hz,
             "f_sh +10%": lambda j: j / p.f_fr_hz + i_rtl / (1.1 * p.f_sh_hz),
             "f_sh -10%": lambda j: j / p.f_fr_hz + i_rtl / (0.9 * p.f_sh_hz),
             "global shutter": lambda j: np.full(p.width_px, j / p.f_fr_hz)}
    amp = c2.truth_table(p, m)["amp_direct_px"]
    big = amp > 0.5 * amp.max()  # frames where the beam swings by several pixels
    assert big.sum() > 30
    cols, measured = _centroids(frames, m, "direct", p.gamma)
    rms = {}
    for name, times in wrong.items():
        err = measured - _truth_rows(m, "direct", cols, p.n_frames, times)
        rms[name] = float(np.sqrt(np.mean(err[big] ** 2)))
    err_all = measured - _truth_rows(m, "direct", cols, p.n_frames, m.column_times_s)
    assert rms["true"] < 0.12, rms
    assert np.sqrt(np.mean(err_all ** 2)) < 0.12 and np.quantile(np.abs(err_all), 0.999) < 0.4
    for name in wrong:
        if name != "true":
            assert rms[name] > 4 * rms["true"], (name, rms)
    # the shadow: softer, fainter, still a fraction of a pixel
    cols_s, measured_s = _centroids(frames, m, "shadow", p.gamma)
    err_s = measured_s - _truth_rows(m, "shadow", cols_s, p.n_frames, m.column_times_s)
    assert np.sqrt(np.mean(err_s ** 2)) < 0.2


def _upward_crossings_s(x: np.ndarray, t0_s: float, rate_hz: float) -> np.ndarray:
    sos = signal.butter(2, [40.0, 80.0], btype="bandpass", fs=rate_hz, output="sos")
    y = signal.sosfiltfilt(sos, x)
    k = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    return t0_s + (k - y[k] / (y[k + 1] - y[k])) / rate_hz


@pytest.mark.slow
def test_soundtrack_gives_the_shaker_frequency_after_the_lag(tiny):
    p, audio = tiny["params"], tiny["audio"]
    assert audio.rate_hz == 48000 and audio.samples.shape[1] == 1
    assert len(audio.samples) / audio.rate_hz == pytest.approx(p.duration_s, abs=0.05)
    tc = _upward_crossings_s(audio.samples[:, 0].astype(float), audio.t0_s, audio.rate_hz) - p.audio_lag_s
    n = 6  # frequency over 6 cycles, at the video time of their middle
    f = n / (tc[n:] - tc[:-n])
    tm = 0.5 * (tc[n:] + tc[:-n])
    phase = c2.shaker_phase(p)
    truth = (phase(tc[n:]) - phase(tc[:-n])) / (tc[n:] - tc[:-n])
    inside = (tm > 0.3) & (tm < p.duration_s - 0.5)
    err = np.abs(f[inside] - truth[inside])
    assert np.median(err) < 0.01 and err.max() < 0.1
    still = (tm > 0.3) & (tm < 1.7)
    assert np.mean(f[still]) == pytest.approx(60.0, abs=2e-3)
    # the lag: upward crossings at the generator's phase 3/4, less the AC coupling's phase lead
    sel = (tc > 0.2) & (tc < 1.8)
    frac = (phase(tc[sel]) - 0.75 + 0.5) % 1.0 - 0.5
    lead = np.arctan(p.audio_highpass_hz / 60.0) / (2 * np.pi)
    assert (np.mean(frac) + lead) / 60.0 == pytest.approx(0.0, abs=1e-4)  # lag right within 0.1 ms
    assert np.std(frac) < 0.005


@pytest.mark.slow
def test_both_resonances_are_crossed_in_the_video(tiny):
    p, m, frames = tiny["params"], tiny["model"], tiny["frames"]
    f = c2.frame_frequencies_hz(p, np.arange(p.n_frames) / p.f_fr_hz)
    for view in c2.VIEWS:
        cols, c = _centroids(frames, m, view, p.gamma)
        swing = np.sqrt(np.mean((c - c.mean(axis=0)) ** 2, axis=1))  # what the video shows, per frame
        swing = np.convolve(swing, np.ones(9) / 9, mode="same")
        j = int(np.argmax(swing[10:-10])) + 10
        f_mode = p.mode(view)[0]
        assert f[j] == pytest.approx(f_mode, abs=0.5), (view, f[j])
        other = "shadow" if view == "direct" else "direct"
        assert abs(f[j] - p.mode(other)[0]) > 2.0


@pytest.mark.slow
def test_truth_files(tiny):
    p, d = tiny["params"], tiny["dir"]
    assert tiny["table"] == {"f_fr_hz": 30.0, "audio_lag_s": 0.127, "modes_hz": {"direct": 58.6, "shadow": 55.0}}
    with open(d / "truth" / "C2_frames.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["j", "t", "f_hz", "amp_direct_px", "amp_shadow_px"] and len(rows) == p.n_frames
    f = np.array([float(r["f_hz"]) for r in rows])
    assert np.allclose(f, c2.frame_frequencies_hz(p, np.arange(p.n_frames) / 30.0), atol=1e-8)
    amp = np.array([float(r["amp_direct_px"]) for r in rows])
    assert f[np.argmax(amp)] == pytest.approx(58.6, abs=0.5)
    amp_s = np.array([float(r["amp_shadow_px"]) for r in rows])
    assert f[np.argmax(amp_s)] == pytest.approx(55.0, abs=0.5)
    doc = json.loads((d / "truth" / "C2_params.json").read_text())
    assert doc["f_sh_hz"] == pytest.approx(p.f_sh_hz) and doc["scan_direction"] == "rtl"
    assert doc["modes"]["direct"] == {"f_hz": 58.6, "zeta": p.zeta_direct} and doc["audio_lag_s"] == 0.127
    assert doc["geometry"]["shadow"]["row_px"] > doc["geometry"]["direct"]["row_px"]
    assert c2.C2Params(**{k: (tuple(map(tuple, v)) if k == "shaker_knots" else tuple(v) if isinstance(v, list) else v)
                          for k, v in doc["params"].items()}) == p


def test_same_seed_same_frames_and_samples(tmp_path):
    p = c2.params_for("tiny", duration_s=1.5)
    decoded = []
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        c2.generate(p, seed=seed, video_path=tmp_path / f"{name}.mp4", truth_dir=tmp_path / name)
        frames = np.stack([img for _, _, img in io.iter_frames(tmp_path / f"{name}.mp4")])
        decoded.append((frames, io.read_audio(tmp_path / f"{name}.mp4").samples))
    (fa, sa), (fb, sb), (fc, sc) = decoded
    assert fa.shape == (45, p.height_px, p.width_px, 3)
    assert np.array_equal(fa, fb) and np.array_equal(sa, sb)
    assert not np.array_equal(fa, fc) and not np.array_equal(sa, sc)
    # rendering alone is seeded per frame: frame j does not depend on the frames before it
    m = c2.C2Model(p)
    f_late = next(c2.render_frames(p, seed=1, model=m, start=30, stop=31))
    f_all = list(c2.render_frames(p, seed=1, model=m))[30]
    assert np.array_equal(f_late, f_all)


def test_the_orchestrator_writes_a_c2_contest(tmp_path):
    from harness.contest import load_contest
    from harness.synth.contest import synthesize

    synthesize(tmp_path / "contest", "tiny", seed=0, duration_s=1.0, challenges=("c2",))
    contest = load_contest(tmp_path / "contest")
    spec = contest.challenges["c2"]
    assert spec.audio_lag_s == 0.127 and spec.modes_hz == {"direct": 58.6, "shadow": 55.0}
    assert (tmp_path / "contest" / "truth" / "C2_frames.csv").exists()
    assert io.probe(spec.video).n_frames == 30


@pytest.mark.slow
def test_the_papers_unfolding_finds_s_minus_1_n_2_on_both_views(tiny):
    """Sec. 4.2 steps (a)-(d) on the measured columns: only f = -f_alias + 2 f_fr recombines an in-phase ODS."""
    from scipy.signal import hilbert

    p, m, frames = tiny["params"], tiny["model"], tiny["frames"]
    j = np.arange(p.n_frames)
    t_1j = j / p.f_fr_hz
    alpha = np.linspace(0.0, np.pi, 60)
    for view in c2.VIEWS:
        cols, c = _centroids(frames, m, view, p.gamma)
        z = hilbert(c - c.mean(axis=0), axis=0)
        amp, phi = np.abs(z), np.unwrap(np.angle(z), axis=0)
        t_ij = t_1j[:, None] + (p.width_px - 1 - cols)[None, :] / p.f_sh_hz
        rho = {}
        for s in (-1, 1):
            for n in range(4):
                ph = s * phi + 2 * np.pi * n * j[:, None]
                pt = np.stack([np.interp(t_1j, t_ij[:, k], ph[:, k]) for k in range(len(cols))], axis=1)
                at = np.stack([np.interp(t_1j, t_ij[:, k], amp[:, k]) for k in range(len(cols))], axis=1)
                num = ((at[:, :, None] * np.cos(pt[:, :, None] + alpha)) ** 2).sum(axis=1).max(axis=1)
                rho[s, n] = float(np.mean((num / (at ** 2).sum(axis=1))[20:-20]))
        best = max(rho, key=rho.get)
        assert best == (-1, 2), (view, rho)
        assert rho[best] > 0.9 and all(v < rho[best] - 0.2 for k, v in rho.items() if k != best), (view, rho)
