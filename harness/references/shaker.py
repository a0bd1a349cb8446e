"""C2: the shaker frequency from the function generator's sine in the soundtrack.

1. The channel with the most power is taken, and band-passed around the
   generator's frequency range (``[0.8 f_min - 1, 1.25 f_max + 1]`` of a spectrogram's peak track) with a
   zero-phase Butterworth filter: noise drops by the ratio of the bands
   (about 20 for a 30-Hz wide band at 48 kHz), soft-clipping harmonics go, and
   no phase is added.
2. Zero crossings (both directions), with hysteresis at a fraction of the
   local amplitude, at sub-sample precision by linear interpolation (the sine
   is straight at its crossings: its curvature is zero there).
3. Crossing ``k`` is at phase ``k / 2`` cycles; the phase law ``phi(t)`` is a
   least-squares cubic spline through these points with a knot every 1.5 frame
   periods (the generator's phase is smooth; the codec's noise is averaged).
4. The frequency of frame ``j`` is ``(phi(t_j + lag + T/2) - phi(t_j + lag - T/2)) / T``:
   the cycles counted over the frame period, read on the audio clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate, signal


class NoTone(ValueError):
    """The track holds no usable sine."""


@dataclass
class C2Result:
    """The shaker reference: frame times (video clock), mean frequency per frame, and the phase law."""

    t_s: np.ndarray
    f_hz: np.ndarray
    phase_law: object
    band_hz: tuple
    n_crossings: int
    channel: int
    audio_span_s: tuple


def _pick_channel(samples: np.ndarray) -> tuple[np.ndarray, int]:
    x = np.asarray(samples, dtype=float)
    if x.ndim == 1:
        return x, 0
    c = int(np.argmax(np.std(x, axis=0)))
    return x[:, c], c


def frequency_band(x: np.ndarray, rate_hz: float) -> tuple[float, float]:
    """Band holding the tone over the whole track, from a spectrogram peak track (s.t. 0.5 s segments)."""
    nper = int(min(len(x), 2 ** int(np.ceil(np.log2(rate_hz)))))  # ~1 s, 1 Hz bins
    f, _, S = signal.spectrogram(x - np.mean(x), fs=rate_hz, nperseg=nper, noverlap=nper // 2)
    S = S[f > 2.0]
    f = f[f > 2.0]
    if S.size == 0:
        raise NoTone("the track is too short")
    peaks = f[np.argmax(S, axis=0)]
    strong = S.max(axis=0) > 0.1 * np.median(S.max(axis=0))
    peaks = peaks[strong] if strong.any() else peaks
    lo, hi = float(np.min(peaks)), float(np.max(peaks))
    return max(1.0, 0.8 * lo - 1.0), min(0.45 * rate_hz, 1.25 * hi + 1.0)


def zero_crossings(y: np.ndarray, rate_hz: float, *, t0_s: float = 0.0, hysteresis: float = 0.2) -> np.ndarray:
    """Sub-sample zero-crossing times of a band-passed sine, one per half cycle.

    The hysteresis state is +1 above ``+h``, -1 below ``-h`` (``h`` a fraction of the RMS amplitude times
    sqrt 2); each change of state keeps the last zero crossing before it.
    """
    h = hysteresis * np.sqrt(2.0) * np.std(y)
    state = np.where(y > h, 1, np.where(y < -h, -1, 0))
    idx = np.flatnonzero(state)
    if idx.size < 2:
        return np.zeros(0)
    s = state[idx]
    change = idx[np.flatnonzero(s[1:] != s[:-1]) + 1]  # first sample of each new state
    zc = np.flatnonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))  # crossing between zc and zc + 1
    j = np.searchsorted(zc, change, side="right") - 1
    j = np.unique(j[j >= 0])
    c = zc[j]
    frac = y[c] / (y[c] - y[c + 1])
    return t0_s + (c + frac) / rate_hz


def phase_law(t_cross_s: np.ndarray, knot_s: float):
    """Least-squares cubic spline of the phase (cycles) through half-cycle crossings, a knot every ``knot_s``.

    ``knot_s = 0`` interpolates every crossing. A knot every 1.5 frame periods averages the codec's
    noise, which AAC shapes around the tone where no band-pass can remove it, while following the
    generator's frequency changes (measured in ``docs/references.md``).
    """
    ph = 0.5 * np.arange(t_cross_s.size)
    inner = np.arange(t_cross_s[0] + knot_s, t_cross_s[-1] - 0.5 * knot_s, knot_s) if knot_s > 0 else []
    if len(inner) < 2:
        return interpolate.CubicSpline(t_cross_s, ph, extrapolate=True)
    knots = np.concatenate(([t_cross_s[0]] * 4, inner, [t_cross_s[-1]] * 4))
    return interpolate.make_lsq_spline(t_cross_s, ph, knots, k=3)


def c2_reference(samples: np.ndarray, rate_hz: float, t_frames_s: np.ndarray, f_fr_hz: float, audio_lag_s: float,
                 *, t0_s: float = 0.0, phase_knot_frames: float = 1.5) -> C2Result:
    """The C2 reference: the generator's mean frequency over each usable frame.

    Raises
    ------
    NoTone
        If the track is silent or holds no sine.
    """
    x, channel = _pick_channel(samples)
    if len(x) < rate_hz * 0.5 or np.ptp(x) < 1e-5:
        raise NoTone("the track is silent or under half a second")
    band = frequency_band(x, rate_hz)
    sos = signal.butter(2, band, btype="bandpass", fs=rate_hz, output="sos")
    y = signal.sosfiltfilt(sos, x - np.mean(x))
    tz = zero_crossings(y, rate_hz, t0_s=t0_s)
    span = (t0_s, t0_s + (len(x) - 1) / rate_hz)
    if tz.size < 8:
        raise NoTone(f"only {tz.size} zero crossings")
    # a tone, not noise: half periods must be regular (noise through a band-pass gives ragged ones)
    hp = np.diff(tz)
    if np.median(np.abs(np.diff(hp))) > 0.2 * np.median(hp):
        raise NoTone("the zero crossings are irregular (noise, not a sine)")
    phase = phase_law(tz, knot_s=phase_knot_frames / f_fr_hz)
    tau = np.asarray(t_frames_s, dtype=float) + audio_lag_s
    # the band-pass settles within a few cycles of the ends: usable frames keep a margin of 4 slowest periods
    margin = 4.0 / band[0]
    keep = (tau >= max(span[0] + margin, tz[0])) & (tau <= min(span[1] - margin, tz[-1]))
    half = 0.5 / f_fr_hz
    f = (phase(tau[keep] + half) - phase(tau[keep] - half)) * f_fr_hz
    return C2Result(t_s=np.asarray(t_frames_s, float)[keep], f_hz=f, phase_law=phase, band_hz=band,
                    n_crossings=int(tz.size), channel=channel, audio_span_s=span)


def aliased_hz(f_hz: np.ndarray, f_fr_hz: float) -> np.ndarray:
    """The apparent frequency at the frame rate, in ``[0, f_fr / 2]``."""
    f = np.asarray(f_hz, dtype=float)
    return np.abs(f - f_fr_hz * np.round(f / f_fr_hz))
