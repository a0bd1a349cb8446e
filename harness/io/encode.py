"""Writing videos: H.264 (+ AAC) encoding like a phone (:func:`write_video`) and mute packet copies.

:func:`write_mute_copy` copies a video's packets bit for bit without its
soundtrack (what a contest hands to candidates); :func:`write_video` encodes
frames and a soundtrack the way a phone records them, reproducibly, for
synthetic contests and tests. Both write atomically.

Reproducibility
---------------
- x264's frame threads are deterministic, but the bitstream depends on the
  number of threads; :func:`write_video` pins it
  (:data:`DEFAULT_X264_THREADS`, or the process' thread budget,
  :mod:`harness.io.threads`) instead of letting x264 pick one from the
  machine's core count;
- x264's AVX-512 code is *not* reproducible run to run, even with one
  thread: :func:`write_video` caps x264 at AVX2 on such CPUs;
- a constant bit-rate cap is *not* reproducible with more than one thread
  (frame or slice threads): the VBV plans each frame's size from the
  estimated sizes of the frames other threads are still encoding, so the
  bitstream depends on their timing. :func:`write_video` encodes a capped
  video with one thread;
- x264's instruction set levels do not all give the same bitstream, so a
  video is byte-identical across machines only with the same x264 build and
  instruction set level;
- the native FFmpeg AAC encoder is reproducible run to run.

So with the same frames, audio and arguments, :func:`write_video` writes the
same packets, hence decodes to the same frames and samples, run after run.
The measurements behind these notes are in ``docs/benchmarks.md``
(Encoding).
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterable, Iterator
from fractions import Fraction
from pathlib import Path

import av
import av.error
import numpy as np

from harness import atomic
from harness.errors import HarnessError
from harness.io.audio import AAC_RATES_HZ, _audio_planes, _AudioFeed
from harness.io.frames import _upright
from harness.io.probing import _check_complete, _open_video, _user_errors
from harness.io.threads import encoder_threads

#: libx264 threads used by :func:`write_video` when ``threads`` is None. The
#: bitstream depends on the thread count, so a fixed number makes outputs
#: byte-identical from one machine to another (same x264 build).
DEFAULT_X264_THREADS = 4

#: Timescale of the video timestamps :func:`write_video` writes when given irregular frame times (MPEG's 90 kHz).
VIDEO_TIMESCALE_HZ = 90000

#: The x264 presets, fastest first (x265 has the same names).
X264_PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow",
                "placebo")

#: The video encoders :func:`write_video` drives: H.264 (x264), as most phones record, and HEVC (x265), as
#: recent phones do by default.
VIDEO_CODECS = ("libx264", "libx265")
#: The frame a bit-rate cap is stated for (:func:`bitrate_at_size`): the SURVISHNO phone's 1080x1920.
BITRATE_REFERENCE_PIXELS = 1080 * 1920


@contextlib.contextmanager
def _write_errors(path: str | os.PathLike, kinds: tuple[type[BaseException], ...] = (av.error.FFmpegError,)
                  ) -> Iterator[None]:
    """Turn a failure to write ``path`` (FFmpeg's, or the OS's for ``kinds=(OSError,)``) into a HarnessError."""
    try:
        yield
    except kinds as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise HarnessError(f"cannot be written ({reason})", path=path,
                           hint="check that its folder is writable and the disk is not full") from exc


@contextlib.contextmanager
def _replacing(dst: str | os.PathLike) -> Iterator[str]:
    """A temporary path next to ``dst`` (same suffix, so the muxer is guessed alike), renamed onto it on success."""
    with _write_errors(dst, (OSError,)), atomic.replacing(dst, keep_suffix=True) as tmp:
        yield str(tmp)


def _read_packets(container, stream, path) -> Iterator:
    """The packets of ``stream``, read errors raised as HarnessError about ``path`` (the source, not the output)."""
    with _user_errors(path):
        yield from container.demux(stream)


def write_mute_copy(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Copy a video without its soundtrack: the video packets bit for bit, no re-encoding.

    The first video stream's packets, timestamps and codec parameters are
    copied as they are (so the copy decodes to exactly the same frames at the
    same times); audio, subtitle and data streams are left out. Written
    atomically: a temporary file in ``dst``'s folder, renamed at the end.

    Parameters
    ----------
    src : path-like
        The original video.
    dst : path-like
        The mute copy; its suffix chooses the container (.mp4, .mov, .mkv).

    Returns
    -------
    Path
        ``dst``.

    Raises
    ------
    HarnessError
        ``src`` missing, unreadable or without a video stream; ``dst`` cannot be written.
    """
    dst = Path(dst)
    with _open_video(src) as (container, vs), _replacing(dst) as tmp:
        with _write_errors(dst), av.open(tmp, "w") as out:
            ovs = out.add_stream_from_template(vs)
            for key, value in vs.metadata.items():
                ovs.metadata[key] = value
            n_packets = 0
            for packet in _read_packets(container, vs, src):
                if packet.size == 0 and packet.dts is None:
                    continue  # the demuxer's end-of-stream marker
                packet.stream = ovs
                out.mux(packet)
                n_packets += 1
            _check_complete(vs, n_packets, src)
    return dst


def _exact_fps(fps_hz) -> Fraction:
    """30 -> 30/1, 29.97 -> 30000/1001, 23.976 -> 24000/1001; Fractions are kept as given."""
    if isinstance(fps_hz, Fraction):
        rate = fps_hz
    else:
        rate = Fraction(fps_hz).limit_denominator(1001)
        ntsc = Fraction(round(float(fps_hz) * 1.001) * 1000, 1001)
        if abs(float(ntsc) - float(fps_hz)) < 5e-4 and rate.denominator != 1:
            rate = ntsc
    if rate <= 0:
        raise ValueError(f"fps_hz must be > 0, not {fps_hz}")
    return rate


def write_video(path: str | os.PathLike, frames: Iterable[np.ndarray], fps_hz: float | Fraction, *,
                audio: np.ndarray | None = None, audio_rate_hz: int = 48000, audio_bitrate: int = 128000,
                crf: int = 18, preset: str = "medium", threads: int | None = None, rotation_deg: int = 0,
                times_s: np.ndarray | None = None, codec: str = "libx264", bitrate_bps: int = 0,
                progress: Callable[[Iterable], Iterable] | None = None) -> Path:
    """Encode frames (and a soundtrack) into an H.264 (or HEVC)/AAC video, the way a phone records one.

    Frames are consumed one at a time (a generator never has to hold the
    video). The video is libx264, yuv420p (BT.601 conversion by swscale),
    at the exact frame rate ``fps`` (30 -> 30/1, 29.97 -> 30000/1001):
    frame ``j`` has the time ``j / fps``; a keyframe every second (closed
    groups of pictures, so :func:`iter_frames` can seek).

    The optional audio is AAC at ``audio_rate_hz``, muxed interleaved with
    the video, and written whole (also past the last frame if it is longer).
    Its sample ``k`` is at ``k / audio_rate_hz`` on the video clock: both
    streams start at 0, the encoder's priming samples are signalled in the
    mp4 edit list (kept in audio samples, not rounded to ms) and
    :func:`read_audio` gives sample ``k`` back at ``k / audio_rate_hz``
    (within 2 samples), and the same number of samples.

    Written atomically (a temporary file in the same folder, renamed at the
    end): an interrupted call leaves no partial video.

    Determinism: with the same frames, audio and arguments, two calls write
    the same video and audio packets on one machine, hence identical decoded
    frames and samples (thread count pinned, x264's non-reproducible AVX-512
    code avoided); across machines only with the same x264 build and SIMD
    level (see the module's notes).

    Parameters
    ----------
    path : path-like
        Output video, normally ``.mp4``.
    frames : iterable of ndarray
        uint8 RGB images (H, W, 3), all the same size; H and W even.
    fps_hz : float or Fraction
        Frame rate.
    audio : ndarray, optional
        float samples at full scale +-1, shape (n,) (mono) or (n, 2) (stereo).
    audio_rate_hz : int
        Audio sample rate (an AAC rate: 48000, 44100, 32000...).
    audio_bitrate : int
        AAC bit rate, bit/s.
    crf : int
        x264 constant rate factor (0 lossless... 18 visually lossless... 51).
    preset : str
        x264 preset (``ultrafast`` ... ``veryslow``).
    bitrate_bps : int
        0: constant quality (``crf``). Otherwise a phone's constant bit-rate cap, bit/s: average bit rate
        ``b`` with a VBV of the same ``maxrate`` and a one-second ``bufsize`` (``crf`` is then unused); the
        stream's rate is the cap within a few per cent (less on a video too short for the rate control).
    threads : int, optional
        x264 threads; None is the process' thread budget (``$HARNESS_THREADS``, :mod:`harness.io.threads`),
        else :data:`DEFAULT_X264_THREADS` (fixed, for reproducible bitstreams). Unused under a bit-rate cap,
        which is encoded with one thread (the only count at which it is reproducible).
    times_s : ndarray, optional
        Each frame's timestamp, s (first 0, increasing; multiples of
        1/:data:`VIDEO_TIMESCALE_HZ`, else rounded to them), for a phone's
        irregular frame times; None: ``j / fps``. :func:`frame_times_s`
        reads them back exactly.
    rotation_deg : {0, 90, 180, 270}
        Store the frames as a phone does when filming upright: ``frames`` are
        the upright (displayed) images; the file holds ``np.rot90(image,
        -rotation_deg // 90)`` and a display matrix rotating them back
        (:attr:`VideoInfo.rotation_deg`). A phone whose sensor rows are read
        top to bottom stores 270 for a right-to-left column scan of the
        upright image, 90 for left to right.
    codec : {"libx264", "libx265"}
        The video encoder (:data:`VIDEO_CODECS`): H.264 or HEVC. For HEVC, x265 is run with one frame
        thread and one thread pool of ``threads`` (its bitstream then does not depend on the machine's
        core count) and closed groups of pictures.
    progress : callable, optional
        Wraps the frames iterable (e.g. :func:`harness.progress.bar`).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        No frames; a frame not uint8 (H, W, 3), of odd size, or of another size than the first; bad audio,
        audio rate, ``crf`` or ``preset``.
    HarnessError
        ``path`` cannot be written (folder not writable, disk full).
    """
    rate = _exact_fps(fps_hz)
    if int(audio_rate_hz) not in AAC_RATES_HZ:
        raise ValueError(f"audio_rate_hz must be an AAC rate {sorted(AAC_RATES_HZ)}, not {audio_rate_hz}")
    if codec not in VIDEO_CODECS:
        raise ValueError(f"codec must be one of {VIDEO_CODECS}, not {codec!r}")
    if preset not in X264_PRESETS:
        raise ValueError(f"preset must be one of {X264_PRESETS}, not {preset!r}")
    if not 0 <= crf <= 51:
        raise ValueError(f"crf must be within 0..51, not {crf}")
    if bitrate_bps < 0:
        raise ValueError(f"bitrate_bps must be 0 (crf) or a positive bit rate, not {bitrate_bps}")
    if rotation_deg not in (0, 90, 180, 270):
        raise ValueError(f"rotation_deg must be 0, 90, 180 or 270, not {rotation_deg}")
    turns = rotation_deg // 90
    # A capped rate is reproducible with one thread only (module notes).
    n_threads = 1 if bitrate_bps > 0 else encoder_threads(threads, DEFAULT_X264_THREADS)
    pts = None
    if times_s is not None:
        pts = np.rint(np.asarray(times_s, dtype=float) * VIDEO_TIMESCALE_HZ).astype(np.int64)
        if pts.ndim != 1 or pts.size == 0 or pts[0] != 0 or np.any(np.diff(pts) <= 0):
            raise ValueError(f"times_s must start at 0 and increase by at least 1/{VIDEO_TIMESCALE_HZ} s")
    planes = None if audio is None else _audio_planes(audio)
    items = progress(frames) if progress is not None else frames
    path = Path(path)
    # movie_timescale: the mp4 edit lists (audio priming, durations) in audio samples, not in ms.
    with _replacing(path) as tmp, _write_errors(path), av.open(
            tmp, "w", options={"movie_timescale": str(int(audio_rate_hz))}) as container:
        video = feed = None
        size = None
        for j, image in enumerate(items):
            image = np.asarray(image)
            if size is None:
                size = _check_first_frame(image)
                stored_h, stored_w = (size[1], size[0]) if turns % 2 else size
                video = container.add_stream(codec, rate=rate)
                video.width, video.height = stored_w, stored_h
                video.pix_fmt = "yuv420p"
                if turns:
                    video.set_display_rotation(rotation_deg)
                video.codec_context.thread_count = n_threads
                video.codec_context.gop_size = max(1, round(rate))  # a keyframe a second, as phones do
                if pts is not None:
                    video.codec_context.time_base = Fraction(1, VIDEO_TIMESCALE_HZ)
                video.options = {**_rate_options(crf, bitrate_bps), "preset": preset,
                                 **(_x264_determinism_options() if codec == "libx264" else
                                    {"x265-params": f"log-level=error:open-gop=0:frame-threads=1:"
                                                    f"pools={n_threads}"})}
                if planes is not None:
                    feed = _AudioFeed(container, planes, int(audio_rate_hz), audio_bitrate)
            elif image.shape != size + (3,) or image.dtype != np.uint8:
                raise ValueError(f"frame {j} is {image.dtype} {image.shape}, the first was uint8 {size + (3,)}")
            stored = _upright(image, (4 - turns) % 4) if turns else image
            frame = av.VideoFrame.from_ndarray(stored, format="rgb24")
            if pts is None:
                frame.pts = j
            elif j < pts.size:
                frame.time_base, frame.pts = video.codec_context.time_base, int(pts[j])
            else:
                raise ValueError(f"times_s has {pts.size} times, and frame {j} came")
            container.mux(video.encode(frame))
            if feed is not None:
                feed.until(int((j + 1) * audio_rate_hz / rate if pts is None
                               else (pts[j] / VIDEO_TIMESCALE_HZ + 1 / rate) * audio_rate_hz))
        if video is None:
            raise ValueError("write_video got no frames")
        container.mux(video.encode(None))
        if feed is not None:
            feed.close()
    return path


def bitrate_at_size(bitrate_bps: float, width_px: int, height_px: int) -> int:
    """A bit-rate cap stated for a 1080x1920 frame, scaled to a ``width_px`` x ``height_px`` one by pixel count.

    A phone's encoder spends its bits per pixel: 8 Mbit/s at 1080x1920 is the same compression as
    8 Mbit/s * (128 * 228) / (1080 * 1920) at 128x228. 0 stays 0 (no cap).
    """
    if bitrate_bps <= 0:
        return 0
    return max(1, int(round(bitrate_bps * width_px * height_px / BITRATE_REFERENCE_PIXELS)))


def _rate_options(crf: int, bitrate_bps: int) -> dict[str, str]:
    """The encoder's rate-control options: constant quality, or a constant bit rate held by the VBV."""
    if bitrate_bps <= 0:
        return {"crf": str(crf)}
    rate = str(int(bitrate_bps))
    return {"b": rate, "maxrate": rate, "bufsize": rate}


@functools.lru_cache(maxsize=1)
def _x264_determinism_options() -> dict[str, str]:
    """x264 options that make its output reproducible run to run on this machine.

    With its AVX-512 code x264 writes a different bitstream from one run to
    the next with the same input and one thread (small frames mostly);
    capped at AVX2 it is reproducible. So on a CPU with AVX-512 the
    instruction set is capped at AVX2 (which such a CPU also has); elsewhere
    x264 picks as usual.
    """
    try:
        flags = set(Path("/proc/cpuinfo").read_text().split())
    except OSError:
        return {}
    if "avx2" in flags and any(f.startswith("avx512") for f in flags):
        return {"x264-params": "asm=avx2"}
    return {}


def _check_first_frame(image: np.ndarray) -> tuple[int, int]:
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"frames must be uint8 RGB arrays (H, W, 3), not {image.dtype} {image.shape}")
    height, width = image.shape[:2]
    if width % 2 or height % 2:
        raise ValueError(f"H.264 yuv420p needs an even width and height, not {width}x{height}")
    return height, width
