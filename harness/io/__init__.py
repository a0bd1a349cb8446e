"""Video and audio input/output of the harness (being split by concern; all of it is in :mod:`harness.io.probe`)."""

from harness.io.probe import (AAC_RATES_HZ, DEFAULT_X264_THREADS, SOUNDFILE_SUFFIXES, VIDEO_TIMESCALE_HZ,
                              X264_PRESETS, AudioInfo, AudioTrack, VideoInfo, frame_times_s, iter_frames, probe,
                              read_audio, write_mute_copy, write_video)
from harness.io.probe import (_LUMA_PLANE_FORMATS, _NO_SOUNDTRACK_HINT, _ROTATE, _AudioFeed, _Scan,  # noqa: F401
                              _audio_infos, _audio_planes, _check_complete, _check_first_frame, _crop_box,
                              _decode_audio, _decoded_audio, _display_rotation_deg, _exact_fps, _first_video_time_s,
                              _frame_rate, _frame_samples, _frames_from, _gray_image, _iter_frames, _open_input,
                              _open_video, _quarter_turns, _read_audio_file, _read_packets, _replacing, _rgb_image,
                              _scan, _seek_target, _stated_frames, _stored_box, _times_s, _upright, _user_errors,
                              _video_stream, _write_errors, _x264_determinism_options)

__all__ = ["AAC_RATES_HZ", "DEFAULT_X264_THREADS", "SOUNDFILE_SUFFIXES", "VIDEO_TIMESCALE_HZ", "X264_PRESETS",
           "AudioInfo", "AudioTrack", "VideoInfo", "frame_times_s", "iter_frames", "probe", "read_audio",
           "write_mute_copy", "write_video"]
