"""C2 with the camera of the same contest's C1 video (paper Sec. 4.2: f_sh "eventually ... estimated through C1").

On ``readout70-tiny`` (a phone reading out in 70 % of the frame period, outside C2's own prior [0.85, 1]):
with the C1 video ``c2_unfold`` finds the right ``{S, N}``, modes and ``f_sh``; without it the answer is
wrong and ``C2.json`` says so (``sn_warning``). On ``tiny`` the C1 camera changes nothing of the result.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.contest import load_contest
from harness.runner import contest_videos
from harness.solver_api import ContestVideos
from solvers import c2_unfold
from solvers.lib.c1_pipeline import camera

pytestmark = pytest.mark.slow  # each test needs a synthesised contest (about 15 s) and C2 solved on it

VIEWS = ("direct", "shadow")


def solved(contest: Path, out: Path, with_c1: bool) -> dict:
    """C2.json of c2_unfold on the contest's C2 video, given the contest's videos or the C2 video alone."""
    videos = contest_videos(load_contest(contest), "c2")
    given = videos if with_c1 else ContestVideos("c2", {"c2": videos.video("c2")})
    c2_unfold.solve_c2(videos.video("c2"), out, given)
    return json.loads((out / "C2.json").read_text())


@pytest.fixture(scope="module")
def readout70(synthetic_contest, tmp_path_factory):
    contest = synthetic_contest("readout70-tiny")
    out = tmp_path_factory.mktemp("readout70")
    truth = json.loads((contest / "truth" / "C2_params.json").read_text())
    return {"c1": solved(contest, out / "c1", True), "alone": solved(contest, out / "alone", False), "truth": truth}


def test_readout70_with_c1_is_right(readout70):
    doc, truth = readout70["c1"], readout70["truth"]
    assert doc["f_sh_source"] == "c1" and doc["c1_camera"]["scan_direction"] == "rtl"
    assert doc["c1_camera"]["readout_fraction"] == pytest.approx(0.70, rel=0.01)
    assert doc["scan_direction"] == truth["scan_direction"]
    assert doc["shutter_hz"] == pytest.approx(truth["f_sh_hz"], rel=0.01)
    for view in VIEWS:
        assert (doc["views"][view]["S"], doc["views"][view]["N"]) == (-1, 2)
        assert doc["modes_hz"][view] == pytest.approx(truth["modes"][view]["f_hz"], abs=0.2)
    assert doc["sn_warning"] is None and not doc["readout_at_bound"]
    lo, hi = doc["readout_prior"]
    assert lo < 0.70 < hi and hi - lo < 0.1


def test_readout70_alone_is_wrong_and_says_so(readout70):
    doc, truth = readout70["alone"], readout70["truth"]
    assert doc["f_sh_source"] == "c2" and "c1_camera" not in doc and doc["readout_prior"] == [0.85, 1.0]
    wrong = [v for v in VIEWS if abs(doc["modes_hz"][v] - truth["modes"][v]["f_hz"]) > 1.0]
    assert wrong and doc["readout_at_bound"]  # the prior excludes the phone: a wrong answer, at its bound...
    rival = doc["sn_rival"]  # ...and the right one, outside the prior, fits better by far more than the margin
    assert {v: (rival["views"][v]["S"], rival["views"][v]["N"]) for v in VIEWS} == {v: (-1, 2) for v in VIEWS}
    assert rival["readout_fraction"] == pytest.approx(0.70, abs=0.02)
    assert -rival["rho_below_answer"] > c2_unfold.AMBIGUITY_MARGIN
    assert "another {S, N} fits better" in doc["sn_warning"] and "C1 video" in doc["sn_warning"]


@pytest.fixture(scope="module")
def tiny(tiny_contest, tmp_path_factory):
    """The session's tiny contest (seed 0, both challenges), solved with and without its C1 video."""
    out = tmp_path_factory.mktemp("tiny-camera")
    return {"c1": solved(tiny_contest, out / "c1", True), "alone": solved(tiny_contest, out / "alone", False)}


def test_tiny_same_result_with_c1(tiny):
    """A phone within C2's own prior: C1's camera moves nothing but the prior (modes within 0.01 Hz)."""
    with_c1, alone = tiny["c1"], tiny["alone"]
    assert (with_c1["f_sh_source"], alone["f_sh_source"]) == ("c1", "c2")
    for view in VIEWS:
        assert with_c1["modes_hz"][view] == pytest.approx(alone["modes_hz"][view], abs=0.01)
        assert with_c1["views"][view]["S"] == alone["views"][view]["S"] == -1
    assert with_c1["shutter_hz"] == pytest.approx(alone["shutter_hz"], rel=1e-3)
    # C2 alone cannot tell {-1, 2} at 0.92 from {-1, 3} at 0.60 (the prior does): reported, not warned about
    assert abs(alone["sn_rival"]["rho_below_answer"]) < c2_unfold.AMBIGUITY_MARGIN
    assert alone["sn_warning"] is None and with_c1["sn_warning"] is None


def test_camera_reads_only_the_first_seconds(synthetic_contest):
    cam = camera(synthetic_contest("readout70-tiny") / "videos" / "C1_mute.mp4", seconds=3.0)
    assert cam.seconds_read == pytest.approx(3.0, abs=0.05) and cam.estimated
    assert (cam.direction, cam.n_columns) == ("rtl", 128)
    assert cam.readout_fraction == pytest.approx(0.70, rel=0.01)


def test_a_broken_c1_video_leaves_c2_alone(tmp_path):
    bad = tmp_path / "C1_mute.mp4"
    bad.write_bytes(b"not a video")
    cam, note = c2_unfold.camera_of(ContestVideos("c2", {"c1": bad, "c2": tmp_path / "C2_mute.mp4"}))
    assert cam is None and str(bad) in note["c1_camera"]["error"]
    assert c2_unfold.camera_of(ContestVideos("c2", {"c2": tmp_path / "C2_mute.mp4"})) == (None, {})
