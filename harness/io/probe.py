"""Video and audio input/output of the harness: probe, decode, mute copies and synthetic videos.

Everything that touches a media file goes through this module, so that the
rest of the harness sees plain numpy arrays on one clock:

- :func:`probe` describes a video (frame count, exact frame rate, size,
  codecs, audio streams) as a :class:`VideoInfo`;
- :func:`frame_times_s` and :func:`iter_frames` give the frames and their
  times on the **video clock** (first frame at 0 s, ``docs/conventions.md``),
  one decoded frame at a time, never the whole video in memory, upright as a
  player shows them (the file's display rotation applied: a phone filming
  upright stores its sensor's landscape frames and a rotation);
- :func:`read_audio` reads a soundtrack as float samples with ``t0_s``, the
  time of its first sample on the same video clock (container start times,
  edit lists and AAC encoder priming are accounted for);
- :func:`write_mute_copy` removes the soundtrack by copying the video
  packets bit for bit (what a contest hands to candidates);
- :func:`write_video` encodes H.264 (+ AAC) videos the way a phone records
  them, for synthetic contests and tests.

Media are read and written with PyAV (FFmpeg); WAV and FLAC audio files with
soundfile. Every user error (missing file, not a video, truncated or corrupt
file, missing stream) is raised as :class:`harness.errors.HarnessError`
naming the file; PyAV's own exceptions never leave this module.

Reproducibility
---------------
H.264 *decoding* is bit exact (the standard requires it): a file always
decodes to the same frames. FFmpeg's AAC decoder computes in floating point:
the same samples run after run on one machine (last-bit differences between
CPUs are possible). For *encoding*, measured with x264 core 165 and FFmpeg 8
(PyAV 18) on a Xeon with AVX-512:

- x264's frame threads are deterministic, but the bitstream depends on the
  number of threads; :func:`write_video` pins it
  (:data:`DEFAULT_X264_THREADS`) instead of letting x264 pick one from the
  machine's core count;
- x264's AVX-512 code is *not* reproducible run to run, even with one
  thread (up to 8 different bitstreams in 8 runs at 64x48, 2 in 8 at
  320x240; reproducible with ``mbtree=0``, ``bframes=0`` or
  ``rc-lookahead=0``, or with the instruction set capped at AVX2):
  :func:`write_video` caps x264 at AVX2 on such CPUs;
- x264's instruction set levels do not all give the same bitstream (AVX2
  and SSE2 differ at 320x240), so a video is byte-identical across
  machines only with the same x264 build and instruction set level;
- the native FFmpeg AAC encoder is reproducible run to run.

So with the same frames, audio and arguments, :func:`write_video` writes the
same packets, hence decodes to the same frames and samples, run after run.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import av.error
import cv2
import numpy as np

from harness import atomic
from harness.errors import HarnessError

#: libx264 threads used by :func:`write_video` when ``threads`` is None. The
#: bitstream depends on the thread count, so a fixed number makes outputs
#: byte-identical from one machine to another (same x264 build).
DEFAULT_X264_THREADS = 4

#: Audio files read with soundfile rather than PyAV (their ``t0_s`` is 0).
SOUNDFILE_SUFFIXES = (".wav", ".flac", ".aif", ".aiff")

#: Pixel formats whose first plane is 8-bit luma: the gray path slices it directly.
_LUMA_PLANE_FORMATS = frozenset({
    "yuv420p", "yuvj420p", "yuv422p", "yuvj422p", "yuv444p", "yuvj444p", "yuv440p", "yuvj440p",
    "yuv411p", "yuv410p", "yuva420p", "nv12", "nv21", "nv16", "gray",
})

#: Timescale of the video timestamps :func:`write_video` writes when given irregular frame times (MPEG's 90 kHz).
VIDEO_TIMESCALE_HZ = 90000

#: Sample rates of AAC (ISO/IEC 14496-3 sampling frequency index).
AAC_RATES_HZ = frozenset({96000, 88200, 64000, 48000, 44100, 32000, 24000, 22050, 16000, 12000, 11025, 8000, 7350})

#: The x264 presets, fastest first.
X264_PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow",
                "placebo")

_NO_SOUNDTRACK_HINT = ("use the original video with its soundtrack (a mute copy has none), "
                       "or the audio file recorded with it")


@dataclass(frozen=True)
class AudioInfo:
    """One audio stream of a container.

    Attributes
    ----------
    index : int
        Position among the container's audio streams: the ``stream`` argument of :func:`read_audio`.
    codec : str
        FFmpeg codec name (``"aac"``, ``"pcm_s16le"``...).
    rate_hz : int
        Sample rate.
    channels : int
        Number of channels.
    duration_s : float or None
        Stream duration as stated by the container, None if it states none.
    """

    index: int
    codec: str
    rate_hz: int
    channels: int
    duration_s: float | None


@dataclass(frozen=True)
class VideoInfo:
    """What :func:`probe` knows of a video file.

    Attributes
    ----------
    path : str
        The file.
    n_frames : int
        Exact number of frames presented (packets counted, edit-list discards excluded).
    fps_hz : float
        Frame rate, ``float(fps)``.
    fps : Fraction
        Exact frame rate (``30/1``, ``30000/1001``).
    width, height : int
        Frame size in pixels as displayed (the display rotation applied), the
        size of the images :func:`iter_frames` gives by default.
    duration_s : float
        Duration of the video stream: from the first frame's time to the end of the last frame.
    codec : str
        FFmpeg video codec name (``"h264"``, ``"hevc"``...).
    audio : tuple of AudioInfo
        The audio streams, in order; empty for a mute video.
    rotation_deg : int
        Display rotation, degrees counter-clockwise (0, 90, 180 or 270), that a
        player applies to the stored frames: displayed = ``np.rot90(stored,
        rotation_deg // 90)``. A phone filming upright stores its sensor's
        landscape frames, whose rows its rolling shutter reads top to bottom,
        with 270 (or 90): displayed upright, those rows are the columns, read
        right to left (left to right), the paper's case.
    coded_width, coded_height : int
        Frame size as stored in the file (before the display rotation).
    """

    path: str
    n_frames: int
    fps_hz: float
    fps: Fraction
    width: int
    height: int
    duration_s: float
    codec: str
    audio: tuple[AudioInfo, ...]
    rotation_deg: int = 0
    coded_width: int = 0
    coded_height: int = 0


@dataclass(frozen=True)
class AudioTrack:
    """A decoded soundtrack.

    Attributes
    ----------
    samples : ndarray of float32, shape (n, channels)
        Samples at full scale +-1.
    rate_hz : int
        Sample rate.
    t0_s : float
        Time of sample 0 on the video clock (video's first frame at 0 s): sample
        ``k`` is at ``t0_s + k / rate_hz``.
    path : str
        The file read.
    """

    samples: np.ndarray
    rate_hz: int
    t0_s: float
    path: str

    @property
    def times_s(self) -> np.ndarray:
        """Time of each sample on the video clock, in s."""
        return self.t0_s + np.arange(len(self.samples)) / self.rate_hz


# ---------------------------------------------------------------------------
# Boundary: PyAV errors -> HarnessError
# ---------------------------------------------------------------------------

@contextlib.contextmanager
def _user_errors(path: str | os.PathLike) -> Iterator[None]:
    """Turn what PyAV or the OS raise about ``path`` into a :class:`HarnessError`."""
    try:
        yield
    except HarnessError:
        raise
    except FileNotFoundError as exc:
        missing = exc.filename if exc.filename is not None else path
        raise HarnessError("no such file", path=missing, hint="check the path") from exc
    except IsADirectoryError as exc:
        raise HarnessError("is a folder, not a media file", path=path) from exc
    except PermissionError as exc:
        raise HarnessError("cannot be read: permission denied", path=path) from exc
    except av.error.InvalidDataError as exc:
        raise HarnessError("is not a readable media file (not a video, or corrupt or truncated)", path=path,
                           hint="check that the file is a complete video, e.g. that its copy or download finished"
                           ) from exc
    except (av.error.FFmpegError, OSError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise HarnessError(f"cannot be read ({reason})", path=path,
                           hint="check that the file is a complete, uncorrupted video") from exc


def _open_input(path: str | os.PathLike) -> av.container.InputContainer:
    if not os.path.exists(path):
        raise HarnessError("no such file", path=path, hint="check the path")
    return av.open(os.fspath(path))


def _video_stream(container, path) -> av.video.stream.VideoStream:
    if not container.streams.video:
        raise HarnessError("has no video stream", path=path, hint="give a video file (e.g. .mp4, .mov)")
    return container.streams.video[0]


@contextlib.contextmanager
def _open_video(path: str | os.PathLike) -> Iterator[tuple[object, av.video.stream.VideoStream]]:
    """Open ``path`` for reading its first video stream; user errors become HarnessError."""
    with _user_errors(path), _open_input(path) as container:
        yield container, _video_stream(container, path)


# ---------------------------------------------------------------------------
# Packet scan (demux only, no decoding)
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _Scan:
    """The presented video packets of a file, in decode order (no decoding done)."""

    pts: np.ndarray          # int64, decode order
    keyframe: np.ndarray     # bool, decode order
    last_duration: int       # duration of the last presented frame, in time_base units (0 if unknown)
    time_base: Fraction

    @property
    def sorted_pts(self) -> np.ndarray:
        return np.sort(self.pts)


def _check_complete(stream, n_packets: int, path) -> None:
    """HarnessError if fewer packets were read than the container's index lists (a truncated file)."""
    stated = stream.frames
    if stated and n_packets < stated:
        kind = "video frames" if stream.type == "video" else f"{stream.type} packets"
        raise HarnessError(f"is truncated: only {n_packets} of its {stated} {kind} are present", path=path,
                           hint="copy or download the file again")


def _scan(container, stream, path) -> _Scan:
    """Demux every packet of ``stream`` (cheap: no decoding) and check the count against the container's."""
    pts, key, durations = [], [], {}
    n_packets = 0
    for packet in container.demux(stream):
        if packet.size == 0:
            continue  # the demuxer's end-of-stream marker
        n_packets += 1
        if packet.is_discard:
            continue  # decoded as a reference but never presented (edit list)
        if packet.pts is None:
            raise HarnessError("has video packets without timestamps", path=path,
                               hint="remux it into an mp4 or mov container (e.g. ffmpeg -i IN -c copy OUT.mp4)")
        pts.append(packet.pts)
        key.append(packet.is_keyframe)
        durations[packet.pts] = packet.duration or 0
    _check_complete(stream, n_packets, path)
    if not pts:
        raise HarnessError("has no video frames", path=path)
    pts_arr = np.asarray(pts, dtype=np.int64)
    return _Scan(pts=pts_arr, keyframe=np.asarray(key, dtype=bool), last_duration=durations[int(pts_arr.max())],
                 time_base=Fraction(stream.time_base))


def _times_s(pts: np.ndarray, pts0: int, time_base: Fraction) -> np.ndarray:
    return (pts - pts0).astype(np.float64) * time_base.numerator / time_base.denominator


def _frame_rate(stream, path) -> Fraction:
    """The exact frame rate: the nominal rate when it agrees with the mean one, else the mean."""
    mean, nominal = stream.average_rate, stream.guessed_rate
    if mean and nominal and abs(float(mean) / float(nominal) - 1) < 1e-3:
        return Fraction(nominal)
    rate = mean or nominal or stream.base_rate
    if not rate:
        raise HarnessError("states no frame rate", path=path)
    return Fraction(rate)


# ---------------------------------------------------------------------------
# Probe
# ---------------------------------------------------------------------------

def _audio_infos(container) -> tuple[AudioInfo, ...]:
    infos = []
    for k, s in enumerate(container.streams.audio):
        cc = s.codec_context
        duration_s = float(s.duration * s.time_base) if s.duration is not None and s.time_base else None
        infos.append(AudioInfo(index=k, codec=cc.name, rate_hz=int(cc.sample_rate), channels=int(cc.layout.nb_channels),
                               duration_s=duration_s))
    return tuple(infos)


def _display_rotation_deg(path) -> int:
    """The display rotation of the first frame (0 when the file states none), decoding only that frame."""
    with _open_video(path) as (container, vs):
        for frame in container.decode(vs):
            return _quarter_turns(frame) * 90
    return 0


def _quarter_turns(frame) -> int:
    """Counter-clockwise quarter turns (0-3) of a decoded frame's display rotation.

    The display matrix's rotation (PyAV's ``frame.rotation``: ``np.rot90(stored, k)``
    is displayed, as OpenCV's and FFmpeg's players show it), to the nearest
    quarter turn; a mirror flip in the matrix is not applied (phones do not
    store one for their back cameras).
    """
    return round((frame.rotation or 0) / 90) % 4


_ROTATE = {1: cv2.ROTATE_90_COUNTERCLOCKWISE, 2: cv2.ROTATE_180, 3: cv2.ROTATE_90_CLOCKWISE}


def _upright(image: np.ndarray, turns: int) -> np.ndarray:
    """``np.rot90(image, turns)`` as a fresh C-contiguous array the caller owns (OpenCV's SIMD rotation)."""
    if turns:
        return cv2.rotate(image, _ROTATE[turns])
    return image if image.base is None and image.flags.c_contiguous else np.array(image, order="C")


def _stored_box(box: tuple[int, int, int, int], turns: int, coded_w: int, coded_h: int) -> tuple[int, int, int, int]:
    """The stored-frame box that ``turns`` counter-clockwise quarter turns bring onto the displayed ``box``."""
    x, y, w, h = box
    if turns == 0:
        return box
    if turns == 1:    # displayed (row i, col j) = stored (row j, col coded_w - 1 - i)
        return coded_w - y - h, x, h, w
    if turns == 2:
        return coded_w - x - w, coded_h - y - h, w, h
    return y, coded_h - x - w, h, w   # turns == 3: displayed (i, j) = stored (coded_h - 1 - j, i)


def probe(path: str | os.PathLike) -> VideoInfo:
    """Describe a video file: frames, exact frame rate, size, duration, codecs, audio streams.

    The frame count is exact: the video packets are counted (demuxed, not
    decoded; fast), so a container that states no count, or a wrong one, is
    not trusted.

    Parameters
    ----------
    path : path-like
        A video file (mp4, mov, mkv...).

    Returns
    -------
    VideoInfo

    Raises
    ------
    HarnessError
        The file is missing, not a video, truncated or corrupt, or has no video stream.
    """
    with _open_video(path) as (container, vs):
        cc = vs.codec_context
        info = dict(path=os.fspath(path), fps=_frame_rate(vs, path), coded_width=int(cc.width),
                    coded_height=int(cc.height), codec=cc.name, audio=_audio_infos(container))
        scan = _scan(container, vs, path)
    info["rotation_deg"] = _display_rotation_deg(path)
    turned = info["rotation_deg"] in (90, 270)
    info["width"], info["height"] = ((info["coded_height"], info["coded_width"]) if turned
                                     else (info["coded_width"], info["coded_height"]))
    pts = scan.sorted_pts
    end = int(pts[-1]) + scan.last_duration if scan.last_duration > 0 else None
    if end is None:
        duration_s = len(pts) / float(info["fps"])
    else:
        duration_s = float((end - int(pts[0])) * scan.time_base)
    return VideoInfo(n_frames=len(pts), fps_hz=float(info["fps"]), duration_s=duration_s, **info)


def frame_times_s(path: str | os.PathLike) -> np.ndarray:
    """Presentation time of each frame on the video clock, first frame at 0 s.

    Frame ``j`` is at ``t_j`` = its presentation timestamp minus the first
    frame's (``docs/conventions.md``); for a constant-rate video that is
    ``j / fps``. Read from the packets, without decoding.

    Parameters
    ----------
    path : path-like
        A video file.

    Returns
    -------
    ndarray of float64, shape (n_frames,)
        Increasing times in s.

    Raises
    ------
    HarnessError
        As :func:`probe`.
    """
    with _open_video(path) as (container, vs):
        scan = _scan(container, vs, path)
    pts = scan.sorted_pts
    return _times_s(pts, int(pts[0]), scan.time_base)


# ---------------------------------------------------------------------------
# Frames
# ---------------------------------------------------------------------------

def _crop_box(crop, width: int, height: int, path) -> tuple[int, int, int, int]:
    if crop is None:
        return 0, 0, width, height
    x, y, w, h = (int(v) for v in crop)
    if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > width or y + h > height:
        raise HarnessError(f"crop (x={x}, y={y}, w={w}, h={h}) is not inside the {width}x{height} frame", path=path,
                           hint="give crop=(x, y, w, h) in pixels, within the frame")
    return x, y, w, h


def _gray_image(frame, box) -> np.ndarray:
    """The luma of ``frame`` inside ``box``: a slice of the decoder's Y plane when it is 8-bit, else swscale.

    Possibly a view of the decoder's buffer: :func:`_upright` makes the copy.
    """
    x, y, w, h = box
    if frame.format.name in _LUMA_PLANE_FORMATS:
        plane = frame.planes[0]
        rows = np.frombuffer(plane, np.uint8, count=plane.line_size * plane.height).reshape(plane.height,
                                                                                              plane.line_size)
        return rows[y:y + h, x:x + w]
    return frame.to_ndarray(format="gray")[y:y + h, x:x + w]


def _rgb_image(frame, box) -> np.ndarray:
    """RGB of ``frame`` inside ``box`` (swscale's BT.601 conversion of the whole frame, then sliced)."""
    x, y, w, h = box
    rgb = frame.to_ndarray(format="rgb24")
    return rgb[y:y + h, x:x + w]


def _seek_target(scan: _Scan, start: int) -> int | None:
    """Timestamp of a keyframe from which decoding presents frame ``start`` and every later one, exactly.

    The keyframe must be presented no later than frame ``start``, no packet
    decoded after it may be presented before it (a closed group of
    pictures: no leading frames that reference what comes before), and no
    packet decoded before it may be presented at or after frame ``start``.
    None when there is no such keyframe after the first packet (decode from
    the start instead).
    """
    pts = scan.pts
    target = scan.sorted_pts[start]
    suffix_min = np.minimum.accumulate(pts[::-1])[::-1]
    prefix_max = np.maximum.accumulate(pts)
    for d in np.flatnonzero(scan.keyframe)[::-1]:
        if d == 0 or pts[d] > target:
            continue
        if suffix_min[d] == pts[d] and prefix_max[d - 1] < target:
            return int(pts[d])
    return None


def iter_frames(path: str | os.PathLike, *, gray: bool = False, crop: tuple[int, int, int, int] | None = None,
                start: int = 0, stop: int | None = None,
                orientation: str = "display") -> Iterator[tuple[int, float, np.ndarray]]:
    """Decode a video one frame at a time, as ``(j, t_s, image)``.

    The video is streamed: one decoded frame is held at a time (plus the
    decoder's few reference frames), never the whole video. Decoding uses
    the decoder's frame and slice threads.

    Parameters
    ----------
    path : path-like
        A video file.
    gray : bool
        False: RGB images, uint8 (H, W, 3). True: luma images, uint8 (H, W),
        taken directly from the decoder's Y plane when the pixel format is
        8-bit YUV (no colour conversion, the fast path): these are the
        luma values *as coded*, i.e. in the video range 16..235 for a
        standard (limited range) video, ``Y = 16 + (65.481 R + 128.553 G +
        24.966 B) / 255`` for BT.601. Other pixel formats (RGB-coded or
        more than 8 bits) are converted to 8-bit gray by swscale (for an
        RGB-coded video: full range, ``0.299 R + 0.587 G + 0.114 B``).
    crop : (x, y, w, h), optional
        Region in pixels (``x`` column, ``y`` row of its top-left corner), in
        the images' orientation. For gray images it is sliced from the luma
        plane before anything is copied (and only the slice is rotated);
        RGB images are converted whole then sliced, so that a crop is exactly
        the slice of the full image (chroma interpolation reaches across the
        crop's border).
    start, stop : int
        Frame range ``start <= j < stop`` (as a Python slice; ``stop`` None
        is the end). Frames before ``start`` are never converted; when the
        video has a suitable keyframe the decoder seeks to it, and the seek
        is verified (exact frame indices), falling back to decoding from
        the start and dropping frames.
    orientation : {"display", "stored"}
        ``"display"``: upright as a player shows them, the file's display
        rotation applied (:attr:`VideoInfo.rotation_deg`; sizes
        :attr:`VideoInfo.width` x :attr:`VideoInfo.height`), the frame the
        paper's rolling-shutter model describes for a phone filming upright.
        ``"stored"``: as coded in the file, unrotated.

    Yields
    ------
    j : int
        Frame index, 0-based.
    t_s : float
        Frame time on the video clock (first frame at 0 s), as :func:`frame_times_s`.
    image : ndarray of uint8
        (h, w, 3) RGB or (h, w) gray; a fresh array the caller may keep.

    Raises
    ------
    ValueError
        ``start`` or ``stop`` negative.
    HarnessError
        The file is missing, not a video, corrupt or truncated (also while
        iterating), or ``crop`` is not inside the frame.
    """
    if start < 0 or (stop is not None and stop < 0):
        raise ValueError(f"start and stop must be >= 0, not start={start}, stop={stop}")
    if crop is not None and len(crop) != 4:
        raise ValueError(f"crop must be (x, y, w, h), not {crop!r}")
    if orientation not in ("display", "stored"):
        raise ValueError(f"orientation must be 'display' or 'stored', not {orientation!r}")
    return _iter_frames(path, gray, crop, start, stop, orientation == "display")


def _frames_from(path, crop, seek_pts: int | None,
                 upright: bool) -> Iterator[tuple[object, tuple[int, int, int, int], int]]:
    """Decoded PyAV frames with the stored crop box and the quarter turns to apply.

    From the start, or from the keyframe presented at ``seek_pts``. ``crop`` is
    in the output orientation: displayed when ``upright`` (the first decoded
    frame's display rotation, kept for the whole video: FFmpeg attaches the
    stream's display matrix to every frame, after a seek too), else stored.
    """
    with _open_video(path) as (container, vs):
        coded_w, coded_h = vs.codec_context.width, vs.codec_context.height
        vs.thread_type = "AUTO"  # frame and slice threads
        turns = box = None
        if seek_pts is not None:
            container.seek(seek_pts, stream=vs, backward=True)
        for frame in container.decode(vs):
            if frame.pts is None:
                raise HarnessError("has video frames without timestamps", path=path,
                                   hint="remux it into an mp4 or mov container (e.g. ffmpeg -i IN -c copy OUT.mp4)")
            if box is None:
                if turns is None:
                    turns = _quarter_turns(frame) if upright else 0
                shown_w, shown_h = (coded_h, coded_w) if turns % 2 else (coded_w, coded_h)
                box = _stored_box(_crop_box(crop, shown_w, shown_h, path), turns, coded_w, coded_h)
            yield frame, box, turns


def _stated_frames(path) -> int:
    """The container's frame count (0 if it states none)."""
    with _open_video(path) as (_, vs):
        return int(vs.frames or 0)


def _iter_frames(path, gray, crop, start, stop, upright) -> Iterator[tuple[int, float, np.ndarray]]:
    if stop is not None and stop <= start:
        return
    convert = _gray_image if gray else _rgb_image
    index_of, pts0, seek_pts = None, None, None
    if start > 0:
        with _open_video(path) as (container, vs):
            scan = _scan(container, vs, path)
        pts = scan.sorted_pts
        if start >= len(pts):
            return
        index_of = {int(p): j for j, p in enumerate(pts)}
        pts0 = int(pts[0])
        seek_pts = _seek_target(scan, start)
    decoder = _frames_from(path, crop, seek_pts, upright)
    source = decoder
    if seek_pts is not None:
        first = next(decoder, None)
        if first is None or first[0].pts != seek_pts:  # the seek did not land as planned: decode and drop
            decoder.close()
            decoder = source = _frames_from(path, crop, None, upright)
        else:
            source = itertools.chain([first], decoder)
    with contextlib.closing(decoder):
        j, n_decoded = -1, 0
        for frame, box, turns in source:
            n_decoded += 1
            if index_of is None:
                j += 1
                if pts0 is None:
                    pts0 = frame.pts
            else:
                j = index_of.get(frame.pts, -1)
            if j < start:
                continue
            if stop is not None and j >= stop:
                break
            yield j, float((frame.pts - pts0) * frame.time_base), _upright(convert(frame, box), turns)
        else:
            if index_of is None and n_decoded < _stated_frames(path):
                frame_times_s(path)  # fewer frames than the index says: raises if the file is truncated


# ---------------------------------------------------------------------------
# Audio
# ---------------------------------------------------------------------------

def _frame_samples(frame) -> np.ndarray:
    """An audio frame as float32 (n, channels) at full scale +-1."""
    arr = frame.to_ndarray()
    channels = frame.layout.nb_channels
    arr = arr.T if frame.format.is_planar else arr.reshape(-1, channels)
    if arr.dtype == np.uint8:
        return ((arr.astype(np.float32) - 128.0) / 128.0)
    if np.issubdtype(arr.dtype, np.integer):
        return arr.astype(np.float32) / float(-np.iinfo(arr.dtype).min)
    return arr.astype(np.float32, copy=False)


def _first_video_time_s(path) -> float | None:
    """Time of the first presented video frame on the container clock, None without a video stream."""
    with _user_errors(path), _open_input(path) as container:
        if not container.streams.video:
            return None
        vs = container.streams.video[0]
        first = []
        for packet in container.demux(vs):
            if packet.size and not packet.is_discard and packet.pts is not None:
                first.append(packet.pts)
            if len(first) >= 32:  # the first presented frame is among the first few decoded
                break
        if not first:
            return None
        return float(min(first) * vs.time_base)


def _decoded_audio(container, stream) -> Iterator:
    """The decoded frames of ``stream``, with a None before each packet's (to count the packets)."""
    for packet in container.demux(stream):
        if packet.size:
            yield None
        yield from packet.decode()


def _decode_audio(container, stream, path) -> tuple[np.ndarray, float | None]:
    """Decode a whole audio stream: samples (n, ch) placed by their timestamps, and the first one's time."""
    rate = stream.codec_context.sample_rate
    chunks, t_first, next_k, n_packets = [], None, 0, 0
    for frame in _decoded_audio(container, stream):
        if frame is None:
            n_packets += 1
            continue
        samples = _frame_samples(frame)
        if frame.pts is not None and frame.time_base:
            t = float(frame.pts * frame.time_base)
            if t_first is None:
                t_first = t
            k = round((t - t_first) * rate)
            if k > next_k + 1:  # a gap in the recording: keep later samples at their time
                chunks.append(np.zeros((k - next_k, samples.shape[1]), np.float32))
                next_k = k
            elif k < next_k - 1:  # overlap: drop what was already placed
                samples = samples[next_k - k:]
        chunks.append(samples)
        next_k += len(samples)
    _check_complete(stream, n_packets, path)
    if not chunks:
        raise HarnessError("has an empty audio stream", path=path, hint=_NO_SOUNDTRACK_HINT)
    samples = np.concatenate(chunks)
    if stream.duration is not None and stream.time_base and t_first is not None:
        # The encoder pads the last frame; the container's stated duration says where the sound ends.
        end = stream.duration * stream.time_base + (stream.start_time or 0) * stream.time_base
        n_end = round((float(end) - t_first) * rate)
        if 0 < n_end < len(samples) <= n_end + 4096:
            samples = samples[:n_end]
    return np.ascontiguousarray(samples), t_first


def read_audio(path: str | os.PathLike, *, stream: int = 0) -> AudioTrack:
    """Read a soundtrack, with the time of its first sample on the video clock.

    From a video container (or any file FFmpeg reads), the audio stream is
    decoded with PyAV. ``t0_s`` is the time of the first decoded sample
    minus the time of the video's first frame: container start times and
    edit lists are honoured, and the AAC encoder's priming samples, which
    FFmpeg drops as the edit list tells it, are not returned. A click
    written at sample ``k`` by :func:`write_video` is read back at
    ``t0_s + k' / rate_hz`` with ``k'`` within a couple of samples of ``k``.
    Gaps between timestamped audio frames are filled with zeros so that
    every sample stays at its time. WAV/FLAC/AIFF files are read with
    soundfile, with ``t0_s = 0``.

    Parameters
    ----------
    path : path-like
        A video with a soundtrack, or an audio file.
    stream : int
        Which audio stream (0 = the first), as :attr:`AudioInfo.index`.

    Returns
    -------
    AudioTrack
        float32 samples, shape (n, channels), full scale +-1.

    Raises
    ------
    HarnessError
        Missing, unreadable or corrupt file; no audio stream (e.g. a mute copy); no such ``stream``.
    """
    if Path(path).suffix.lower() in SOUNDFILE_SUFFIXES:
        return _read_audio_file(path)
    video_t0_s = _first_video_time_s(path)
    with _user_errors(path), _open_input(path) as container:
        audio = container.streams.audio
        if not audio:
            raise HarnessError("has no soundtrack (no audio stream)", path=path, hint=_NO_SOUNDTRACK_HINT)
        if not 0 <= stream < len(audio):
            raise HarnessError(f"has no audio stream {stream} (it has {len(audio)})", path=path,
                               hint=f"give stream=0..{len(audio) - 1}")
        s = audio[stream]
        samples, t_first = _decode_audio(container, s, path)
        rate = int(s.codec_context.sample_rate)
    t0_s = (t_first or 0.0) - (video_t0_s or 0.0)
    return AudioTrack(samples=samples, rate_hz=rate, t0_s=float(t0_s), path=os.fspath(path))


def _read_audio_file(path) -> AudioTrack:
    import soundfile

    if not os.path.exists(path):
        raise HarnessError("no such file", path=path, hint="check the path")
    try:
        samples, rate = soundfile.read(os.fspath(path), dtype="float32", always_2d=True)
    except (RuntimeError, OSError) as exc:  # soundfile.LibsndfileError is a RuntimeError
        raise HarnessError(f"is not a readable audio file ({exc})", path=path) from exc
    return AudioTrack(samples=np.ascontiguousarray(samples), rate_hz=int(rate), t0_s=0.0, path=os.fspath(path))


# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------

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


def _audio_planes(audio) -> np.ndarray:
    """Audio as float32 (channels, n), contiguous, for FFmpeg's planar float format."""
    a = np.asarray(audio, dtype=np.float32)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[1] not in (1, 2):
        raise ValueError(f"audio must have shape (n,) or (n, 1 or 2 channels), not {np.shape(audio)}")
    if not np.all(np.isfinite(a)):
        raise ValueError("audio has NaN or infinite samples")
    return np.ascontiguousarray(a.T)


class _AudioFeed:
    """Encodes an audio signal chunk by chunk, as far as the video has gone (interleaved muxing)."""

    def __init__(self, container, planes: np.ndarray, rate_hz: int, bitrate: int):
        self.container, self.planes, self.rate_hz = container, planes, rate_hz
        self.layout = "mono" if planes.shape[0] == 1 else "stereo"
        self.stream = container.add_stream("aac", rate=rate_hz)
        self.stream.layout = self.layout
        self.stream.bit_rate = int(bitrate)
        self.frame_size = 1024  # AAC frame; the native encoder's frame_size is known only once opened
        self.next_k = 0

    def until(self, k_end: int) -> None:
        """Encode the samples before ``k_end`` (at most the whole signal)."""
        k_end = min(k_end, self.planes.shape[1])
        while self.next_k < k_end:
            chunk = self.planes[:, self.next_k:min(self.next_k + self.frame_size, k_end)]
            frame = av.AudioFrame.from_ndarray(np.ascontiguousarray(chunk), format="fltp", layout=self.layout)
            frame.rate = self.rate_hz
            frame.pts = self.next_k
            self.container.mux(self.stream.encode(frame))
            self.next_k += chunk.shape[1]

    def close(self) -> None:
        self.until(self.planes.shape[1])
        self.container.mux(self.stream.encode(None))


def write_video(path: str | os.PathLike, frames: Iterable[np.ndarray], fps_hz: float | Fraction, *,
                audio: np.ndarray | None = None, audio_rate_hz: int = 48000, audio_bitrate: int = 128000,
                crf: int = 18, preset: str = "medium", threads: int | None = None, rotation_deg: int = 0,
                times_s: np.ndarray | None = None, progress: Callable[[Iterable], Iterable] | None = None) -> Path:
    """Encode frames (and a soundtrack) into an H.264/AAC video, the way a phone records one.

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
    (measured to the sample at 44.1 and 48 kHz; the tests allow 2), and
    the same number of samples.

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
    threads : int, optional
        x264 threads; None is :data:`DEFAULT_X264_THREADS` (fixed, for reproducible bitstreams).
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
    if preset not in X264_PRESETS:
        raise ValueError(f"preset must be one of {X264_PRESETS}, not {preset!r}")
    if not 0 <= crf <= 51:
        raise ValueError(f"crf must be within 0..51, not {crf}")
    if rotation_deg not in (0, 90, 180, 270):
        raise ValueError(f"rotation_deg must be 0, 90, 180 or 270, not {rotation_deg}")
    turns = rotation_deg // 90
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
                video = container.add_stream("libx264", rate=rate)
                video.width, video.height = stored_w, stored_h
                video.pix_fmt = "yuv420p"
                if turns:
                    video.set_display_rotation(rotation_deg)
                video.codec_context.thread_count = int(threads or DEFAULT_X264_THREADS)
                video.codec_context.gop_size = max(1, round(rate))  # a keyframe a second, as phones do
                if pts is not None:
                    video.codec_context.time_base = Fraction(1, VIDEO_TIMESCALE_HZ)
                video.options = {"crf": str(crf), "preset": preset, **_x264_determinism_options()}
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


@functools.lru_cache(maxsize=1)
def _x264_determinism_options() -> dict[str, str]:
    """x264 options that make its output reproducible run to run on this machine.

    Measured (x264 core 165, FFmpeg 8, Xeon with AVX-512): with its AVX-512
    code x264 writes a different bitstream from one run to the next with the
    same input and one thread (small frames mostly, e.g. 7 different
    bitstreams in 8 runs at 64x48); capped at AVX2 it is reproducible. So on
    a CPU with AVX-512 the instruction set is capped at AVX2 (which such a
    CPU also has); elsewhere x264 picks as usual.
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
