"""The C1 solvers on a phone's wandering frame timestamps (``harness synth --frame-jitter-ms``).

A phone stamps each frame with its own time; the timestamps wander by a
fraction of a millisecond around ``j / f_fr``. The scored IAS of frame ``j``
is the mean speed over ``[t_j - T/2, t_j + T/2]`` at its real ``t_j``:
``c1_best`` reads the window's start on its angle law instead of taking the
previous frame's window end (``solvers._c1_post.ias_from_angles``). Measured
on the tiny preset, seed 0, 0.5 ms RMS: E 7.3e-7 (7.8e-7 without the
wander); with the real times ignored, 6.0e-4.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.synth.contest import synthesize
from solvers import _c1_post, c1_best

#: E bound (a fraction) of c1_best on the wandering tiny contest: ~10x the measured 7.3e-7.
BOUND_E = 1e-5


@pytest.fixture(scope="module")
def wandering(tmp_path_factory):
    root = synthesize(tmp_path_factory.mktemp("c1jitter") / "contest", "tiny", seed=0, challenges=("c1",),
                      frame_jitter_s=5e-4)
    truth = np.genfromtxt(root / "truth" / "C1_frames.csv", delimiter=",", names=True)
    return root / "videos" / "C1_mute.mp4", truth


def e_of(out_dir, truth) -> float:
    csv = np.genfromtxt(out_dir / "C1.csv", delimiter=",", names=True)
    assert np.allclose(csv["t"], truth["t"], atol=2e-6)     # the solver reports the real frame times
    ref = truth["ias_hz"]
    return float(np.sum((np.abs(csv["ias_hz"]) - ref) ** 2) / np.sum(ref ** 2))


def test_c1_best_scores_each_frame_on_its_own_window(wandering, tmp_path):
    video, truth = wandering
    assert np.std(truth["t"] - truth["j"] / 30.0) > 3e-4
    c1_best.solve_c1(video, tmp_path)
    assert e_of(tmp_path, truth) < BOUND_E


def test_the_bound_fails_a_solver_that_ignores_the_real_times(wandering, tmp_path, monkeypatch):
    video, truth = wandering
    regular = _c1_post.ias_from_angles

    def as_if_regular(m_end, m_start0, f_fr_hz, t_s=None):
        return regular(m_end, m_start0, f_fr_hz)

    monkeypatch.setattr(c1_best, "ias_from_angles", as_if_regular)
    c1_best.solve_c1(video, tmp_path)
    assert e_of(tmp_path, truth) > 10 * BOUND_E
