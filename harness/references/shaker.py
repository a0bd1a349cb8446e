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
   least-squares cubic spline through these points (the generator's phase is
   smooth; the codec's noise is averaged). Its knot spacing is chosen from the
   measured SNR (beyond the paper, :func:`knot_spacing_s`): every 1.5 frame
   periods on a clean track, wider on a noisy one, up to :data:`MAX_KNOT_FRAMES`.
4. The frequency of frame ``j`` is ``(phi(t_j + lag + T/2) - phi(t_j + lag - T/2)) / T``:
   the cycles counted over the frame period, read on the audio clock.

A track is refused (:class:`NoTone`) under its SNR floor (the SNR at which the
frame frequencies' noise, at the widest knot spacing, reaches
:data:`MAX_NOISE_HZ`), and unless it is a sine: half periods that
are ragged (noise) or that stop for more than two of their neighbours (the tone
drops out, or a still zebra-tape rotor), harmonics over
:data:`MAX_HARMONIC_RATIO` of the fundamental (:func:`harmonic_ratio`: a square
wave, such as a C1 video's TTL, has 41 %), too few crossings for the phase law,
or a frequency law that leaves the band-pass or goes backwards
(:func:`check_frequency_law`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate, signal

from harness.references import snr as _snr


class NoTone(ValueError):
    """The track holds no usable sine."""


#: A sine's harmonics 2 to 7, RMS over its fundamental, stay under this fraction. Measured (docs/references.md):
#: the phone-input sine 0.03 to 0.05, soft-clipped twice as hard 0.16; a C1 video's TTL 0.34 to 0.41 (a square wave's).
MAX_HARMONIC_RATIO = 0.25

#: A half period longer than this many times the median of its neighbours is a gap in the tone.
MAX_HALF_PERIOD_JUMP = 2.0

#: Frame-frequency noise (Hz RMS) of the phase spline per ``sigma / A * sqrt(2 / rate) * knot_s^-1.5``, with
#: ``sigma`` the white noise, ``A`` the sine's amplitude, ``knot_s`` the knot spacing (s): measured on
#: synthetic sweeps from 40 to 5 dB, knots every 3 to 7.4 frames (docs/benchmarks.md, "Noisy soundtracks").
NOISE_PER_KNOT = 0.29
#: Knot spacing (frame periods) of a clean track, and the widest: wider knots smooth the corners of a sweep
#: (measured bias 0.008 Hz RMS at 6 frames on a 2.4 Hz/s sweep, under 0.005 Hz on sweeps under 1.2 Hz/s).
MIN_KNOT_FRAMES = 1.5
MAX_KNOT_FRAMES = 8.0
#: The frame-frequency noise the knot spacing aims at, and the most a reference may carry at the widest
#: spacing (its floor: with the bias of a sweep under 1.2 Hz/s, up to 0.0066 Hz at 8 frames, the RMS error
#: stays under 0.01 Hz).
TARGET_NOISE_HZ = 0.005
MAX_NOISE_HZ = 0.0045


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


@dataclass(frozen=True)
class Tone:
    """The generator's sine found in a track: its phase law (cycles, audio clock) and what it rests on."""

    phase_law: object
    band_hz: tuple
    t_cross_s: np.ndarray
    channel: int
    audio_span_s: tuple
    f_fr_hz: float
    snr_db: float = float("nan")
    floor_snr_db: float = float("nan")
    knot_s: float = float("nan")

    def usable(self, t_frames_s: np.ndarray, audio_lag_s: float) -> np.ndarray:
        """Frames whose window lies between the first and last crossings, 4 slowest periods from the track's ends.

        The band-pass settles within a few cycles of the ends; past the crossings the phase would be extrapolated.
        """
        tau = np.asarray(t_frames_s, dtype=float) + audio_lag_s
        half, margin = 0.5 / self.f_fr_hz, 4.0 / self.band_hz[0]
        span, tz = self.audio_span_s, self.t_cross_s
        return (tau >= max(span[0] + margin, tz[0] + half)) & (tau <= min(span[1] - margin, tz[-1] - half))

    def frame_f_hz(self, t_frames_s: np.ndarray, audio_lag_s: float) -> np.ndarray:
        """``(phi(t + lag + T/2) - phi(t + lag - T/2)) / T`` for each frame, NaN where not :meth:`usable`."""
        t = np.asarray(t_frames_s, dtype=float)
        ok = self.usable(t, audio_lag_s)
        tau, half = t[ok] + audio_lag_s, 0.5 / self.f_fr_hz
        out = np.full(t.shape, np.nan)
        out[ok] = (self.phase_law(tau + half) - self.phase_law(tau - half)) * self.f_fr_hz
        return out

    def reference(self, t_frames_s: np.ndarray, audio_lag_s: float) -> C2Result:
        """The usable frames and their frequencies."""
        t = np.asarray(t_frames_s, dtype=float)
        ok = self.usable(t, audio_lag_s)
        return C2Result(t_s=t[ok], f_hz=self.frame_f_hz(t, audio_lag_s)[ok], phase_law=self.phase_law,
                        band_hz=self.band_hz, n_crossings=int(self.t_cross_s.size), channel=self.channel,
                        audio_span_s=self.audio_span_s)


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


def frequency_noise_hz(snr_db: float, rate_hz: float, knot_s: float) -> float:
    """Predicted RMS noise of the frame frequencies for white noise at ``snr_db`` and a knot every ``knot_s``.

    ``NOISE_PER_KNOT * sigma / A * sqrt(2 / rate) * knot_s^-1.5`` with ``sigma / A = 1 / sqrt(2 SNR)``: the
    noise density in the tone's band, over the crossings a knot interval averages (its derivative's
    variance falls as the cube of the interval).
    """
    ratio = 1.0 / np.sqrt(2.0 * 10.0 ** (snr_db / 10.0))
    return float(NOISE_PER_KNOT * ratio * np.sqrt(2.0 / rate_hz) * knot_s ** -1.5)


def knot_spacing_s(snr_db: float, rate_hz: float, f_fr_hz: float) -> float:
    """The phase spline's knot spacing: the narrowest (from ``MIN_KNOT_FRAMES``) whose predicted noise is
    ``TARGET_NOISE_HZ`` (:func:`frequency_noise_hz`), at most ``MAX_KNOT_FRAMES`` frame periods."""
    lo, hi = MIN_KNOT_FRAMES / f_fr_hz, MAX_KNOT_FRAMES / f_fr_hz
    if not np.isfinite(snr_db):
        return lo if snr_db > 0 else hi
    k = lo * (frequency_noise_hz(snr_db, rate_hz, lo) / TARGET_NOISE_HZ) ** (2.0 / 3.0)
    return float(np.clip(k, lo, hi))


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


def harmonic_ratio(x: np.ndarray, rate_hz: float, t_cross_s: np.ndarray, phase, *, t0_s: float = 0.0,
                   n_harmonics: int = 7, cycles_per_window: int = 8, max_windows: int = 64) -> float:
    """RMS of harmonics 2 to ``n_harmonics`` over the fundamental, demodulated along the phase law.

    Harmonic ``k`` of window ``w`` (``cycles_per_window`` whole cycles between two crossings) is
    ``z_kw = sum_n x[n] exp(-2 pi i k phi(t_n))``; whole cycles keep the fundamental out of the
    harmonics, and each harmonic's power is summed over ``max_windows`` windows spread evenly over
    the track (all of them if fewer). Noise enters each ``z`` over a bandwidth of about
    ``1 / window``: at 10 dB SNR the ratio reads 0.05 (a clean phone-input sine's 0.03 to 0.05).

    Parameters
    ----------
    x : ndarray, shape (n,)
        The track (not band-passed: the band-pass would remove the harmonics).
    rate_hz, t0_s : float
        Sample rate and time of sample 0.
    t_cross_s : ndarray
        Half-cycle zero crossings (:func:`zero_crossings`).
    phase : callable
        The phase law, cycles (:func:`phase_law`).

    Returns
    -------
    float
        ``sqrt(sum_{k >= 2} P_k / P_1)``: about 0.41 for a square wave, 0 for a pure sine.
    """
    bounds = t_cross_s[::2 * cycles_per_window]
    if bounds.size < 2:
        bounds = t_cross_s[[0, -1]]
    pick = np.unique(np.linspace(0, bounds.size - 2, min(max_windows, bounds.size - 1)).round().astype(int))
    first = np.ceil((bounds[pick] - t0_s) * rate_hz).astype(int)
    last = np.floor((bounds[pick + 1] - t0_s) * rate_hz).astype(int)
    n = np.maximum(last - first, 0)
    idx = np.repeat(first - np.cumsum(n) + n, n) + np.arange(n.sum())  # the samples of every picked window
    window = np.repeat(np.arange(pick.size), n)
    xi = x[idx] - np.mean(x)
    e1 = np.exp(-2j * np.pi * phase(t0_s + idx / rate_hz))
    ek = np.ones_like(e1)
    power = []
    for _ in range(n_harmonics):
        ek = ek * e1
        re, im = np.bincount(window, xi * ek.real), np.bincount(window, xi * ek.imag)
        power.append(float(np.sum(re * re + im * im)))
    return float(np.sqrt(sum(power[1:]) / power[0])) if power[0] > 0 else float("inf")


def check_frequency_law(phase, t_cross_s: np.ndarray, band_hz: tuple, f_fr_hz: float) -> None:
    """Refuse a phase law whose frame-window frequency is not finite, not positive, or outside the band-pass.

    The frequency over one frame period, ``(phi(tau + T/2) - phi(tau - T/2)) / T``, is read every half
    frame period between the first and last crossings, whatever the lag. A generator's sine stays
    inside the band by construction (:func:`frequency_band` keeps 20 % and 1 Hz on either side); a
    phase that goes backwards, or a frequency beyond the band (which the band-pass removed), is not
    the tone the band was set for.

    Raises
    ------
    NoTone
        With the range found and the band.
    """
    half = 0.5 / f_fr_hz
    tau = np.arange(t_cross_s[0] + half, t_cross_s[-1] - half, half)
    if tau.size == 0:
        raise NoTone(f"the tone lasts {t_cross_s[-1] - t_cross_s[0]:.3f} s, under one frame period")
    f = (phase(tau + half) - phase(tau - half)) * f_fr_hz
    if not np.all(np.isfinite(f)):
        raise NoTone("its phase law is undefined over part of the track (the tone drops out)")
    lo, hi = float(np.min(f)), float(np.max(f))
    if lo <= 0 or lo < band_hz[0] or hi > band_hz[1]:
        raise NoTone(f"its frame frequencies run from {lo:.2f} to {hi:.2f} Hz, outside the band-pass "
                     f"{band_hz[0]:.1f}-{band_hz[1]:.1f} Hz set from its spectrogram (a sine stays inside, above 0)")


def find_tone(samples: np.ndarray, rate_hz: float, f_fr_hz: float, *, t0_s: float = 0.0,
              phase_knot_frames: float | None = None) -> Tone:
    """The generator's sine in a track: its channel, band, zero crossings and phase law (steps 1 to 3).

    ``phase_knot_frames``: the phase spline's knot spacing in frame periods; by default from the measured
    SNR (:func:`knot_spacing_s`).

    Raises
    ------
    NoTone
        If the track is silent, under its SNR floor, or is not a sine (see the module's notes).
    """
    x, channel = _pick_channel(samples)
    if len(x) < rate_hz * 0.5 or np.ptp(x) < 1e-5:
        raise NoTone("the track is silent or under half a second")
    snr_db = _snr.snr_db(x, _snr.white_noise_std(x))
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
    # the noise falls as the amplitude over sigma: the floor is where the widest spacing's reaches MAX_NOISE_HZ
    floor_db = 20.0 * np.log10(frequency_noise_hz(0.0, rate_hz, MAX_KNOT_FRAMES / f_fr_hz) / MAX_NOISE_HZ)
    if not snr_db >= floor_db:
        raise NoTone(f"measured SNR {snr_db:.1f} dB (white noise over the full band), under the floor of "
                     f"{floor_db:.1f} dB at which its frame frequencies' noise reaches {MAX_NOISE_HZ} Hz")
    knot_s = knot_spacing_s(snr_db, rate_hz, f_fr_hz) if phase_knot_frames is None else phase_knot_frames / f_fr_hz
    try:
        phase = phase_law(tz, knot_s=knot_s)
    except ValueError:  # fewer crossings than knots
        raise NoTone(f"{tz.size} zero crossings over {tz[-1] - tz[0]:.1f} s are too few for a phase law with a "
                     f"knot every {knot_s * 1e3:.0f} ms (a tone under {0.5 / knot_s:.0f} Hz)") from None
    if np.all(np.isfinite(phase(tz))):  # else a gap, which _check_gaps names
        ratio = harmonic_ratio(x, rate_hz, tz, phase, t0_s=t0_s)
        if not ratio <= MAX_HARMONIC_RATIO:
            raise NoTone(f"its harmonics are {ratio:.0%} of the fundamental (a sine's stay under "
                         f"{MAX_HARMONIC_RATIO:.0%}, a square wave's reach 41%): a TTL or square wave, not a sine")
    _check_gaps(tz)
    check_frequency_law(phase, tz, band, f_fr_hz)
    return Tone(phase_law=phase, band_hz=band, t_cross_s=tz, channel=channel, audio_span_s=span, f_fr_hz=f_fr_hz,
                snr_db=float(snr_db), floor_snr_db=float(floor_db), knot_s=float(knot_s))


def c2_reference(samples: np.ndarray, rate_hz: float, t_frames_s: np.ndarray, f_fr_hz: float, audio_lag_s: float,
                 *, t0_s: float = 0.0, phase_knot_frames: float | None = None) -> C2Result:
    """The C2 reference: the generator's mean frequency over each usable frame (:func:`find_tone`, then step 4).

    Raises
    ------
    NoTone
        If the track is silent or is not a sine (see the module's notes).
    """
    tone = find_tone(samples, rate_hz, f_fr_hz, t0_s=t0_s, phase_knot_frames=phase_knot_frames)
    return tone.reference(t_frames_s, audio_lag_s)


def _check_gaps(t_cross_s: np.ndarray, neighbours: int = 15) -> None:
    """Refuse a half period longer than :data:`MAX_HALF_PERIOD_JUMP` times the median of its neighbours.

    Each crossing is half a cycle: a missing one (the tone dropping out, a still rotor between
    runs of a TTL) would put every later cycle count, and every frequency across it, wrong.
    """
    hp = np.diff(t_cross_s)
    if hp.size < 2 * neighbours + 1:
        local = np.full(hp.shape, np.median(hp))
    else:
        from scipy.ndimage import median_filter

        local = median_filter(hp, size=2 * neighbours + 1, mode="mirror")
    jump = hp / local
    i = int(np.argmax(jump))
    if jump[i] > MAX_HALF_PERIOD_JUMP:
        raise NoTone(f"no zero crossing for {hp[i] * 1e3:.2f} ms from {t_cross_s[i]:.3f} s ({jump[i]:.1f} times "
                     "the half periods around it): the tone drops out or stops")


def aliased_hz(f_hz: np.ndarray, f_fr_hz: float) -> np.ndarray:
    """The apparent frequency at the frame rate, in ``[0, f_fr / 2]``."""
    f = np.asarray(f_hz, dtype=float)
    return np.abs(f - f_fr_hz * np.round(f / f_fr_hz))
