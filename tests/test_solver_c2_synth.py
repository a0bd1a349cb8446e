"""The C2 solver end to end on the harness's synthetic C2 video (tiny preset), scored against its exact truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.synth import c2
from solvers.lib import c2_core as lib
from solvers import c2_unfold

pytestmark = pytest.mark.slow  # each test needs a synthesised C2 video (about 5 s) solved


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("c2tiny")
    c2.generate(c2.params_for("tiny"), seed=7, video_path=d / "C2.mp4", truth_dir=d / "truth")
    return d, json.loads((d / "truth" / "C2_params.json").read_text())


@pytest.fixture(scope="module")
def solved(tiny):
    d, truth = tiny
    c2_unfold.solve_c2(d / "C2.mp4", d / "out")
    return json.loads((d / "out" / "C2.json").read_text()), truth


def assert_right_answer(doc, truth):
    """Scan direction, f_sh within 1 %, {S, N} = (-1, 2) and both modes within 0.1 Hz of the truth."""
    assert doc["scan_direction"] == truth["scan_direction"]
    assert doc["shutter_hz"] == pytest.approx(truth["f_sh_hz"], rel=0.01)
    for view in ("direct", "shadow"):
        assert (doc["views"][view]["S"], doc["views"][view]["N"]) == (-1, 2)
        assert doc["modes_hz"][view] == pytest.approx(truth["modes"][view]["f_hz"], abs=0.1)


def test_modes_shutter_and_unfolding(solved):
    doc, truth = solved
    assert_right_answer(doc, truth)
    for view in ("direct", "shadow"):
        assert doc["views"][view]["fit_ok"]
        # the paper's estimate (envelope peak) is worse under the sweep than the constant-drive fit
        err_fit = abs(doc["modes_hz"][view] - truth["modes"][view]["f_hz"])
        assert err_fit < abs(doc["views"][view]["peak_hz"] - truth["modes"][view]["f_hz"])
    # the direct view resonates first (58.6 Hz near 1/4 of the run), the shadow later
    assert doc["views"]["direct"]["peak_time_s"] < doc["views"]["shadow"]["peak_time_s"]


def test_a_wrong_shutter_or_direction_scores_lower(tiny):
    d, truth = tiny
    views, info, _, _ = c2_unfold.read_views(d / "C2.mp4")
    c_true = info.fps_hz * info.width / truth["f_sh_hz"]
    good = lib.search(views)
    flipped = lib.search(views, directions=("ltr",))
    off = lib.search(views, readouts=[c_true / 1.1], directions=("rtl",), refine=False)
    assert good.direction == "rtl" and good.score > flipped.score + 0.005
    assert flipped.SN["direct"] == (1, 2)  # the mirror 2 N f_fr - f: 61.4 Hz
    assert good.score > off.score + 0.005


def test_darkness_centroid_beats_the_papers_row_of_the_minimum(tiny, solved):
    d, truth = tiny
    doc, _ = solved
    views, info, _, _ = c2_unfold.read_views(d / "C2.mp4", position="argmin")
    res = c2_unfold.analyse(views, info.fps_hz)
    err = {v: abs(res["modes_hz"][v] - truth["modes"][v]["f_hz"]) for v in ("direct", "shadow")}
    err_centroid = {v: abs(doc["modes_hz"][v] - truth["modes"][v]["f_hz"]) for v in ("direct", "shadow")}
    assert max(err.values()) > 0.3 > 0.1 > max(err_centroid.values())


@pytest.fixture(scope="module")
def jittered(synthetic_contest):
    """The same tiny scene (seed 7) filmed by a phone whose frame timestamps wander by 0.5 ms RMS."""
    d = synthetic_contest("tiny", seed=7, challenges=("c2",), frame_jitter_s=5e-4)
    return d / "videos" / "C2_mute.mp4", json.loads((d / "truth" / "C2_params.json").read_text())


def _jitter_costs(doc, regular_doc):
    """Largest change of a mode (Hz) and of ``rho`` (drop) from the same scene filmed at regular frame times."""
    d_mode = max(abs(doc["modes_hz"][v] - regular_doc["modes_hz"][v]) for v in ("direct", "shadow"))
    d_rho = max(regular_doc["views"][v]["rho"] - doc["views"][v]["rho"] for v in ("direct", "shadow"))
    return d_mode, d_rho


#: Bounds on what 0.5 ms of frame-time jitter may cost on the tiny scene (measured: 0.007 Hz, rho no lower;
#: with the frame times taken as j / f_fr: 0.080 Hz, 0.0068).
JITTER_MODE_HZ, JITTER_RHO = 0.025, 0.004


def test_jittered_frame_times_cost_little(jittered, solved, monkeypatch):
    from harness import io

    video, truth = jittered
    t = io.frame_times_s(video)
    assert np.std(np.diff(t)) > 3e-4  # the timestamps do wander
    doc, _ = c2_unfold.solve(video)
    regular_doc, _ = solved
    assert_right_answer(doc, truth)
    d_mode, d_rho = _jitter_costs(doc, regular_doc)
    assert d_mode < JITTER_MODE_HZ and d_rho < JITTER_RHO

    # the same video with its real times ignored (j / f_fr, as a solver assuming regular frames): out of bounds
    iter_frames = io.iter_frames

    def regular_times(path, **kw):
        fps = io.probe(path).fps_hz
        for j, _t, img in iter_frames(path, **kw):
            yield j, j / fps, img

    monkeypatch.setattr(io, "iter_frames", regular_times)
    d_mode, d_rho = _jitter_costs(c2_unfold.solve(video)[0], regular_doc)
    assert d_mode > JITTER_MODE_HZ and d_rho > JITTER_RHO


@pytest.fixture(scope="module")
def ltr60(synthetic_contest):
    """The 60 fps scene (modes 123.4 / 126.9 Hz, S = +1, N = 2) with its frame times jittered by 0.5 and 2.5 ms RMS."""
    def make(jitter_s):
        d = synthetic_contest("ltr60-tiny", seed=3, challenges=("c2",), frame_jitter_s=jitter_s)
        return d / "videos" / "C2_mute.mp4", json.loads((d / "truth" / "C2_params.json").read_text())
    return make


#: ltr60-tiny with 0.5 / 1 ms RMS jitter (seed 3; measured: modes -0.039 / +0.010 and -0.036 / +0.008 Hz, f_sh
#: +0.36 / +0.37 %, beta 0.37 / 0.75 rad RMS; the linearised fixed point this replaced: fine at 0.5 ms on this seed,
#: +2.74 / +0.16 Hz and f_sh +3.5 % at 1 ms).
LTR60_MODE_HZ, LTR60_F_SH = 0.2, 0.015


@pytest.mark.parametrize("jitter_s", [5e-4, 1e-3])
def test_jittered_60fps_modes_at_their_no_jitter_accuracy(ltr60, jitter_s):
    video, truth = ltr60(jitter_s)
    doc, _ = c2_unfold.solve(video)
    assert doc["scan_direction"] == truth["scan_direction"] == "ltr"
    assert doc["shutter_hz"] == pytest.approx(truth["f_sh_hz"], rel=LTR60_F_SH)
    for view in ("direct", "shadow"):
        assert (doc["views"][view]["S"], doc["views"][view]["N"]) == (1, 2)
        assert doc["modes_hz"][view] == pytest.approx(truth["modes"][view]["f_hz"], abs=LTR60_MODE_HZ)
    assert 0.2 < doc["jitter_phase_rms_rad"] < c2_unfold.JITTER_WARN_RAD and doc["jitter_warning"] is None


def test_too_much_jitter_is_flagged_not_refused(ltr60):
    video, _ = ltr60(2.5e-3)  # beta ~1.9 rad RMS: the correction is no longer trusted
    doc, _ = c2_unfold.solve(video)
    assert doc["jitter_phase_rms_rad"] > c2_unfold.JITTER_WARN_RAD
    assert "not trusted" in doc["jitter_warning"] and np.isfinite(doc["modes_hz"]["shadow"])
