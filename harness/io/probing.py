"""Probing a video: what a file states, read from its packets (and, for the rotation, its first frame).

:func:`probe` describes a video as a :class:`VideoInfo` (exact frame count
and rate, size as displayed and as stored, display rotation, codecs, audio
streams as :class:`AudioInfo`); :func:`frame_times_s` gives the frames' times
on the video clock. The opening of a media file for reading, with PyAV's and
the OS's errors turned into :class:`harness.errors.HarnessError`, and the
packet scan that counts frames and detects truncated files, live here and
serve the other modules of :mod:`harness.io`.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

import av
import av.error
import numpy as np

from harness.errors import HarnessError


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
