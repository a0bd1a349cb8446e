"""``harness contest new``: a contest folder from videos recorded as phones record them, then scored unchanged.

The videos are written here with settings the synthetic contest never uses:
HEVC in a mov with a display rotation of 90 degrees and jittered frame
timestamps, stereo AAC at 44.1 kHz with the probe (C1) or the generator (C2)
on the right channel, through an inverting input; the references made from
them are checked against the exact truth of :mod:`harness.references.scenarios`.
"""

from __future__ import annotations

import json
import tomllib

import av
import numpy as np
import pytest
from harness_cli import run_harness
from scoring_world import write_csv

from harness import io as hio
from harness.references import scenarios
from harness.synth import phone

F_FR = 30.0
LAG_MS = 127.0
RATE_HZ = 44100
JITTER_S = 0.5e-3
C1_KNOTS = ((0.0, 0.0), (0.3, 0.0), (1.5, -8.0), (3.5, -8.0), (4.5, -12.0), (5.5, -12.0), (6.0, 0.0))
C2_KNOTS = ((0.0, 60.0), (1.0, 60.0), (2.5, 58.6), (4.0, 58.6), (5.0, 55.0), (6.0, 55.0))


def _phone_video(path, samples, n_frames, seed):
    """An HEVC mov, display rotation 90, jittered timestamps, with ``samples`` (n, 2) as its 44.1 kHz AAC.

    At 256 kb/s, as phones record stereo: at 128 kb/s the encoder spends so much on the other channel's
    noise floor that the C2 tone's frequency error reaches 0.03 Hz RMS (0.006 Hz at 256 kb/s).
    """
    times = phone.frame_times_s(n_frames, F_FR, JITTER_S, seed)
    frames = (np.full((64, 48, 3), 16 * (j % 8), np.uint8) for j in range(n_frames))
    return hio.write_video(path, frames, F_FR, audio=samples, audio_rate_hz=RATE_HZ, audio_bitrate=256000,
                           codec="libx265",
                           rotation_deg=90, times_s=times, preset="ultrafast")


def _right_channel(mono, seed):
    """Stereo with ``mono`` on the right and a quiet noise floor on the left (nothing plugged in there)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([0.003 * rng.standard_normal(len(mono)), mono]).astype(np.float32)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The two phone videos and their scenarios (exact truth)."""
    root = tmp_path_factory.mktemp("phone")
    c1 = scenarios.c1_scenario(knots=C1_KNOTS, rate_hz=RATE_HZ, polarity=-1, seed=3)
    c2 = scenarios.c2_scenario(knots=C2_KNOTS, rate_hz=RATE_HZ, polarity=-1, seed=4)
    n = int((C1_KNOTS[-1][0] - LAG_MS / 1e3) * F_FR) - 1
    v1 = _phone_video(root / "VID_C1.MOV", _right_channel(c1.samples, 1), n, seed=1)
    v2 = _phone_video(root / "VID_C2.MOV", _right_channel(c2.samples, 2), n, seed=2)
    return {"c1": (v1, c1), "c2": (v2, c2), "root": root}


@pytest.fixture(scope="module")
def made(recorded):
    """``harness contest new`` on them, as a user types it."""
    out = recorded["root"] / "contest"
    p = run_harness("contest", "new", out, "--c1", recorded["c1"][0], "--c2", recorded["c2"][0],
                    "--audio-lag-ms", LAG_MS, "--modes", "direct=58.6,shadow=55.0", "--name", "phone-test")
    assert p.returncode == 0, p.stderr
    return out, p


@pytest.mark.slow
def test_the_videos_are_what_a_phone_writes(recorded):
    info = hio.probe(recorded["c1"][0])
    assert (info.codec, info.rotation_deg, info.width, info.height) == ("hevc", 90, 48, 64)
    assert [(a.codec, a.rate_hz, a.channels) for a in info.audio] == [("aac", RATE_HZ, 2)]
    intervals = np.diff(hio.frame_times_s(recorded["c1"][0]))
    assert intervals.std() > 0.3 * JITTER_S


@pytest.mark.slow
def test_contest_toml_says_what_was_measured_and_given(made, recorded):
    out, p = made
    text = (out / "contest.toml").read_text(encoding="utf-8")
    doc = tomllib.loads(text)
    assert doc["contest"] == {"name": "phone-test", "synthetic": False, "harness_version": doc["contest"]["harness_version"]}
    assert doc["c1"] == {"video": "videos/C1.mov", "mute_video": "videos/C1_mute.mov", "f_fr_hz": 30.0,
                         "audio_lag_s": 0.127, "zebra_marks": 36}
    assert doc["c2"]["modes_hz"] == {"direct": 58.6, "shadow": 55.0} and "zebra_marks" not in doc["c2"]
    assert "f_fr_hz: measured" in text and "zebra_marks: default" in text and "audio_lag_s: given" in text
    assert "display rotation 90" in text and "RMS deviation" in text
    assert "phone-test" in p.stdout and "C1:" in p.stdout and "C2:" in p.stdout


@pytest.mark.slow
def test_original_copied_and_mute_copy_has_the_same_video_packets(made, recorded):
    out, _ = made
    original = out / "videos" / "C1.mov"
    assert original.read_bytes() == recorded["c1"][0].read_bytes()

    def packets(path):
        with av.open(str(path)) as c:
            return [(bytes(p), p.pts, p.dts) for p in c.demux(c.streams.video[0]) if p.size]

    mute = out / "videos" / "C1_mute.mov"
    assert packets(mute) == packets(original)
    info = hio.probe(mute)
    assert not info.audio and info.rotation_deg == 90
    assert np.array_equal(hio.frame_times_s(mute), hio.frame_times_s(original))


@pytest.mark.slow
def test_references_meet_the_bounds_against_the_truth(made, recorded):
    out, _ = made
    c1 = np.loadtxt(out / "references" / "C1_ias.csv", delimiter=",", skiprows=1)
    sc1 = recorded["c1"][1]
    truth = np.abs(scenarios.mean_speed_over_frames_hz(sc1.law_video, c1[:, 0], F_FR))
    assert np.array_equal(c1[:, 0], np.round(hio.frame_times_s(recorded["c1"][0])[:len(c1)], 6))
    assert scenarios.e_score(c1[:, 1], truth) <= 1e-5
    c2 = np.loadtxt(out / "references" / "C2_shaker.csv", delimiter=",", skiprows=1)
    sc2 = recorded["c2"][1]
    f_truth = scenarios.mean_speed_over_frames_hz(sc2.phase_video, c2[:, 0], F_FR)
    assert np.sqrt(np.mean((c2[:, 1] - f_truth) ** 2)) <= 0.01
    meta = json.loads((out / "references" / "meta.json").read_text())
    assert meta["c1"]["audio"]["channel"] == 1 and meta["c2"]["audio"]["channel"] == 1


@pytest.mark.slow
def test_harness_score_on_the_folder_works_unchanged(made, recorded, tmp_path):
    out, _ = made
    ref = np.loadtxt(out / "references" / "C1_ias.csv", delimiter=",", skiprows=1)
    teams = tmp_path / "teams"
    write_csv(teams / "exact" / "C1.csv", "t,ias_hz", [ref[:, 0], -ref[:, 1]])
    (teams / "exact" / "C2.json").write_text(json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}}))
    write_csv(teams / "off" / "C1.csv", "t,ias_hz", [ref[:, 0], 1.1 * ref[:, 1]])
    p = run_harness("score", teams, "--contest", out, "--out", tmp_path / "results", "--no-baselines", "--no-report")
    assert p.returncode == 0, p.stderr
    records = {(r["team"], r["challenge"]): r for r in
               json.loads((tmp_path / "results" / "scores.json").read_text())["records"]}
    assert records[("exact", "c1")]["status"] == "ok" and records[("exact", "c2")]["status"] == "ok"
    e_exact = records[("exact", "c1")]["reference"]["e"]
    e_off = records[("off", "c1")]["reference"]["e"]
    assert e_exact < 1e-9 and e_off == pytest.approx(0.01, rel=0.05)


# ------------------------------------------------------------------------------------------ refusals, --force

def _small_video(path, *, audio=True, seconds=1.0):
    """A 1 s H.264 mp4 with a silent-but-for-noise mono soundtrack (or none)."""
    n = int(seconds * F_FR)
    sound = 0.01 * np.random.default_rng(0).standard_normal(int(seconds * 48000)) if audio else None
    return hio.write_video(path, (np.zeros((32, 32, 3), np.uint8) for _ in range(n)), F_FR, audio=sound,
                           preset="ultrafast")


def _refused(p, *words):
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    for w in words:
        assert w in p.stderr, p.stderr


def test_refuses_a_file_that_is_not_a_video(tmp_path, capsys):
    bad = tmp_path / "clip.mov"
    bad.write_bytes(b"not a video at all" * 100)
    _refused(run_harness("contest", "new", tmp_path / "c", "--c1", bad, capsys=capsys), "clip.mov")
    assert not (tmp_path / "c").exists()


def test_refuses_a_video_without_soundtrack_unless_no_references(tmp_path, capsys):
    mute = _small_video(tmp_path / "mute.mp4", audio=False)
    _refused(run_harness("contest", "new", tmp_path / "c", "--c1", mute, capsys=capsys), "mute.mp4", "soundtrack")
    assert not (tmp_path / "c").exists()
    p = run_harness("contest", "new", tmp_path / "c", "--c1", mute, "--no-references", capsys=capsys)
    assert p.returncode == 0, p.stderr
    assert tomllib.loads((tmp_path / "c" / "contest.toml").read_text())["c1"]["zebra_marks"] == 36
    assert not (tmp_path / "c" / "references").exists()


def test_refuses_a_lag_that_leaves_under_90_percent_of_frames(tmp_path, capsys):
    video = _small_video(tmp_path / "v.mp4")
    _refused(run_harness("contest", "new", tmp_path / "c", "--c1", video, "--audio-lag-ms", "150",
                         "--no-references", capsys=capsys), "v.mp4", "150 ms", "90 %")
    p = run_harness("contest", "new", tmp_path / "c", "--c1", video, "--audio-lag-ms", "50", "--no-references",
                    capsys=capsys)
    assert p.returncode == 0, p.stderr


def test_a_non_empty_folder_needs_force_which_replaces_only_what_contest_new_wrote(tmp_path, capsys):
    video = _small_video(tmp_path / "v.mp4")
    out = tmp_path / "c"
    (out / "videos").mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    (out / "videos" / "raw.mov").write_text("mine too")
    _refused(run_harness("contest", "new", out, "--c1", video, "--no-references", capsys=capsys),
             "not empty", "--force")
    assert sorted(p.name for p in out.rglob("*")) == ["notes.txt", "raw.mov", "videos"]
    args = ("contest", "new", out, "--no-references", "--force")
    assert run_harness(*args, "--c1", video, "--c2", video, capsys=capsys).returncode == 0
    assert {p.name for p in (out / "videos").iterdir()} == {"raw.mov", "C1.mp4", "C1_mute.mp4", "C2.mp4",
                                                           "C2_mute.mp4"}
    assert run_harness(*args, "--c1", video, "--marks", "60", capsys=capsys).returncode == 0
    assert {p.name for p in (out / "videos").iterdir()} == {"raw.mov", "C1.mp4", "C1_mute.mp4"}
    assert (out / "notes.txt").read_text() == "mine"
    doc = tomllib.loads((out / "contest.toml").read_text())
    assert doc["c1"]["zebra_marks"] == 60 and "c2" not in doc
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_a_failure_of_the_references_leaves_the_folder_as_it_was(tmp_path, capsys):
    """No TTL in the soundtrack: refused by the references, and the earlier contest is still there, whole."""
    video = _small_video(tmp_path / "v.mp4")
    out = tmp_path / "c"
    assert run_harness("contest", "new", out, "--c1", video, "--no-references", capsys=capsys).returncode == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    other = _small_video(tmp_path / "w.mp4", seconds=1.5)
    _refused(run_harness("contest", "new", out, "--c1", other, "--force", capsys=capsys), "w.mp4:", "TTL")
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    _refused(run_harness("contest", "new", tmp_path / "new", "--c1", other, capsys=capsys), "TTL")
    assert not (tmp_path / "new").exists()
