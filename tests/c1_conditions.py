"""A C1 baseline on a synthetic condition: the video generated, the solver run in this process, E vs the truth
(no tests here; the condition tests of ``tests/test_synth_c1_*.py`` use it)."""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path

import numpy as np
import pandas as pd

from harness.scoring import e_score, trapezoid_weights
from harness.synth import c1


def baseline_e(solver: str, tmp_path: Path, seed: int = 0, preset: str = "tiny", scale: float | None = None,
               **knobs) -> float:
    """E (a fraction) of baseline ``solver`` on ``preset`` with ``knobs`` set, against the exact truth's IAS
    over the frames both cover."""
    p = dataclasses.replace(c1.params_for(preset, scale=scale), **knobs)
    c1.generate(p, seed=seed, video_path=tmp_path / "C1.mp4", truth_dir=tmp_path)
    importlib.import_module(f"solvers.{solver}").solve_c1(tmp_path / "C1.mp4", tmp_path)
    est, truth = pd.read_csv(tmp_path / "C1.csv"), pd.read_csv(tmp_path / "C1_frames.csv")
    n = min(len(est), len(truth))
    t = truth.t.to_numpy()[:n]
    return e_score(truth.ias_hz.to_numpy()[:n], np.abs(est.ias_hz.to_numpy()[:n]), trapezoid_weights(t))
