"""Video and audio input/output of the harness: probe, decode, mute copies and synthetic videos.

Everything that touches a media file goes through this package, so that the
rest of the harness sees plain numpy arrays on one clock. One module per
concern; every public name is re-exported here (``from harness.io import X``):

- :mod:`harness.io.probing`: :func:`probe` describes a video (frame count,
  exact frame rate, size, codecs, audio streams) as a :class:`VideoInfo`;
  :func:`frame_times_s` gives its frames' times on the **video clock**
  (first frame at 0 s, ``docs/conventions.md``);
- :mod:`harness.io.frames`: :func:`iter_frames` gives the frames and their
  times, one decoded frame at a time, never the whole video in memory,
  upright as a player shows them (the file's display rotation applied: a
  phone filming upright stores its sensor's landscape frames and a
  rotation);
- :mod:`harness.io.audio`: :func:`read_audio` reads a soundtrack as float
  samples with ``t0_s``, the time of its first sample on the same video
  clock (container start times, edit lists and AAC encoder priming are
  accounted for);
- :mod:`harness.io.encode`: :func:`write_mute_copy` removes the soundtrack
  by copying the video packets bit for bit (what a contest hands to
  candidates); :func:`write_video` encodes H.264 or HEVC (+ AAC) videos the way a
  phone records them (constant quality, or a constant bit-rate cap scaled to the
  frame by :func:`bitrate_at_size`), for synthetic contests and tests;
- :mod:`harness.io.prefetch`: :func:`read_ahead` decodes ahead of the
  caller in a background thread, into a queue bounded in items and bytes;
- :mod:`harness.io.threads`: the process' thread budget
  (``$HARNESS_THREADS``), which sizes the encoder's, the decoder's and the
  solvers' thread pools.

Media are read and written with PyAV (FFmpeg); WAV and FLAC audio files with
soundfile. Every user error (missing file, not a video, truncated or corrupt
file, missing stream) is raised as :class:`harness.errors.HarnessError`
naming the file; PyAV's own exceptions never leave this package.

Reproducibility
---------------
H.264 *decoding* is bit exact (the standard requires it): a file always
decodes to the same frames. FFmpeg's AAC decoder computes in floating point:
the same samples run after run on one machine (last-bit differences between
CPUs are possible). How *encoding* is made reproducible is said in
:mod:`harness.io.encode`.
"""

from harness.io.audio import AAC_RATES_HZ, SOUNDFILE_SUFFIXES, AudioTrack, read_audio
from harness.io.encode import (DEFAULT_X264_THREADS, VIDEO_CODECS, VIDEO_TIMESCALE_HZ, X264_PRESETS, bitrate_at_size,
                               write_mute_copy, write_video)
from harness.io.frames import iter_frames
from harness.io.probing import AudioInfo, VideoInfo, frame_times_s, probe
from harness.io.prefetch import read_ahead

__all__ = ["AAC_RATES_HZ", "DEFAULT_X264_THREADS", "SOUNDFILE_SUFFIXES", "VIDEO_CODECS", "VIDEO_TIMESCALE_HZ",
           "X264_PRESETS",
           "AudioInfo", "AudioTrack", "VideoInfo", "frame_times_s", "iter_frames", "probe", "read_audio",
           "read_ahead", "bitrate_at_size", "write_mute_copy", "write_video"]
