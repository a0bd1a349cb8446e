"""The C1 solvers on a phone's wandering frame timestamps (``harness synth --frame-jitter-ms``).

A phone stamps each frame with its own time; the timestamps wander by a
fraction of a millisecond around ``j / f_fr``. The scored IAS of frame ``j``
is the mean speed over ``[t_j - T/2, t_j + T/2]`` at its real ``t_j``:
``c1_best`` and ``c1_recursive`` read the window's start on their angle law
instead of taking the previous frame's window end
(``solvers.lib.c1_speed.ias_from_angles``); ``c1_frame_to_frame`` reads both ends
on its spline of the feature's angles at their own times. Measured on the
tiny preset, seed 0, 0.5 ms RMS, E (a fraction): c1_best 7.3e-7 (7.8e-7
without the wander; 6.0e-4 with the real times ignored), c1_recursive 3.5e-6
(3.4e-6; 6.9e-4), c1_frame_to_frame 4.9e-5 (1.1e-4).

0.7 ms RMS on other presets (seed 3): every solver's ``f_sh`` and every step of the
wagon-wheel recursions predicted with speeds over the frames' real time steps
(``solvers.lib.c1_speed``; with the nominal ``1/f_fr`` the recursion slipped and ``f_sh``
came out 17 % high on noisy-tiny, or failed its check on ltr60-tiny), and the
feature's count of turns checked against the blade lattice (``c1_frame_to_frame``,
which lost two turns across the autofocus blur of pal25-tiny stored as the sensor reads
it). Measured E there (a fraction; before the fixes in brackets): ltr60-tiny best 9.9e-7,
recursive 6.9e-6 (4.1e-3), single frame 9.0e-6 (1.5e-2), frame to frame 2.0e-5; noisy-tiny
1.4e-6, 8.0e-6 (1.2e-3), 3.1e-5 (2.7e-2), 5.6e-5; tiny 8.9e-7, 3.5e-6, 9.8e-6, 8.1e-5
(1.8e-3); pal25-tiny stored as the sensor 6.8e-7, 4.5e-6, 9.3e-6, 9.1e-5 (2.8e-2).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from solvers import c1_best, c1_frame_to_frame, c1_recursive, c1_single_frame
from solvers.lib import c1_speed

pytestmark = pytest.mark.slow  # each test synthesises or shares a contest with wandering frame times, and solves it

#: E bounds (a fraction) on the wandering tiny contest: ~7-10x the measured figures.
BOUND_E = {"c1_best": 1e-5, "c1_recursive": 3e-5, "c1_frame_to_frame": 5e-4}
SOLVERS = {"c1_best": c1_best, "c1_recursive": c1_recursive, "c1_frame_to_frame": c1_frame_to_frame}


@pytest.fixture(scope="module")
def wandering(synthetic_contest):
    root = synthetic_contest("tiny", seed=0, challenges=("c1",), frame_jitter_s=5e-4)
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
    regular = c1_speed.ias_from_angles

    def as_if_regular(m_end, m_start0, f_fr_hz, t_s=None):
        return regular(m_end, m_start0, f_fr_hz)

    monkeypatch.setattr(SOLVERS[name], "ias_from_angles", as_if_regular)
    SOLVERS[name].solve_c1(video, tmp_path)
    assert e_of(tmp_path, truth) > 10 * BOUND_E[name]


#: Contests with 0.7 ms RMS of wander, seed 3 (a few seconds each).
JITTERED = {"ltr60-tiny": {"preset": "ltr60-tiny"}, "noisy-tiny": {"preset": "noisy-tiny"},
            "tiny": {"preset": "tiny"}, "pal25-tiny-sensor": {"preset": "pal25-tiny", "storage": "sensor"}}
#: E bounds (a fraction) on them: 5-10x the largest measured figure of each solver.
BOUND_E_JITTERED = {"c1_best": 1e-5, "c1_recursive": 6e-5, "c1_single_frame": 2.5e-4, "c1_frame_to_frame": 5e-4}
ALL_SOLVERS = {**SOLVERS, "c1_single_frame": c1_single_frame}


def jittered_contest(synthetic_contest, name: str):
    """The contest ``name`` of :data:`JITTERED`: seed 3, C1 only, 0.7 ms RMS of wander."""
    return synthetic_contest(seed=3, challenges=("c1",), frame_jitter_s=7e-4, **JITTERED[name])


@pytest.fixture(scope="module")
def jittered_runs(tmp_path_factory, synthetic_contest):
    """Each contest made once, each solver run once on it (lazily): ``get(contest, solver)``."""
    base = tmp_path_factory.mktemp("c1jitter7")
    contests, runs = {}, {}

    def get(contest: str, solver: str):
        if contest not in contests:
            root = jittered_contest(synthetic_contest, contest)
            truth = np.genfromtxt(root / "truth" / "C1_frames.csv", delimiter=",", names=True)
            params = json.loads((root / "truth" / "C1_params.json").read_text())
            contests[contest] = (root / "videos" / "C1_mute.mp4", truth, params)
        video, truth, params = contests[contest]
        if (contest, solver) not in runs:
            out = base / f"{contest}-{solver}"
            ALL_SOLVERS[solver].solve_c1(video, out)
            runs[contest, solver] = (out, json.loads((out / "C1.json").read_text()))
        return (*runs[contest, solver], truth, params)

    return get


@pytest.mark.parametrize("contest", sorted(JITTERED))
@pytest.mark.parametrize("name", sorted(ALL_SOLVERS))
def test_jittered_contests_keep_every_solver_precise(jittered_runs, name, contest):
    out, meta, truth, params = jittered_runs(contest, name)
    assert np.std(np.diff(truth["t"])) > 5e-4  # the timestamps do wander
    assert meta["diagnostics"]["f_sh_estimated"]
    assert abs(meta["f_sh_hz"] / params["f_sh_hz"] - 1) < 1e-2  # 17 % off (noisy-tiny) with nominal steps
    assert e_of(out, truth) < BOUND_E_JITTERED[name]


def test_a_turn_slip_of_the_feature_is_caught_by_the_blade_lattice(jittered_runs, synthetic_contest, tmp_path,
                                                                   monkeypatch):
    """pal25-tiny stored as the sensor: across the autofocus blur the feature alone loses two turns."""
    out, meta, truth, _ = jittered_runs("pal25-tiny-sensor", "c1_frame_to_frame")
    assert meta["diagnostics"]["feature_turn_slips_fixed"] >= 1
    assert e_of(out, truth) < BOUND_E_JITTERED["c1_frame_to_frame"]
    monkeypatch.setattr(c1_frame_to_frame, "lattice_check", lambda theta, kept, lattice: (theta, kept, {}))
    video = jittered_contest(synthetic_contest, "pal25-tiny-sensor") / "videos" / "C1_mute.mp4"
    c1_frame_to_frame.solve_c1(video, tmp_path)
    assert e_of(tmp_path, truth) > 10 * BOUND_E_JITTERED["c1_frame_to_frame"]
