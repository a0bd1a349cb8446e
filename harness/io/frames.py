"""Decoding a video's frames: :func:`iter_frames`, upright or as stored, cropped, from any frame on.

Frames are streamed one at a time with their times on the video clock; the
file's display rotation is applied (a phone filming upright stores its
sensor's landscape frames and a rotation), a crop is taken before anything
is copied, and a start frame is reached by a verified seek to a keyframe.
"""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Iterator

import cv2
import numpy as np

from harness.errors import HarnessError
from harness.io.probing import _open_video, _quarter_turns, _scan, _Scan, frame_times_s
from harness.io.threads import decoder_threads

#: Pixel formats whose first plane is 8-bit luma: the gray path slices it directly.
_LUMA_PLANE_FORMATS = frozenset({
    "yuv420p", "yuvj420p", "yuv422p", "yuvj422p", "yuv444p", "yuvj444p", "yuv440p", "yuvj440p",
    "yuv411p", "yuv410p", "yuva420p", "nv12", "nv21", "nv16", "gray",
})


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
    the decoder's frame and slice threads (as many as the process' thread
    budget, :func:`harness.io.threads.decoder_threads`).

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
        vs.thread_type = "AUTO"  # frame and slice threads, as many as the thread budget allows
        vs.codec_context.thread_count = decoder_threads()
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
