"""Through the AAC codec: the synthetic contest's soundtrack is 48 kHz mono AAC at about 128 kb/s."""

import numpy as np
import pytest
from harness_cli import run_harness

from harness import io as hio
from harness.references import c1, scenarios, shaker
from harness.references.scenarios import aac_round_trip

KNOTS = ((0.0, 0.0), (1.0, 0.0), (4.0, -6.0), (6.0, -6.0), (9.0, -14.0), (12.0, -14.0), (14.0, 0.0), (15.0, 0.0))


def test_c1_reference_through_aac(tmp_path):
    sc = scenarios.c1_scenario(knots=KNOTS, ripple=0.01, seed=4)
    y, t0 = aac_round_trip(sc.samples, 48000, tmp_path / "c1.m4a")
    r = c1.c1_reference(y, 48000, sc.t_frames_s, 30.0, sc.audio_lag_s, 36, t0_s=t0)
    e = scenarios.e_score(r.ias_hz, sc.truth_ias_hz[np.searchsorted(sc.t_frames_s, r.t_s)])
    assert e < 1e-6
    _, e_none = (None, scenarios.e_score(
        c1.c1_reference(y, 48000, sc.t_frames_s, 30.0, sc.audio_lag_s, 36, t0_s=t0, marks_model="none").ias_hz,
        sc.truth_ias_hz[np.searchsorted(sc.t_frames_s, r.t_s)]))
    assert e_none > 100 * e


def test_c2_reference_through_aac(tmp_path):
    # the full 40-s SURVISHNO-like sweep: the encoder's first second is its worst
    sc = scenarios.c2_scenario()
    y, t0 = aac_round_trip(sc.samples, 48000, tmp_path / "c2.m4a")
    r = shaker.c2_reference(y, 48000, sc.t_frames_s, 30.0, sc.audio_lag_s, t0_s=t0)
    truth = sc.truth_f_hz[np.searchsorted(sc.t_frames_s, r.t_s)]
    assert np.sqrt(np.mean((r.f_hz - truth) ** 2)) < 0.01


@pytest.mark.slow
def test_video_with_soundtrack_through_harness_io(tmp_path):
    """The whole command on an MP4 written by harness.io.write_video."""
    sc = scenarios.c1_scenario(knots=((0.0, 0.0), (0.3, 0.0), (1.5, -8.0), (3.5, -8.0), (4.5, 0.0), (5.0, 0.0)))
    n = int(5.0 * 30)
    frames = np.zeros((n, 64, 64, 3), np.uint8)
    video = tmp_path / "C1.mp4"
    hio.write_video(video, frames, 30.0, audio=sc.samples, audio_rate_hz=48000)
    out = tmp_path / "refs"
    p = run_harness("references", "c1", video, "--marks", "36", "--audio-lag-ms", "127", "-o", out)
    assert p.returncode == 0, p.stderr
    data = np.loadtxt(out / "C1_ias.csv", delimiter=",", skiprows=1)
    truth = np.abs(scenarios.mean_speed_over_frames_hz(sc.law_video, data[:, 0], 30.0))
    assert scenarios.e_score(data[:, 1], truth) < 1e-5
    mute = tmp_path / "C1_mute.mp4"
    hio.write_video(mute, frames, 30.0)
    p = run_harness("references", "c1", mute, "--marks", "36", "--audio-lag-ms", "127", "-o", tmp_path / "o2")
    assert p.returncode == 2 and "C1_mute.mp4" in p.stderr and p.stderr.count("\n") == 1


def _video_then_audio(path, audio: np.ndarray, rate: int = 48000, fps: int = 30, seconds: float = 5.0):
    """An mp4 written with PyAV's defaults, all the video then all the audio (not as harness.io interleaves them,
    whose AAC renders a constant otherwise)."""
    import av

    with av.open(str(path), "w") as c:
        vs = c.add_stream("libx264", rate=fps)
        vs.width = vs.height = 64
        vs.pix_fmt = "yuv420p"
        a = c.add_stream("aac", rate=rate)
        a.layout = "mono"
        for i in range(int(seconds * fps)):
            c.mux(vs.encode(av.VideoFrame.from_ndarray(np.full((64, 64, 3), i % 255, np.uint8), format="rgb24")))
        c.mux(vs.encode())
        for k in range(0, audio.size, 1024):
            frame = av.AudioFrame.from_ndarray(audio[None, k:k + 1024].astype(np.float32), format="fltp", layout="mono")
            frame.sample_rate, frame.pts = rate, k
            c.mux(a.encode(frame))
        c.mux(a.encode())
    return path


def test_a_constant_level_through_aac_is_no_ttl(tmp_path):
    """AAC renders a constant level (a probe stuck on one stripe, a DC offset) as slow waves a tenth of it high,
    whose wiggles the step detector finds in hundreds: steps that small a share of the track's swing are no TTL
    (a TTL's span most of it: 0.54 and more on the noisy tracks down to their floor)."""
    video = _video_then_audio(tmp_path / "C1.mp4", np.full(48000 * 5, 0.3))
    out = tmp_path / "refs"
    p = run_harness("references", "c1", video, "--marks", "36", "--audio-lag-ms", "0", "-o", out)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "no TTL in the track" in p.stderr, p.stderr
    assert not out.exists()
