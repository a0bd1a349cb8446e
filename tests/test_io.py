"""harness.io and ``harness probe`` on small real videos written by write_video (no mocks)."""

from __future__ import annotations

import itertools
import json
from fractions import Fraction

import av
import numpy as np
import pytest
import soundfile
from harness_cli import run_harness
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness import io
from harness.errors import HarnessError

H, W = 48, 64
N_FRAMES = 45


def scene(n_frames: int = N_FRAMES, height: int = H, width: int = W):
    """Smooth moving colour pattern (compresses well, so decoding is close to what was written)."""
    y, x = np.mgrid[0:height, 0:width].astype(float)
    for j in range(n_frames):
        r = 128 + 90 * np.sin(2 * np.pi * (x / width + j / 30))
        g = 128 + 90 * np.cos(2 * np.pi * (y / height - j / 45))
        b = 128 + 60 * np.sin(2 * np.pi * (x + y) / (width + height))
        yield np.clip(np.stack([r, g, b], axis=-1), 0, 255).astype(np.uint8)


def clicks(n: int, channels: int, at: list[tuple[int, int]]) -> np.ndarray:
    """Silence with a short click (one sample of 0.8) at each (sample, channel)."""
    a = np.zeros((n, channels), np.float32)
    for k, c in at:
        a[k, c] = 0.8
    return a[:, 0] if channels == 1 else a


MONO_CLICKS = [(4321, 0), (20000, 0), (51234, 0)]
STEREO_CLICKS = [(3000, 0), (25000, 1), (50001, 0)]


def remux(src, dst, shift_s: float = 0.0, which: str | None = None, drop_audio: range = range(0), **options: str):
    """Packet copy of ``src`` whose ``which`` ("audio" or "video") packets start ``shift_s`` later,
    without the audio packets numbered in ``drop_audio``."""
    options.setdefault("movie_timescale", "48000")
    with av.open(str(src)) as inp, av.open(str(dst), "w", options=options) as out:
        streams = {s.index: out.add_stream_from_template(s) for s in inp.streams}
        n_audio = 0
        for p in inp.demux():
            if p.size == 0 and p.dts is None:
                continue
            if p.stream.type == "audio":
                n_audio += 1
                if n_audio - 1 in drop_audio:
                    continue
            if p.stream.type == which:
                d = round(shift_s / p.time_base)
                p.pts += d
                p.dts += d
            p.stream = streams[p.stream.index]
            out.mux(p)
    return dst


@pytest.fixture(scope="module")
def media(tmp_path_factory):
    d = tmp_path_factory.mktemp("io")
    m = {"dir": d, "frames": list(scene())}
    m["mono"] = io.write_video(d / "mono48k.mp4", m["frames"], 30, audio=clicks(64000, 1, MONO_CLICKS))
    m["again"] = io.write_video(d / "again.mp4", iter(m["frames"]), 30, audio=clicks(64000, 1, MONO_CLICKS))
    m["stereo"] = io.write_video(d / "stereo44k.mp4", scene(), 29.97, audio=clicks(66150, 2, STEREO_CLICKS),
                                 audio_rate_hz=44100)
    m["long"] = io.write_video(d / "long.mp4", scene(75), 30)  # keyframes at 0, ~1 s, ~2 s: seeks
    m["mute"] = io.write_mute_copy(m["mono"], d / "mute.mp4")
    m["late_video"] = remux(m["mono"], d / "late_video.mp4", 0.1, "video")
    m["late_audio"] = remux(m["mono"], d / "late_audio.mp4", 0.1, "audio")
    m["audio_gap"] = remux(m["mono"], d / "audio_gap.mp4", drop_audio=range(30, 35))  # 5 x 1024 samples lost
    data = m["mono"].read_bytes()
    (d / "truncated.mp4").write_bytes(data[: len(data) // 2])  # index (moov) at the end: lost
    data = remux(m["mono"], d / "faststart.mp4", movflags="faststart").read_bytes()
    (d / "truncated_faststart.mp4").write_bytes(data[: len(data) * 6 // 10])  # index first: frames lost
    (d / "text.mp4").write_text("this is not a video\n")
    return m


def decode_all(path, **kw):
    return list(io.iter_frames(path, **kw))


def packets(path, kind="video"):
    with av.open(str(path)) as c:
        return [(p.pts, p.dts, bytes(p)) for p in c.demux(getattr(c.streams, kind)[0]) if p.size]


# --- probe, frame times ---------------------------------------------------------------------------

def test_probe_fields(media):
    info = io.probe(media["mono"])
    assert (info.n_frames, info.width, info.height, info.codec) == (N_FRAMES, W, H, "h264")
    assert info.fps == Fraction(30) and info.fps_hz == 30.0
    assert info.duration_s == pytest.approx(N_FRAMES / 30)
    assert info.path == str(media["mono"])
    assert info.audio == (io.AudioInfo(index=0, codec="aac", rate_hz=48000, channels=1,
                                       duration_s=pytest.approx(64000 / 48000)),)


def test_display_rotation_is_reported_kept_by_the_mute_copy_and_applied(media):
    rotated = media["dir"] / "rotated.mp4"
    with av.open(str(media["mono"])) as inp, av.open(str(rotated), "w") as out:
        stream = out.add_stream_from_template(inp.streams.video[0])
        stream.set_display_rotation(90)
        for p in inp.demux(inp.streams.video[0]):
            if p.size:
                p.stream = stream
                out.mux(p)
    assert io.probe(media["mono"]).rotation_deg == 0
    info = io.probe(rotated)
    assert (info.rotation_deg, info.width, info.height, info.coded_width, info.coded_height) == (90, H, W, W, H)
    assert io.probe(io.write_mute_copy(rotated, media["dir"] / "rotated_mute.mp4")).rotation_deg == 90
    stored = [img for _, _, img in io.iter_frames(rotated, orientation="stored")]
    shown = [img for _, _, img in io.iter_frames(rotated)]
    assert stored[0].shape == (H, W, 3) and shown[0].shape == (W, H, 3)
    assert all(np.array_equal(b, np.rot90(a, 1)) for a, b in zip(stored, shown))
    gray = [img for _, _, img in io.iter_frames(rotated, gray=True, crop=(3, 5, 11, 20), start=1)]
    full = [img for _, _, img in io.iter_frames(rotated, gray=True)]
    assert all(g.flags.c_contiguous and g.flags.writeable for g in gray)
    assert all(np.array_equal(g, f[5:25, 3:14]) for g, f in zip(gray, full[1:]))
    with pytest.raises(HarnessError, match="not inside"):
        next(io.iter_frames(rotated, crop=(0, 0, W, H)))   # the stored size is not the displayed one


@pytest.mark.parametrize("rotation_deg", [90, 180, 270])
def test_phone_stored_video_displays_as_opencv_shows_it(tmp_path, rotation_deg):
    """write_video(rotation_deg) stores the sensor's frames; read back upright, as OpenCV's player rotates them."""
    import cv2

    upright = np.zeros((48, 80, 3), np.uint8)
    upright[2:12, 4:20] = 255                     # a white mark near the top-left corner of the upright image
    upright[30:44, 60:74, 2] = 255                # a blue one near the bottom right
    path = io.write_video(tmp_path / "phone.mp4", [upright] * 4, 30, crf=0, rotation_deg=rotation_deg)
    info = io.probe(path)
    assert (info.rotation_deg, info.width, info.height) == (rotation_deg, 80, 48)
    assert (info.coded_width, info.coded_height) == ((48, 80) if rotation_deg != 180 else (80, 48))
    stored = next(io.iter_frames(path, orientation="stored"))[2]
    assert np.abs(np.rot90(stored, rotation_deg // 90).astype(int) - upright).mean() < 2
    shown = next(io.iter_frames(path))[2]
    assert np.abs(shown.astype(int) - upright).mean() < 2
    ok, bgr = cv2.VideoCapture(str(path)).read()   # OpenCV applies the display matrix itself
    assert ok and bgr.shape == upright.shape and np.abs(bgr[..., ::-1].astype(int) - shown).mean() < 2


def test_probe_ntsc_rate_is_an_exact_fraction(media):
    info = io.probe(media["stereo"])
    assert info.fps == Fraction(30000, 1001)
    assert info.audio[0].rate_hz == 44100 and info.audio[0].channels == 2
    assert io.probe(media["mute"]).audio == ()


@pytest.mark.parametrize("name", ["mono", "stereo", "long"])
def test_frame_times_are_j_over_fps(media, name):
    info = io.probe(media[name])
    t = io.frame_times_s(media[name])
    assert len(t) == info.n_frames
    np.testing.assert_allclose(t, np.arange(info.n_frames) / float(info.fps), rtol=0, atol=1e-9)
    assert [ts for _, ts, _ in decode_all(media[name], gray=True)] == pytest.approx(t, abs=1e-12)


# --- frames ---------------------------------------------------------------------------------------

def test_rgb_round_trip_is_close_to_what_was_written(media):
    decoded = decode_all(media["mono"])
    assert [j for j, _, _ in decoded] == list(range(N_FRAMES))
    for (_, _, image), written in zip(decoded, media["frames"]):
        assert image.dtype == np.uint8 and image.shape == (H, W, 3)
        error = image.astype(int) - written  # mostly RGB -> yuv420p -> RGB: crf=0 gives 2.5 on average already
        assert np.abs(error).mean() < 4 and abs(error.mean()) < 2


def test_gray_is_the_bt601_luma_of_the_rgb_decode(media):
    for (_, _, gray), (_, _, rgb) in zip(decode_all(media["mono"], gray=True), decode_all(media["mono"])):
        assert gray.dtype == np.uint8 and gray.shape == (H, W)
        luma = 16 + rgb.astype(float) @ [65.481, 128.553, 24.966] / 255
        assert np.abs(gray - luma).mean() < 1.5


@pytest.mark.parametrize("gray", [True, False])
@pytest.mark.parametrize("crop, start, stop", [((0, 0, W, H), 0, None), ((3, 5, 17, 11), 0, 9),
                                               ((1, 2, 40, 30), 7, 20), ((10, 0, 5, H), 40, None),
                                               (None, 44, 60), (None, 50, None), (None, 5, 5)])
def test_crop_and_range_equal_slicing_the_full_decode(media, gray, crop, start, stop):
    full = decode_all(media["mono"], gray=gray)
    x, y, w, h = crop or (0, 0, W, H)
    expected = [(j, t, im[y:y + h, x:x + w]) for j, t, im in full[start:stop]]
    got = decode_all(media["mono"], gray=gray, crop=crop, start=start, stop=stop)
    assert [(j, t) for j, t, _ in got] == [(j, t) for j, t, _ in expected]
    for (_, _, a), (_, _, b) in zip(got, expected):
        assert a.flags.c_contiguous
        np.testing.assert_array_equal(a, b)


@pytest.fixture(scope="module")
def long_decoded(media):
    return {gray: decode_all(media["long"], gray=gray) for gray in (True, False)}


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(gray=st.booleans(), x=st.integers(0, W - 1), y=st.integers(0, H - 1), w=st.integers(1, W),
       h=st.integers(1, H), start=st.integers(0, 80), length=st.integers(0, 80))
def test_any_crop_and_range_equal_slicing(media, long_decoded, gray, x, y, w, h, start, length):
    w, h = min(w, W - x), min(h, H - y)
    got = decode_all(media["long"], gray=gray, crop=(x, y, w, h), start=start, stop=start + length)
    expected = long_decoded[gray][start:start + length]
    assert [j for j, _, _ in got] == [j for j, _, _ in expected]
    for (_, t, a), (_, t_full, b) in zip(got, expected):
        assert t == t_full
        np.testing.assert_array_equal(a, b[y:y + h, x:x + w])


@pytest.mark.parametrize("start", [1, 29, 30, 31, 60, 74])
def test_seeking_into_a_later_group_of_pictures_is_exact(media, start):
    full = decode_all(media["long"], gray=True)
    got = decode_all(media["long"], gray=True, start=start, stop=start + 4)
    assert [j for j, _, _ in got] == list(range(start, min(start + 4, 75)))
    for (j, t, a) in got:
        assert t == full[j][1]
        np.testing.assert_array_equal(a, full[j][2])


def test_a_video_coded_in_rgb_decodes_exactly_and_gray_goes_through_swscale(tmp_path):
    # PNG frames in a .mov: lossless RGB, so no luma plane to slice (the gray path converts instead).
    frames = list(scene(4))
    path = tmp_path / "png.mov"
    with av.open(str(path), "w") as c:
        s = c.add_stream("png", rate=30)
        s.width, s.height, s.pix_fmt = W, H, "rgb24"
        for j, image in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            frame.pts = j
            c.mux(s.encode(frame))
        c.mux(s.encode(None))
    assert io.probe(path).codec == "png" and io.probe(path).n_frames == 4
    for (_, _, rgb), (_, _, gray), written in zip(io.iter_frames(path), io.iter_frames(path, gray=True), frames):
        np.testing.assert_array_equal(rgb, written)
        assert np.abs(gray - written.astype(float) @ [0.299, 0.587, 0.114]).max() <= 1  # full-range luma


def test_bad_crop_and_range(media):
    with pytest.raises(HarnessError, match="64x48"):
        next(io.iter_frames(media["mono"], crop=(60, 0, 10, 10)))
    with pytest.raises(ValueError):
        io.iter_frames(media["mono"], start=-1)


# --- audio ----------------------------------------------------------------------------------------

def click_times_s(track: io.AudioTrack, at: list[tuple[int, int]], shift_s: float = 0.0) -> list[float]:
    """Time on the video clock of the loudest sample within 10 ms of each click's expected time."""
    out = []
    for k, c in at:
        expected = round((k / track.rate_hz + shift_s - track.t0_s) * track.rate_hz)
        lo = max(0, expected - 500)
        m = lo + int(np.argmax(np.abs(track.samples[lo:expected + 500, c])))
        out.append(track.t0_s + m / track.rate_hz)
    return out


@pytest.mark.parametrize("name, rate, at", [("mono", 48000, MONO_CLICKS), ("stereo", 44100, STEREO_CLICKS)])
def test_aac_click_is_read_back_at_its_time(media, name, rate, at):
    track = io.read_audio(media[name])
    assert track.rate_hz == rate and track.samples.dtype == np.float32
    assert track.samples.shape[1] == (1 if name == "mono" else 2)
    assert track.t0_s == pytest.approx(0, abs=1e-9)
    for t, (k, _) in zip(click_times_s(track, at), at):
        assert abs(t - k / rate) * rate <= 2


def test_a_matroska_soundtrack_is_read_whole_at_its_times(media, tmp_path):
    """Matroska stamps audio frames in whole milliseconds (this copy truncates 42.67 ms to 42: 32 samples early at
    48 kHz): a timestamp places a frame to within a tick, so such rounding is neither a gap to fill nor an
    overlap to drop. (The packet copy keeps the AAC priming frame as sound, 1024 samples first.)"""
    mkv = remux(media["mono"], tmp_path / "mono.mkv")
    with av.open(str(mkv)) as c:
        assert c.streams.audio[0].time_base == Fraction(1, 1000)
    track, mp4 = io.read_audio(mkv), io.read_audio(media["mono"])
    n, prime = len(mp4.samples), 1024
    assert track.t0_s == pytest.approx(-prime / 48000, abs=1e-3)  # the first frame's time, to a tick
    assert n <= len(track.samples) - prime <= n + 1024  # the last frame's padding at most
    assert np.array_equal(track.samples[prime:prime + n], mp4.samples)  # nothing inserted or dropped


def test_audio_round_trip_keeps_length_and_level(media):
    track = io.read_audio(media["stereo"])
    assert track.samples.shape == (66150, 2)
    peak = track.samples[2900:3100, 0]
    assert 0.5 < np.abs(peak).max() < 1.0
    assert np.abs(track.samples[10000:20000]).max() < 0.01  # silence stays silent, no channel cross-talk


# A late video: the audio starts 0.1 s before the first frame. Late audio: the remux (packet copy,
# timestamps + 0.1 s) keeps the AAC priming packet as ordinary audio, 1024 samples before 0.1 s.
@pytest.mark.parametrize("which, t0_s", [("video", -0.1), ("audio", (4800 - 1024) / 48000)])
def test_stream_start_times_move_the_audio_on_the_video_clock(media, which, t0_s):
    track = io.read_audio(media[f"late_{which}"])
    assert track.t0_s == pytest.approx(t0_s, abs=1e-6)
    shift_s = -0.1 if which == "video" else 0.1
    for t, (k, _) in zip(click_times_s(track, MONO_CLICKS, shift_s), MONO_CLICKS):
        assert abs(t - (k / 48000 + shift_s)) * 48000 <= 2


def test_a_gap_in_the_soundtrack_keeps_later_samples_at_their_time(media):
    assert len(packets(media["audio_gap"], "audio")) == len(packets(media["mono"], "audio")) - 5
    track = io.read_audio(media["audio_gap"])
    assert track.samples.shape == (64000, 1)  # the gap is filled, so the click after it stays in place
    for t, (k, _) in zip(click_times_s(track, MONO_CLICKS), MONO_CLICKS):
        assert abs(t - k / 48000) * 48000 <= 2


def test_wav_file_is_read_with_soundfile(tmp_path):
    a = clicks(4800, 2, [(100, 1)])
    soundfile.write(tmp_path / "ref.wav", a, 48000, subtype="FLOAT")
    track = io.read_audio(tmp_path / "ref.wav")
    assert track.t0_s == 0 and track.rate_hz == 48000
    np.testing.assert_array_equal(track.samples, a)


# --- mute copy, determinism -----------------------------------------------------------------------

def test_mute_copy_has_the_same_video_packets_and_no_audio(media):
    with av.open(str(media["mute"])) as c:
        assert len(c.streams.audio) == 0 and len(c.streams.video) == 1
    src, dst = packets(media["mono"]), packets(media["mute"])
    assert len(src) == len(dst) == N_FRAMES
    for a, b in zip(src, dst):
        assert a[2] == b[2]
    np.testing.assert_array_equal(io.frame_times_s(media["mute"]), io.frame_times_s(media["mono"]))
    for (_, _, a), (_, _, b) in zip(decode_all(media["mono"]), decode_all(media["mute"])):
        np.testing.assert_array_equal(a, b)


def test_two_encodes_of_the_same_input_are_identical(media):
    assert packets(media["mono"]) == packets(media["again"])
    assert packets(media["mono"], "audio") == packets(media["again"], "audio")
    for (_, _, a), (_, _, b) in zip(decode_all(media["mono"]), decode_all(media["again"])):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(io.read_audio(media["mono"]).samples, io.read_audio(media["again"]).samples)


def test_repeated_small_encodes_are_byte_identical(tmp_path):
    # Small frames are where x264's AVX-512 code was seen to differ from run to run (7 bitstreams in 8 runs).
    frames = list(scene(12))
    runs = {tuple(packets(io.write_video(tmp_path / f"r{k}.mp4", frames, 30, threads=1))) for k in range(4)}
    assert len(runs) == 1


# --- write_video arguments ------------------------------------------------------------------------

def test_write_video_streams_and_reports_progress(tmp_path):
    seen = []

    def progress(items):
        for item in items:
            seen.append(1)
            yield item

    out = io.write_video(tmp_path / "p.mp4", scene(6), Fraction(25), progress=progress, threads=1)
    assert len(seen) == 6 and io.probe(out).n_frames == 6 and io.probe(out).fps == 25


@pytest.mark.parametrize("fps_hz, exact", [(30, Fraction(30)), (29.97, Fraction(30000, 1001)),
                                           (23.976, Fraction(24000, 1001)), (59.94, Fraction(60000, 1001)),
                                           (12.5, Fraction(25, 2)), (Fraction(240, 1), Fraction(240))])
def test_frame_rate_is_written_exactly(tmp_path, fps_hz, exact):
    info = io.probe(io.write_video(tmp_path / "v.mp4", scene(3, 16, 16), fps_hz, preset="ultrafast"))
    assert info.fps == exact and info.n_frames == 3
    np.testing.assert_allclose(io.frame_times_s(tmp_path / "v.mp4"), np.arange(3) / float(exact), atol=1e-9)


@pytest.mark.parametrize("frames, match", [([np.zeros((47, 64, 3), np.uint8)], "even"),
                                           ([np.zeros((48, 64), np.uint8)], "RGB"),
                                           ([np.zeros((48, 64, 3), np.float32)], "uint8"),
                                           ([], "no frames")])
def test_write_video_rejects_bad_frames_and_leaves_nothing(tmp_path, frames, match):
    with pytest.raises(ValueError, match=match):
        io.write_video(tmp_path / "bad.mp4", frames, 30)
    assert list(tmp_path.iterdir()) == []


def test_interrupted_write_leaves_the_old_file(tmp_path):
    dst = tmp_path / "v.mp4"
    dst.write_bytes(b"old")

    def failing():
        yield from scene(3)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        io.write_video(dst, failing(), 30)
    assert dst.read_bytes() == b"old" and list(tmp_path.iterdir()) == [dst]


# --- user errors ----------------------------------------------------------------------------------

READERS = {"probe": io.probe, "frame_times_s": io.frame_times_s, "read_audio": io.read_audio,
           "iter_frames": lambda p: list(io.iter_frames(p)), "iter_frames_gray": lambda p: list(io.iter_frames(
               p, gray=True)), "write_mute_copy": lambda p: io.write_mute_copy(p, p.parent / "never.mp4")}


@pytest.mark.parametrize("reader", READERS)
@pytest.mark.parametrize("name", ["missing.mp4", "truncated.mp4", "text.mp4", "truncated_faststart.mp4"])
def test_unreadable_files_are_harness_errors_naming_the_file(media, reader, name):
    path = media["dir"] / name
    with pytest.raises(HarnessError) as exc:
        READERS[reader](path)
    assert str(path) in str(exc.value) and exc.value.hint
    assert not (media["dir"] / "never.mp4").exists()


def test_a_truncated_file_is_not_silently_short(media):
    path = media["dir"] / "truncated_faststart.mp4"
    assert len(list(itertools.islice(io.iter_frames(path), 3))) == 3  # what is there can be read...
    for reader in READERS.values():
        with pytest.raises(HarnessError, match="truncated"):  # ...but reading it all says it is truncated
            reader(path)


def test_unwritable_output_is_a_harness_error(media, tmp_path):
    (tmp_path / "file").write_text("")
    for write in (lambda p: io.write_video(p, scene(2), 30), lambda p: io.write_mute_copy(media["mono"], p)):
        with pytest.raises(HarnessError, match="cannot be written") as exc:
            write(tmp_path / "file" / "out.mp4")  # its folder is a file
        assert "out.mp4" in str(exc.value)


@pytest.mark.parametrize("kw, match", [({"audio_rate_hz": 12345}, "AAC rate"), ({"preset": "quick"}, "preset"),
                                       ({"crf": 60}, "crf"), ({"audio": np.zeros((10, 3))}, "channels")])
def test_write_video_rejects_bad_arguments(tmp_path, kw, match):
    with pytest.raises(ValueError, match=match):
        io.write_video(tmp_path / "v.mp4", scene(2), 30, **kw)


def test_read_audio_on_a_mute_copy_says_what_to_do(media):
    with pytest.raises(HarnessError, match="no soundtrack") as exc:
        io.read_audio(media["mute"])
    assert str(media["mute"]) in str(exc.value) and "original video" in exc.value.hint


def test_read_audio_stream_out_of_range(media):
    with pytest.raises(HarnessError, match="no audio stream 1"):
        io.read_audio(media["mono"], stream=1)


def test_audio_file_is_not_a_video(tmp_path):
    soundfile.write(tmp_path / "a.wav", np.zeros(480, np.float32), 48000)
    with pytest.raises(HarnessError, match="no video stream"):
        io.probe(tmp_path / "a.wav")


# --- harness probe ----------------------------------------------------------------------------------

def test_cli_probe_table_and_json(media):
    out = run_harness("probe", media["stereo"])
    assert out.returncode == 0, out.stderr
    assert "30000/1001" in out.stdout and "64x48" in out.stdout and "44100 Hz, 2 ch" in out.stdout
    data = json.loads(run_harness("probe", media["mono"], "--json").stdout)
    assert data["n_frames"] == N_FRAMES and data["fps"] == "30/1" and data["audio"][0]["codec"] == "aac"


@pytest.mark.parametrize("name", ["missing.mp4", "truncated.mp4", "text.mp4"])
def test_cli_probe_bad_file_is_one_line_and_exit_2(media, name):
    out = run_harness("probe", media["dir"] / name)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and name in out.stderr and "Traceback" not in out.stderr


def _iphone_like(path, *, n=40, w=96, h=64, rotation_deg=270, jitter_ticks=None):
    """HEVC in QuickTime at 30000/1001 with a display rotation and a stereo 44.1 kHz AAC track, as an iPhone writes.

    ``jitter_ticks``: per-frame offsets of the timestamps, in ticks of 1/600 s (QuickTime's usual timescale),
    for a variable-rate file.
    """
    rate = Fraction(30000, 1001)
    stored = []
    with av.open(str(path), "w", format="mov") as c:
        v = c.add_stream("libx265", rate=rate)
        v.width, v.height, v.pix_fmt = w, h, "yuv420p"
        v.options = {"x265-params": "log-level=error:bframes=0"}
        v.codec_context.time_base = Fraction(1, 600)
        v.set_display_rotation(rotation_deg)
        a = c.add_stream("aac", rate=44100)
        a.layout = "stereo"
        y, x = np.mgrid[0:h, 0:w]
        for j in range(n):
            img = np.zeros((h, w, 3), np.uint8)
            img[..., 0] = (x * 2 + j * 3) % 256
            img[:8, :8] = 255
            stored.append(img)
            frame = av.VideoFrame.from_ndarray(img, format="rgb24")
            frame.time_base = v.codec_context.time_base
            frame.pts = round(j * 1001 / 30000 * 600) + (0 if jitter_ticks is None else int(jitter_ticks[j]))
            c.mux(v.encode(frame))
        c.mux(v.encode(None))
        k = np.arange(int(44100 * n / float(rate)))
        tone = (0.3 * np.sin(2 * np.pi * 440 * k / 44100)).astype(np.float32)
        for i in range(0, k.size, 1024):
            chunk = np.ascontiguousarray(np.stack([tone[i:i + 1024], -tone[i:i + 1024]]))
            af = av.AudioFrame.from_ndarray(chunk, format="fltp", layout="stereo")
            af.sample_rate, af.pts = 44100, i
            c.mux(a.encode(af))
        c.mux(a.encode(None))
    return path


@pytest.mark.parametrize("jitter", [False, True])
def test_a_phone_file_is_read_as_it_is_hevc_mov_rotated_ntsc_rate_stereo(tmp_path, jitter):
    """An iPhone-like file (HEVC, .mov, 29.97 fps, rotation 270, stereo 44.1 kHz, timestamps that jitter)."""
    ticks = np.random.default_rng(3).integers(-4, 5, 40) if jitter else None
    if ticks is not None:
        ticks[0] = 0
    path = _iphone_like(tmp_path / "IMG_0001.MOV", jitter_ticks=ticks)
    info = io.probe(path)
    assert (info.codec, info.n_frames) == ("hevc", 40)
    if ticks is None:
        assert info.fps == Fraction(30000, 1001)
    else:   # a variable rate: its mean, (n - 1) frames over first to last timestamp (+-4 ticks each)
        assert abs(info.fps_hz / (30000 / 1001) - 1) < 0.01
    assert (info.rotation_deg, info.width, info.height, info.coded_width, info.coded_height) == (270, 64, 96, 96, 64)
    assert info.audio[0].codec == "aac" and (info.audio[0].rate_hz, info.audio[0].channels) == (44100, 2)
    want_t = (np.round(np.arange(40) * 1001 / 30000 * 600) + (0 if ticks is None else ticks)) / 600
    assert np.allclose(io.frame_times_s(path), want_t - want_t[0], atol=1e-9)
    frames = list(io.iter_frames(path, gray=True))
    assert np.allclose([t for _, t, _ in frames], want_t - want_t[0], atol=1e-9)
    stored = [img for _, _, img in io.iter_frames(path, gray=True, orientation="stored")]
    assert all(np.array_equal(f, np.rot90(s, -1)) for (_, _, f), s in zip(frames, stored))
    assert frames[0][2].shape == (96, 64) and frames[0][2][:8, -8:].mean() > 200   # the stored top-left, turned
    mute = io.write_mute_copy(path, tmp_path / "IMG_0001_mute.MOV")
    assert packets(mute) == packets(path) and io.probe(mute).audio == () and io.probe(mute).rotation_deg == 270
    track = io.read_audio(path)
    assert track.rate_hz == 44100 and track.samples.shape[1] == 2 and abs(track.t0_s) < 1e-3
    assert np.corrcoef(track.samples[5000:20000, 0], -track.samples[5000:20000, 1])[0, 1] > 0.99


def test_irregular_frame_times_are_written_and_read_back_exactly(tmp_path):
    rng = np.random.default_rng(5)
    times = np.arange(N_FRAMES) / 30 + np.r_[0.0, rng.normal(0, 8e-4, N_FRAMES - 1)]
    times = np.rint(times * io.VIDEO_TIMESCALE_HZ) / io.VIDEO_TIMESCALE_HZ
    frames = list(scene())
    path = io.write_video(tmp_path / "vfr.mp4", frames, 30, times_s=times, audio=clicks(64000, 1, MONO_CLICKS))
    assert np.array_equal(io.frame_times_s(path), times)
    decoded = list(io.iter_frames(path))
    assert [t for _, t, _ in decoded] == pytest.approx(times, abs=1e-12)
    assert np.abs(decoded[7][2].astype(int) - frames[7]).mean() < 3
    assert io.probe(path).fps == Fraction(30)                 # the nominal rate stays
    assert io.read_audio(path).samples.shape[0] == 64000     # the soundtrack is whole
    for bad in (times[::-1], times + 0.01, np.r_[times[:5], times[4:]]):
        with pytest.raises(ValueError, match="times_s"):
            io.write_video(tmp_path / "bad.mp4", frames, 30, times_s=bad)
    assert not (tmp_path / "bad.mp4").exists()


def test_a_seek_into_a_rotated_video_keeps_the_rotation(tmp_path):
    """Frames reached by seeking to a later keyframe are turned upright as the first ones are."""
    path = io.write_video(tmp_path / "rot.mp4", scene(75), 30, rotation_deg=270)   # keyframes at 0, 1, 2 s
    whole = [img for _, _, img in io.iter_frames(path, gray=True)]
    stored = [img for _, _, img in io.iter_frames(path, gray=True, orientation="stored")]
    late = list(io.iter_frames(path, gray=True, start=65, crop=(3, 5, 20, 30)))
    assert [j for j, _, _ in late] == list(range(65, 75))
    assert all(np.array_equal(img, whole[j][5:35, 3:23]) for j, _, img in late)
    assert all(np.array_equal(w, np.rot90(s, -1)) for w, s in zip(whole, stored))
