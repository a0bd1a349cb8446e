"""What a phone's audio input does to a signal plugged into it.

The SURVISHNO organisers diverted the hands-free kit's analog input to record
the optical probe's TTL (C1) and the function generator (C2) as the video's
soundtrack (paper, Sec. 3.5 and 4.1). A phone input is AC-coupled (a
first-order high-pass of a few Hz to a few tens of Hz: a TTL square wave
droops between its edges), has a limited range (a 5 V TTL into a microphone
input clips softly), adds noise, and is then AAC-encoded (done by
:func:`harness.io.write_video`).
"""

from __future__ import annotations

import numpy as np

from harness import conventions


def ac_couple(x: np.ndarray, rate_hz: float, highpass_hz: float) -> np.ndarray:
    """First-order analog high-pass (a coupling capacitor), discretised by the bilinear transform.

    Parameters
    ----------
    x : ndarray
        Input signal.
    rate_hz : float
        Sample rate.
    highpass_hz : float
        Corner frequency (-3 dB); 0 leaves ``x`` as it is.

    Returns
    -------
    ndarray
        The coupled signal, starting from a settled state for the first sample's level.
    """
    if highpass_hz <= 0:
        return np.asarray(x, dtype=float).copy()
    from scipy import signal  # here: importing the synthesis (its presets, a sweep's knobs) need not pay for scipy

    b, a = signal.butter(1, highpass_hz, btype="highpass", fs=rate_hz)
    zi = signal.lfilter_zi(b, a) * 0.0
    y, _ = signal.lfilter(b, a, np.asarray(x, dtype=float) - x[0], zi=zi)
    return y


def soft_clip(x: np.ndarray, limit: float) -> np.ndarray:
    """Soft saturation ``limit * tanh(x / limit)`` of an input stage; ``limit <= 0`` disables it."""
    return np.asarray(x, dtype=float) if limit <= 0 else limit * np.tanh(np.asarray(x, dtype=float) / limit)


def add_noise(x: np.ndarray, snr_db: float, rng: np.random.Generator) -> np.ndarray:
    """Add white Gaussian noise at ``snr_db`` relative to the signal's mean power (``inf`` for none)."""
    if not np.isfinite(snr_db):
        return np.asarray(x, dtype=float)
    power = np.mean(np.square(x - np.mean(x)))
    sigma = np.sqrt(power / 10.0 ** (snr_db / 10.0))
    return x + sigma * rng.standard_normal(np.shape(x))


def phone_input(x: np.ndarray, rate_hz: float, *, rng: np.random.Generator, highpass_hz: float = 20.0,
                gain: float = 0.6, clip: float = 0.9, snr_db: float = 40.0, polarity: int = 1) -> np.ndarray:
    """A signal as a phone's analog input records it: gain, polarity, AC coupling, soft clipping, noise.

    Parameters
    ----------
    x : ndarray
        Signal at the input (e.g. a 0/1 TTL level or a unit sine).
    rate_hz : float
        Sample rate of ``x``.
    rng : numpy.random.Generator
        Noise source.
    highpass_hz : float
        AC-coupling corner frequency.
    gain : float
        Scale to full scale (1.0).
    clip : float
        Soft-clipping level (full scale); 0 disables.
    snr_db : float
        Signal-to-noise ratio of the added noise.
    polarity : {1, -1}
        -1 for an inverting input stage.

    Returns
    -------
    ndarray of float32
        Samples in full scale (+-1).
    """
    y = ac_couple(polarity * gain * np.asarray(x, dtype=float), rate_hz, highpass_hz)
    y = soft_clip(y, clip)
    y = add_noise(y, snr_db, rng)
    return np.clip(y, -1.0, 1.0).astype(np.float32)


#: Timescale the frame times are rounded to: that of the timestamps the video stores
#: (``harness.io.VIDEO_TIMESCALE_HZ``, MPEG's 90 kHz).
TIMESTAMP_HZ = 90000


def frame_times_s(n_frames: int, f_fr_hz: float, jitter_rms_s: float, seed: int) -> np.ndarray:
    """Frame times of a phone whose frames do not come exactly every ``1 / f_fr_hz``.

    A phone stamps each frame with its sensor's start-of-exposure clock, and the
    frame interval wanders by a fraction of a millisecond around its nominal
    value. Here ``t_j = j / f_fr + e_j`` with ``e_j`` Gaussian of RMS
    ``jitter_rms_s``, clipped at a quarter of a frame period, ``e_0 = 0``, and
    every time rounded to a video timestamp (1/90 000 s) so that the decoded
    file gives them back exactly.

    Parameters
    ----------
    n_frames : int
    f_fr_hz : float
        Nominal frame rate.
    jitter_rms_s : float
        RMS of ``e_j``, s; 0 gives ``j / f_fr`` exactly.
    seed : int
        The contest's seed (the draw is its own stream of it).

    Returns
    -------
    ndarray, shape (n_frames,)
        Increasing times in s, the first 0.
    """
    t = conventions.frame_times_s(n_frames, f_fr_hz)
    if jitter_rms_s <= 0 or n_frames < 2:
        return t
    rng = np.random.default_rng([int(seed), 0xF4A3E])
    limit = 0.25 / float(f_fr_hz)
    e = np.clip(rng.normal(0.0, jitter_rms_s, n_frames), -limit, limit)
    e[0] = 0.0
    return np.rint((t + e) * TIMESTAMP_HZ) / TIMESTAMP_HZ

