"""Phone-like compression: a constant bit-rate cap (x264 ABR held by its VBV), scaled to the frame by pixel count."""

from __future__ import annotations

import dataclasses
import math

import av
import numpy as np
import pytest
from c1_conditions import baseline_e

from harness import io
from harness.errors import HarnessError
from harness.synth import c1, c2


def video_bitrate_bps(path) -> float:
    """The video stream's mean bit rate: its packets' bytes over its duration."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        size, frames = 0, 0
        for packet in container.demux(stream):
            if packet.size:
                size += packet.size
                frames += 1
        rate = float(stream.average_rate)
    return 8.0 * size / (frames / rate)


def test_a_cap_is_scaled_by_pixel_count():
    assert io.bitrate_at_size(8_000_000, 1080, 1920) == 8_000_000
    assert io.bitrate_at_size(8_000_000, 540, 960) == 2_000_000
    assert io.bitrate_at_size(0, 128, 228) == 0


@pytest.mark.parametrize("cap_bps", [8_000_000, pytest.param(20_000_000, marks=pytest.mark.slow)])
def test_the_c1_streams_rate_is_its_cap(tmp_path, cap_bps):
    """Two seconds of the tiny C1 video capped at 8 and 20 Mbit/s (at 1080x1920) have that rate within 10 %
    (at 128x228 a 2 Mbit/s cap, 28 kbit/s, is below what x264 can reach and comes out 25 % over)."""
    p = dataclasses.replace(c1.params_for("tiny", duration_s=2.0), video_bitrate_bps=cap_bps)
    c1.generate(p, seed=0, video_path=tmp_path / "C1.mp4", truth_dir=tmp_path)
    target = io.bitrate_at_size(cap_bps, p.width_px, p.height_px)
    assert video_bitrate_bps(tmp_path / "C1.mp4") == pytest.approx(target, rel=0.10)


@pytest.mark.slow
def test_the_c2_video_takes_the_cap_too(tmp_path):
    p = dataclasses.replace(c2.params_for("tiny", duration_s=2.0), video_bitrate_bps=8_000_000)
    c2.generate(p, seed=0, video_path=tmp_path / "C2.mp4", truth_dir=tmp_path)
    target = io.bitrate_at_size(p.video_bitrate_bps, p.width_px, p.height_px)
    assert video_bitrate_bps(tmp_path / "C2.mp4") == pytest.approx(target, rel=0.10)


def test_a_cap_compresses_harder_than_crf_and_no_cap_is_crf(tmp_path):
    """With no cap the encoder writes exactly what crf alone writes; a low cap loses detail crf 18 keeps."""
    p = c1.params_for("tiny", duration_s=1.0)
    frames = [c1.renderer(p, 0).frame(j) for j in range(0, 30, 3)]
    plain = io.write_video(tmp_path / "plain.mp4", frames, 10.0, crf=18)
    no_cap = io.write_video(tmp_path / "zero.mp4", frames, 10.0, crf=18, bitrate_bps=0)
    assert plain.read_bytes() == no_cap.read_bytes()
    capped = io.write_video(tmp_path / "capped.mp4", frames, 10.0, crf=18,
                            bitrate_bps=io.bitrate_at_size(1_000_000, p.width_px, p.height_px))
    errors = {}
    for name, path in (("crf", plain), ("capped", capped)):
        decoded = [image for _, _, image in io.iter_frames(path)]
        errors[name] = np.sqrt(np.mean([(d.astype(float) - f) ** 2 for d, f in zip(decoded, frames)]))
    assert errors["capped"] > 2 * errors["crf"]
    with pytest.raises(ValueError, match="bitrate_bps"):
        io.write_video(tmp_path / "bad.mp4", frames, 10.0, bitrate_bps=-1)


def test_a_capped_video_is_reproducible(tmp_path):
    """A capped encode asked for 4 threads is written with one (the VBV plans from frames other threads are
    still encoding, so with 4 threads three runs gave three bitstreams): the same frames give the same bytes."""
    p = c1.params_for("tiny")
    frames = [c1.renderer(p, 0).frame(j) for j in range(40)]
    cap = io.bitrate_at_size(500_000, p.width_px, p.height_px)
    runs = {io.write_video(tmp_path / f"{k}.mp4", frames, 30.0, threads=4, bitrate_bps=cap).read_bytes()
            for k in range(3)}
    assert len(runs) == 1


def test_the_new_conditions_are_sweep_axes(tmp_path):
    """A sweep spec takes every new knob as an axis (both challenges' bit-rate cap, C1's exposure, drill, lens)."""
    from harness.synth.contest import with_knobs
    from harness.sweep import spec

    doc = {"preset": "tiny", "challenges": ["c1", "c2"], "entrants": ["c1_best", "c2_unfold"],
           "axes": {"video_bitrate_bps": [2e6, 8e6], "c1.exposure_s": [0.004, 1 / 30],
                    "c1.trigger_accel_hz_per_s": [0, 50], "c1.motor_ripple_rel": [0.1], "c1.lens_k1": [-0.1, 0.1]},
           "grid": "each"}
    parsed = spec.parse(doc, "spec.toml", tmp_path)
    assert {a.label for a in parsed.axes_of("c2")} == {"video_bitrate_bps"}
    assert [a.values for a in parsed.axes if a.knob == "video_bitrate_bps"] == [(2_000_000, 8_000_000)]
    p = with_knobs(c1.params_for("tiny"), {"video_bitrate_bps": 2e6, "lens_k1": -0.1, "trigger_accel_hz_per_s": 50})
    assert (p.video_bitrate_bps, p.lens_k1) == (2_000_000, -0.1)
    assert c1.speed_knots(p) != tuple(p.speed_knots)


@pytest.mark.slow
def test_a_low_cap_breaks_the_best_baseline(tmp_path):
    """Under a cap that starves the blade edges, ``c1_best`` breaks, erratically: which frames lose the rotor
    depends on the encoder's every decision, so E is not monotonic in the cap (seed 0 at 0.35 Mbit/s 0.8 %, at
    0.5 Mbit/s 68 %; docs/benchmarks.md). At 0.25 Mbit/s (1080x1920 terms) on a 270x480 frame both seeds broke
    (the rotor never seen moving: the video refused); at 8 Mbit/s the tiny preset holds."""
    worst = 0.0
    for seed in (0, 1):
        try:
            worst = max(worst, baseline_e("c1_best", tmp_path / str(seed), seed=seed, scale=0.25,
                                          video_bitrate_bps=250_000))
        except HarnessError:                      # the rotor never seen moving: the video refused, broken too
            worst = math.inf
    assert worst > 0.02
