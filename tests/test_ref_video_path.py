"""The video code path, through a stand-in for ``harness.io`` (its pinned interface), until the real one is merged."""

import sys
import types
from dataclasses import dataclass

import numpy as np
import pytest

from harness import cli
from harness.conventions import mean_speed_over_frames_hz
from harness.references import scenarios

KNOTS = ((0.0, 0.0), (0.3, 0.0), (1.5, -8.0), (3.5, -8.0), (4.5, 0.0), (5.0, 0.0))


@dataclass
class AudioTrack:
    samples: np.ndarray
    rate_hz: int
    t0_s: float
    path: str


@pytest.fixture
def fake_io(monkeypatch, tmp_path):
    import importlib.util

    if importlib.util.find_spec("harness.io") is not None:
        pytest.skip("the real harness.io is installed: see tests/test_ref_aac.py")
    sc = scenarios.c1_scenario(knots=KNOTS)
    n_frames = 150
    # the container starts the audio 10 ms after the first frame: t0_s = 0.01 on the video clock
    t0 = 0.01
    audio = {"C1.mp4": sc.samples[int(t0 * 48000):, None], "C1_mute.mp4": np.zeros((0, 1), np.float32)}
    mod = types.ModuleType("harness.io")
    mod._fake = True
    mod.read_audio = lambda path, *, stream=0: AudioTrack(audio[str(path).rsplit("/", 1)[-1]], 48000, t0, str(path))
    mod.frame_times_s = lambda path: np.arange(n_frames) / 30.0
    mod.probe = lambda path: types.SimpleNamespace(n_frames=n_frames, fps_hz=30.0)
    monkeypatch.setitem(sys.modules, "harness.io", mod)
    for name in audio:
        (tmp_path / name).write_bytes(b"not really a video")
    return sc, tmp_path


def test_video_frame_times_and_audio_start_offset(fake_io, capsys):
    sc, d = fake_io
    out = d / "refs"
    assert cli.main(["references", "c1", str(d / "C1.mp4"), "--marks", "36", "--audio-lag-ms", "127",
                     "-o", str(out)]) == 0
    data = np.loadtxt(out / "C1_ias.csv", delimiter=",", skiprows=1)
    assert np.allclose(data[:, 0], np.arange(len(data)) / 30.0)
    assert len(data) == 147  # frames whose centre + lag (<= 4.99998 s, the last sample) is in the recording
    truth = np.abs(mean_speed_over_frames_hz(sc.law_video, data[:, 0], 30.0))
    assert scenarios.e_score(data[:, 1], truth) < 1e-6


def test_mute_video_is_a_one_line_error(fake_io, capsys):
    _, d = fake_io
    rc = cli.main(["references", "c1", str(d / "C1_mute.mp4"), "--marks", "36", "--audio-lag-ms", "127",
                   "-o", str(d / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "C1_mute.mp4" in err and "no soundtrack" in err and err.count("\n") == 1
    assert not (d / "o").exists()
