"""End to end on a synthetic contest (after the merge: needs ``harness synth`` and ``harness.io``)."""

import json
import subprocess
import sys

import numpy as np
import pytest


def _harness(*args):
    return subprocess.run([sys.executable, "-m", "harness", *map(str, args)], capture_output=True, text=True)


def _truth(path, column, t):
    data = np.genfromtxt(path, delimiter=",", names=True)
    j = np.round(t * 30.0).astype(int)
    return data[column][np.searchsorted(data["j"], j)]


def test_references_of_the_tiny_synthetic_contest(tmp_path):
    pytest.importorskip("harness.io")
    pytest.importorskip("harness.commands.synth")
    root = tmp_path / "contest"
    p = _harness("synth", root, "--preset", "tiny")
    assert p.returncode == 0, p.stderr
    p = _harness("references", root)
    assert p.returncode == 0, p.stderr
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
