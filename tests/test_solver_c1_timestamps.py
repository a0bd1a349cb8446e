"""The C1 solvers on a phone's wandering frame timestamps (``harness synth --frame-jitter-ms``).

A phone stamps each frame with its own time; the timestamps wander by a
fraction of a millisecond around ``j / f_fr``. The scored IAS of frame ``j``
is the mean speed over ``[t_j - T/2, t_j + T/2]`` at its real ``t_j``:
``c1_best`` and ``c1_recursive`` read the window's start on their angle law
instead of taking the previous frame's window end
(``solvers._c1_post.ias_from_angles``); ``c1_frame_to_frame`` reads both ends
on its spline of the feature's angles at their own times. Measured on the
tiny preset, seed 0, 0.5 ms RMS, E (a fraction): c1_best 7.3e-7 (7.8e-7
without the wander; 6.0e-4 with the real times ignored), c1_recursive 3.5e-6
(3.4e-6; 6.9e-4), c1_frame_to_frame 4.9e-5 (1.1e-4).
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.synth.contest import synthesize
from solvers import _c1_post, c1_best, c1_frame_to_frame, c1_recursive

#: E bounds (a fraction) on the wandering tiny contest: ~7-10x the measured figures.
BOUND_E = {"c1_best": 1e-5, "c1_recursive": 3e-5, "c1_frame_to_frame": 5e-4}
SOLVERS = {"c1_best": c1_best, "c1_recursive": c1_recursive, "c1_frame_to_frame": c1_frame_to_frame}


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


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_each_frame_is_scored_on_its_own_window(wandering, tmp_path, name):
    video, truth = wandering
    assert np.std(truth["t"] - truth["j"] / 30.0) > 3e-4
    SOLVERS[name].solve_c1(video, tmp_path)
    assert e_of(tmp_path, truth) < BOUND_E[name]


@pytest.mark.parametrize("name", ["c1_best", "c1_recursive"])
def test_the_bound_fails_a_solver_that_ignores_the_real_times(wandering, tmp_path, monkeypatch, name):
    video, truth = wandering
    regular = _c1_post.ias_from_angles

    def as_if_regular(m_end, m_start0, f_fr_hz, t_s=None):
        return regular(m_end, m_start0, f_fr_hz)

    monkeypatch.setattr(SOLVERS[name], "ias_from_angles", as_if_regular)
    SOLVERS[name].solve_c1(video, tmp_path)
    assert e_of(tmp_path, truth) > 10 * BOUND_E[name]
