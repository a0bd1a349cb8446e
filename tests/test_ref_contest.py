"""End to end on the tiny synthetic contest: ``harness synth``, then ``harness references`` (tests/conftest.py)."""

import json

import numpy as np
import pytest
from harness_cli import run_harness


def _truth(path, column, t):
    data = np.genfromtxt(path, delimiter=",", names=True)
    j = np.round(t * 30.0).astype(int)
    return data[column][np.searchsorted(data["j"], j)]


@pytest.mark.slow
def test_references_of_the_tiny_synthetic_contest(tiny_contest):
    root = tiny_contest
    refs = root / "references"
    c1 = np.loadtxt(refs / "C1_ias.csv", delimiter=",", skiprows=1)
    truth = _truth(root / "truth" / "C1_frames.csv", "ias_hz", c1[:, 0])
    assert np.sum((c1[:, 1] - truth) ** 2) / np.sum(truth ** 2) < 1e-5  # measured 2.6e-6 (5 s, ~20 revolutions)
    c2 = np.loadtxt(refs / "C2_shaker.csv", delimiter=",", skiprows=1)
    f_true = _truth(root / "truth" / "C2_frames.csv", "f_hz", c2[:, 0])
    assert np.sqrt(np.mean((c2[:, 1] - f_true) ** 2)) < 0.01  # measured 0.0078 Hz
    meta = json.loads((refs / "meta.json").read_text())
    params = json.loads((root / "truth" / "C1_params.json").read_text())
    assert meta["c1"]["edges"]["count"] == params["zebra_edge_count"]
    assert abs(meta["c1"]["geometry"]["odd_ratio"] - params["odd_ratio"]) < 0.02
    assert json.loads((refs / "C2_modes.json").read_text())["declared"]


@pytest.mark.slow
def test_c2_of_the_c1_video_is_refused(tiny_contest, tmp_path):
    out = tmp_path / "out"
    p = run_harness("references", "c2", tiny_contest / "videos" / "C1.mp4", "--audio-lag-ms", 127, "-o", out)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "C1.mp4" in p.stderr and "a TTL or square wave, not a sine" in p.stderr and "references c1" in p.stderr
    assert not out.exists()


@pytest.mark.slow
def test_auto_lag_with_a_c1_output_only_leaves_c2_at_its_configured_lag(tiny_contest, tmp_path):
    frames = np.genfromtxt(tiny_contest / "truth" / "C1_frames.csv", delimiter=",", names=True)
    cand = tmp_path / "cand0.csv"
    cand.write_text("t,ias_hz\n" + "".join(f"{t:.9f},{v:.9f}\n" for t, v in zip(frames["t"], frames["ias_hz"])))
    out = tmp_path / "refs"
    p = run_harness("references", tiny_contest, "--audio-lag-ms", "auto", "--candidates", cand, "-o", out)
    assert p.returncode == 0, p.stderr
    meta = json.loads((out / "meta.json").read_text())
    assert meta["c1"]["lag"]["source"] == "auto" and abs(meta["c1"]["audio_lag_s"] - 0.127) < 0.003
    assert meta["c1"]["lag"]["sigma_s"] >= 0.5e-3  # the exact truth as the only output: the floor, not 0
    assert meta["c2"]["lag"]["source"] == "configured" and meta["c2"]["audio_lag_s"] == pytest.approx(0.127)
    assert "C2: " in p.stdout and "lag 127.0 ms (configured; auto needs a t,f_hz output" in p.stdout
