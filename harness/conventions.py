"""The physical conventions of the harness, named once (prose in ``docs/conventions.md``).

Time
    All times are in seconds on the **video clock**. Frame ``j`` (0-based) of a
    video at ``f_fr_hz`` frames per second has the frame time
    ``t_j = j / f_fr_hz``: the exposure time of the *first scanned column* of
    that frame (for a real video, ``t_j`` is the frame's presentation time
    minus the first frame's).

Rolling shutter
    Columns are exposed one after the other. Column index ``i`` counts columns
    *in the scan direction* (0 = first exposed) and is exposed at
    ``t_ij = j / f_fr_hz + i / f_sh_hz`` (paper, Sec. 4.2). The scan direction
    is ``"rtl"`` (right to left in the image, the SURVISHNO phone: image column
    ``x = N_C - 1 - i``) or ``"ltr"`` (``x = i``).

Rotation
    Angles ``theta_rev`` are in revolutions, positive **counter-clockwise as
    seen in the image** (the trigonometric direction with the image's y axis
    pointing up). A speed ``omega_hz`` (rev/s) is signed with that convention;
    the SURVISHNO fan turns at negative speed. Reference and scored IAS
    (``ias_hz``) are unsigned: the zebra tape has no sign.

Audio lag
    ``audio_lag_s > 0`` means the soundtrack lags the video: what happens at
    video time ``t`` is heard at audio time ``t + audio_lag_s``. The reference
    at video time ``t`` is therefore read from audio time ``t + audio_lag_s``
    (SURVISHNO 2019: +0.127 s).

Reference IAS
    The IAS of frame ``j`` is the mean speed over the frame period centred on
    ``t_j``: ``(theta(t_j + T/2) - theta(t_j - T/2)) / T`` with ``T = 1/f_fr_hz``.
"""

from __future__ import annotations

import numpy as np

SCAN_DIRECTIONS = ("rtl", "ltr")

#: How a video file may store its frames (``harness synth --storage``): ``upright``, the frames as
#: shown (the paper's 1080x1920 video); ``sensor``, as a phone filming upright writes them: its
#: sensor's landscape frames, whose rows are read top to bottom, and a display rotation.
STORAGES = ("upright", "sensor")


def sensor_rotation_deg(direction: str) -> int:
    """The display rotation of a phone's file whose upright image is scanned in ``direction``.

    The sensor reads its rows top to bottom. Stored with a display rotation of
    270 degrees counter-clockwise (a quarter turn clockwise), row 0 lands on the
    upright image's right-hand column: the columns are read right to left
    (``rtl``, the SURVISHNO phone); with 90 degrees, left to right (``ltr``).
    ``harness.io`` applies the rotation when it reads frames.
    """
    if direction not in SCAN_DIRECTIONS:
        raise ValueError(f"direction must be one of {SCAN_DIRECTIONS}, not {direction!r}")
    return 270 if direction == "rtl" else 90


def check_stored_rotation(rotation_deg: int, direction: str) -> None:
    """Raise ValueError unless ``rotation_deg`` is 0 (upright file) or the sensor's, :func:`sensor_rotation_deg`."""
    if rotation_deg not in (0, sensor_rotation_deg(direction)):
        raise ValueError(f"a {direction} scan is stored upright (0) or by the sensor "
                         f"({sensor_rotation_deg(direction)} deg), not with {rotation_deg} deg")

#: The SURVISHNO 2019 audio lag (paper, Sec. 3.5).
SURVISHNO_AUDIO_LAG_S = 0.127

#: The SURVISHNO phone's readout fraction ``f_fr N_C / f_sh``: its scan of the ``N_C`` columns lasts
#: 0.923 of a frame period (paper Sec. 3.4: ``f_sh = f_fr N_C / 0.923``, about 35 100 Hz for 1080 columns).
SURVISHNO_READOUT_FRACTION = 0.923


def frame_times_s(n_frames: int, f_fr_hz: float) -> np.ndarray:
    """Frame times ``t_j = j / f_fr_hz`` for ``j = 0 .. n_frames - 1``, in s."""
    return np.arange(n_frames, dtype=float) / float(f_fr_hz)


def scan_index_of(x, n_columns: int, direction: str) -> np.ndarray:
    """Scan index ``i`` of image column(s) ``x``, which may be fractional (sub-pixel).

    ``i = x`` for a left-to-right scan, ``i = n_columns - 1 - x`` for right to
    left. The map is its own inverse: the column of scan index ``i`` is
    ``scan_index_of(i, n_columns, direction)``.

    Parameters
    ----------
    x : int, float or array_like
        Image column(s), 0 at the left edge of the upright frame.
    n_columns : int
        Number of image columns ``N_C``.
    direction : {"rtl", "ltr"}
        Scan direction in the image.

    Returns
    -------
    ndarray
        ``i(x)``, 0 for the first exposed column; the dtype of ``x``.
    """
    if direction not in SCAN_DIRECTIONS:
        raise ValueError(f"scan direction must be one of {SCAN_DIRECTIONS}, not {direction!r}")
    x = np.asarray(x)
    return x if direction == "ltr" else (n_columns - 1) - x


def scan_index(n_columns: int, direction: str) -> np.ndarray:
    """Scan index ``i`` of each image column ``x = 0 .. n_columns - 1``.

    Parameters
    ----------
    n_columns : int
        Number of image columns ``N_C``.
    direction : {"rtl", "ltr"}
        Scan direction in the image.

    Returns
    -------
    ndarray of int, shape (n_columns,)
        ``i[x]``: 0 for the first exposed column (:func:`scan_index_of` of every column).
    """
    return scan_index_of(np.arange(n_columns), n_columns, direction)


def column_times_s(frame_index: int | np.ndarray, n_columns: int, f_fr_hz: float, f_sh_hz: float,
                   direction: str) -> np.ndarray:
    """Exposure time of each image column of frame(s) ``j``: ``t_ij = j/f_fr + i/f_sh``.

    Parameters
    ----------
    frame_index : int or array of int
        Frame index ``j`` (0-based); an array gives one row per frame.
    n_columns : int
        Number of image columns.
    f_fr_hz, f_sh_hz : float
        Frame rate and rolling-shutter column rate, in Hz.
    direction : {"rtl", "ltr"}
        Scan direction.

    Returns
    -------
    ndarray, shape (n_columns,) or (len(frame_index), n_columns)
        Times in s, indexed by image column ``x``.
    """
    i = scan_index(n_columns, direction)
    j = np.asarray(frame_index, dtype=float)
    return j[..., None] / f_fr_hz + i / f_sh_hz if j.ndim else j / f_fr_hz + i / f_sh_hz


def mean_speed_over_frames_hz(theta_rev, t_s: np.ndarray, f_fr_hz: float) -> np.ndarray:
    """Mean speed over the frame period centred on each ``t_s``: ``(theta(t+T/2) - theta(t-T/2)) / T``.

    Parameters
    ----------
    theta_rev : callable
        Angle law ``theta_rev(t_s) -> rev``, vectorised.
    t_s : ndarray
        Frame times in s.
    f_fr_hz : float
        Frame rate; ``T = 1 / f_fr_hz``.

    Returns
    -------
    ndarray
        Signed mean speed in rev/s.
    """
    half = 0.5 / f_fr_hz
    return (theta_rev(t_s + half) - theta_rev(t_s - half)) * f_fr_hz
