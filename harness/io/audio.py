"""Soundtracks: reading them on the video clock (:func:`read_audio`) and feeding the AAC encoder.

A soundtrack is read as float samples with the time of its first sample on
the video clock (container start times, edit lists and AAC encoder priming
accounted for), from a video or from a WAV/FLAC/AIFF file; :class:`_AudioFeed`
encodes one as AAC, interleaved with the video :func:`harness.io.write_video`
writes.
"""

from __future__ import annotations

import math

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import av
import numpy as np

from harness.errors import HarnessError
from harness.io.probing import _check_complete, _open_input, _user_errors

#: Audio files read with soundfile rather than PyAV (their ``t0_s`` is 0).
SOUNDFILE_SUFFIXES = (".wav", ".flac", ".aif", ".aiff")

#: Sample rates of AAC (ISO/IEC 14496-3 sampling frequency index).
AAC_RATES_HZ = frozenset({96000, 88200, 64000, 48000, 44100, 32000, 24000, 22050, 16000, 12000, 11025, 8000, 7350})

_NO_SOUNDTRACK_HINT = ("use the original video with its soundtrack (a mute copy has none), "
                       "or the audio file recorded with it")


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
            # a timestamp is a whole number of its time base's ticks, rounded or truncated by the muxer: it says
            # where a frame starts to within a tick (48 samples at 48 kHz in Matroska's milliseconds), and no
            # closer gap or overlap is one
            tol = max(1, math.ceil(rate * float(frame.time_base)))
            if k > next_k + tol:  # a gap in the recording: keep later samples at their time
                chunks.append(np.zeros((k - next_k, samples.shape[1]), np.float32))
                next_k = k
            elif k < next_k - tol:  # overlap: drop what was already placed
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
