"""TTL edge detection in a phone soundtrack: step detector, hysteresis, sub-sample timing.

A phone records the optical probe's TTL through an AC-coupled input (the levels
droop between edges), band-limits it (the AAC codec rings around each edge),
adds noise and may invert it. A bare sign test fails on all of these: when
the rotor is slow the droop brings both levels back to zero. The edges are
found instead as *steps*:

1. a step detector ``d[n] = mean(x[n+1 .. n+L]) - mean(x[n-L .. n-1])``,
   insensitive to the slow droop. ``L`` is set from the data: a first pass
   with ``L`` = 0.15 ms finds the edges, and the second uses 0.45 of the
   stripe at the highest speed the track shows (the median edge interval over
   31 edges, at its smallest), so that the two boxes never reach the next
   edge, however short the marks and fast the tape. The detector is a
   box low-pass matched to the tape's edge rate: its noise is
   ``sigma sqrt(2 / L)`` for white noise ``sigma``;
2. hysteresis on ``d``: a rising (falling) edge is a region where ``d`` exceeds
   ``+h`` (``-h``), ``h`` half the typical step height; consecutive regions of
   one sign are merged (a TTL's edges alternate), so noise or ringing never
   makes a double edge;
3. sub-sample time by area: around the step, the fraction of a window that
   lies after the edge is ``sum((x - lo) / (hi - lo))`` with the local levels
   ``lo``, ``hi`` measured on either side. The estimate is exact for a
   box-filtered step and unbiased for any symmetric band-limiting (AAC).

Whether the track holds a TTL (beyond the paper, which assumes a clean one)
    The typical step over the detector's noise, ``k = step / (sigma sqrt(2 / L))``,
    with ``sigma`` the white noise measured away from the edges
    (:mod:`harness.references.snr`), must exceed ``k_min = 2 z(1 - 1 / n)``, ``z``
    the normal quantile and ``n`` the edges a second at the top speed (twice the
    mark rate): then fewer than one edge a second is expected to fall under the
    threshold ``h = step / 2``, a rare dropout the tape's pattern bridges. Both
    ``k`` and ``k_min`` come from the track, so the gate holds for short marks
    and fast tapes, where the detector's output is mostly steps and no robust
    spread of it measures the noise. With ``P ~ step^2 / 4`` (a square wave),
    ``k^2 = 2 L SNR``: the refusal states the measured SNR and the floor
    ``SNR_dB + 20 log10(k_min / k)`` for this tape's edge rate. Given the frame
    period, the floor is also the SNR under which the edges' timing noise alone
    would take the frame IAS's E over 1e-5 (:func:`timing_floor_db`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special

from harness.references import snr as _snr

#: Half-length of the first pass's step detector (s); the second pass sets it from the edge rate.
FIRST_WINDOW_S = 1.5e-4
#: The second pass's half-length, as a fraction of the stripe at the highest speed.
WINDOW_OF_STRIPE = 0.45
#: Longest half-length (s): beyond it the AC coupling's droop enters the step.
MAX_WINDOW_S = 1e-3
#: A spectrogram line this many times its segment's median power is the TTL's fundamental.
LINE_OVER_NOISE = 30.0
#: E of the frame IAS per ``(sigma / step)^2 / (T rate)^2`` (``T`` the frame period) from the edges' timing
#: noise: measured 13 to 89 on synthetic tracks from 0 to 6 dB (30 and 60 fps), the largest taken.
TIMING_E_PER_NOISE = 90.0
#: The E the timing noise may reach at the floor (the bound the references are held to).
MAX_E = 1e-5
#: The lowest floor, dB: under it, on long tracks, edges are lost or invented faster than the tape's pattern
#: bridges them, whatever the frame rate (the timing floor, lower at 30 fps, does not see that;
#: docs/benchmarks.md, "References on noisy soundtracks").
MIN_FLOOR_DB = 2.0
#: Samples either side of an edge left out of the noise measurement (the step and the codec's ringing).
NOISE_GUARD_SAMPLES = 4
#: A step is confirmed only where its level change stands this many of its own noise's standard deviations
#: clear (``sigma sqrt(1 / before + 1 / after)`` over the boxes measured): inside the track, where the boxes
#: hold at least ``L`` samples, any step the track's floor lets through does; within a few samples of its ends,
#: where a box shrinks to what is there, a lone noisy sample does not (at 6 dB one sample in 40 stands half a
#: step off toward the other level; at a track's last sample one was taken for an edge after the rotor stopped).
CONFIRM_Z = 4.0
#: A TTL's steps span most of its swing (its 1st to 99th percentile: a few times a step at most, with the AC
#: coupling's droop and the noise down to the floor); steps this small a share of the swing are the wiggles of
#: another signal (AAC's rendering of a constant level wanders by a tenth of it in slow waves).
MIN_STEP_OF_SWING = 0.25


@dataclass(frozen=True)
class EdgeTrain:
    """Edges found in a TTL recording.

    Attributes
    ----------
    t_s : ndarray
        Edge times (s, on the time axis of the samples), increasing.
    rising : ndarray of bool
        True for a rising edge of the recorded signal (the probe's polarity is unknown).
    step : float
        Typical step height (full scale).
    noise : float
        Noise of the step detector, ``sigma sqrt(2 / L)`` (full scale).
    channel : int
        The channel used.
    snr_db : float
        Measured SNR of the track (:mod:`harness.references.snr`).
    floor_snr_db : float
        The SNR under which the track would be refused, for its edge rate.
    window_samples : int
        Half-length ``L`` of the step detector.
    """

    t_s: np.ndarray
    rising: np.ndarray
    step: float
    noise: float
    channel: int
    snr_db: float = float("nan")
    floor_snr_db: float = float("nan")
    window_samples: int = 0


class NoEdges(ValueError):
    """The signal holds no TTL edges (silent, or noise only)."""


def pick_channel(samples: np.ndarray) -> tuple[np.ndarray, int]:
    """The channel of ``samples`` (n,) or (n, channels) with the strongest steps."""
    x = np.asarray(samples, dtype=float)
    if x.ndim == 1:
        return x, 0
    energy = [np.percentile(np.abs(np.diff(x[:, c])), 99.9) if len(x) > 1 else 0.0 for c in range(x.shape[1])]
    c = int(np.argmax(energy))
    return x[:, c], c


def _box_mean(x: np.ndarray, cs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Mean of ``x[lo:hi]`` for index arrays (clipped), from the cumulative sum ``cs`` (len(x) + 1)."""
    lo = np.clip(lo, 0, len(x) - 1)
    hi = np.clip(hi, lo + 1, len(x))
    return (cs[hi] - cs[lo]) / (hi - lo)


def step_detector(cs: np.ndarray, L: int) -> np.ndarray:
    """``d[n] = mean(x[n+1 .. n+L]) - mean(x[n-L .. n-1])`` from the cumulative sum ``cs``.

    Within ``L`` of the track's ends the boxes shrink to what is there (an edge near the end is kept);
    ``d`` is 0 at the first and last samples.
    """
    n = cs.size - 1
    d = np.zeros(n)
    i = np.arange(1, n - 1)
    a, b = np.minimum(i + L, n - 1), np.maximum(i - L, 0)
    d[1:n - 1] = (cs[a + 1] - cs[i + 1]) / (a - i) - (cs[i] - cs[b]) / (i - b)
    return d


def step_peaks(d: np.ndarray, h: float | None = None) -> np.ndarray:
    """Sample of each step: hysteresis at ``h`` (by default half the 99.9th percentile of ``|d|``), regions of
    one sign merged."""
    h = 0.5 * np.percentile(np.abs(d), 99.9) if h is None else h
    sign = np.where(d > h, 1, np.where(d < -h, -1, 0))
    nz = np.flatnonzero(sign)
    if nz.size == 0:
        return nz
    # regions: runs of consecutive nonzero samples with one sign
    brk = np.flatnonzero((np.diff(nz) > 1) | (np.diff(sign[nz]) != 0)) + 1
    starts = np.concatenate(([0], brk))
    region_sign = sign[nz[starts]]
    # merge consecutive regions of one sign (TTL edges alternate): groups of equal sign
    group = np.concatenate(([0], np.cumsum(region_sign[1:] != region_sign[:-1])))
    absd = np.abs(d[nz])
    # peak of |d| per group: sort by (group, -|d|) and take the first of each group
    region_of_sample = np.repeat(np.arange(starts.size), np.diff(np.concatenate((starts, [nz.size]))))
    g = group[region_of_sample]
    order = np.lexsort((-absd, g))
    first = order[np.concatenate(([True], g[order][1:] != g[order][:-1]))]
    return nz[first]


def mark_rate_hz(x: np.ndarray, rate_hz: float, *, segment_s: float = 0.05, min_hz: float = 50.0) -> float:
    """The highest mark rate (TTL cycles per second) the track shows: the top of its spectrogram's peak track.

    In each segment (``segment_s``, half overlapping) the strongest line above ``min_hz`` (under it: the
    AC coupling's droop) is the TTL's fundamental, one cycle per mark; it counts where it stands
    :data:`LINE_OVER_NOISE` times above the segment's median (noise only, it does not). Noise does not move
    the line, as it moves edges found at a threshold. Without any line: ``FIRST_WINDOW_S`` sets the window.
    """
    from scipy import signal

    nper = int(min(len(x), 2 ** int(np.round(np.log2(segment_s * rate_hz)))))
    f, _, S = signal.spectrogram(x - np.mean(x), fs=rate_hz, nperseg=nper, noverlap=nper // 2)
    S, f = S[f >= min_hz], f[f >= min_hz]
    if S.size == 0:
        return 0.5 * WINDOW_OF_STRIPE / FIRST_WINDOW_S
    line = S.max(axis=0) > LINE_OVER_NOISE * np.median(S, axis=0)
    if not line.any():
        return 0.5 * WINDOW_OF_STRIPE / FIRST_WINDOW_S
    return float(np.max(f[np.argmax(S[:, line], axis=0)]))


def min_step_to_noise(n_edges: float) -> float:
    """``2 z(1 - 1 / n)``: the step over the detector's noise under which one of ``n`` edges is expected lost."""
    return float(2.0 * special.ndtri(1.0 - 1.0 / max(n_edges, 2.0)))


def _near(peaks: np.ndarray, n: int, guard: int) -> np.ndarray:
    """True for samples within ``guard`` of a peak."""
    mark = np.zeros(n + 1, int)
    np.add.at(mark, np.clip(peaks - guard, 0, n), 1)
    np.add.at(mark, np.clip(peaks + guard + 1, 0, n), -1)
    return np.cumsum(mark)[:n] > 0


def confirm_steps(x: np.ndarray, cs: np.ndarray, peak: np.ndarray, step: float, L: int, longest: int,
                  noise_std: float = 0.0) -> np.ndarray:
    """The peaks that are steps between two levels, not a noise excursion of the detector.

    The level on either side is measured over the longest box the neighbouring peaks allow (up to ``longest``
    samples, at least ``L``, fewer only where the track ends): on a still rotor's track, where the hysteresis
    alone lets the odd noise excursion through, that box is long and its noise small, and a step must show
    half the typical height there too, and :data:`CONFIRM_Z` times the noise of the two boxes' means
    (``noise_std``, the track's white noise). Of consecutive peaks left with one sign (a TTL's edges
    alternate) the strongest is kept.
    """
    n = len(x)
    gap_prev = np.diff(np.concatenate(([peak[0]], peak)))
    gap_next = np.diff(np.concatenate((peak, [n - 1])))
    gap_prev[0] = peak[0]
    W = np.clip(np.minimum(gap_prev, gap_next) - NOISE_GUARD_SAMPLES, L, longest)
    level = _box_mean(x, cs, peak + 1, peak + 1 + W) - _box_mean(x, cs, peak - W, peak)
    after = np.clip(np.minimum(peak + 1 + W, n) - np.minimum(peak + 1, n - 1), 1, None)
    before = np.clip(peak - np.maximum(peak - W, 0), 1, None)
    level_noise = noise_std * np.sqrt(1.0 / after + 1.0 / before)
    keep = np.flatnonzero((np.abs(level) >= 0.5 * step) & (np.abs(level) >= CONFIRM_Z * level_noise))
    if keep.size == 0:
        return keep
    sign = level[keep] > 0
    group = np.concatenate(([0], np.cumsum(sign[1:] != sign[:-1])))
    order = np.lexsort((-np.abs(level[keep]), group))
    first = order[np.concatenate(([True], group[order][1:] != group[order][:-1]))]
    return peak[keep[np.sort(first)]]


def _subsample(x: np.ndarray, cs: np.ndarray, peak: np.ndarray, L: int) -> np.ndarray:
    """Sub-sample edge positions (samples) by area, in a window of at most ``L`` bounded by the neighbouring edges."""
    n = len(x)
    gap_prev = np.diff(np.concatenate(([peak[0] - 4 * L], peak)))
    gap_next = np.diff(np.concatenate((peak, [peak[-1] + 4 * L])))
    W = np.clip(np.minimum(gap_prev, gap_next) // 4, 2, L)
    lv = np.clip(np.minimum(gap_prev, gap_next) // 4, 2, 2 * L)
    lo_level = _box_mean(x, cs, peak - W - lv, peak - W)
    hi_level = _box_mean(x, cs, peak + W + 1, peak + W + 1 + lv)
    # area of (x - lo) over samples peak - W .. peak + W
    area = (cs[np.clip(peak + W + 1, 0, n)] - cs[np.clip(peak - W, 0, n)]) - (2 * W + 1) * lo_level
    frac_after = area / (hi_level - lo_level)  # number of samples after the edge in the window
    edge_idx = peak + W + 0.5 - frac_after
    # the edge lies within the window; a wild value (e.g. clipped neighbourhood) falls back on the peak
    bad = ~np.isfinite(edge_idx) | (np.abs(edge_idx - peak) > W)
    return np.where(bad, peak, edge_idx)


def _steps(cs: np.ndarray, L: int) -> tuple[np.ndarray, np.ndarray]:
    """The step detector and its peaks, the hysteresis at half the typical step a first threshold finds."""
    d = step_detector(cs, L)
    peak = step_peaks(d)
    if peak.size:
        peak = step_peaks(d, 0.5 * float(np.median(np.abs(d[peak]))))
    return d, peak


def timing_floor_db(rate_hz: float, frame_period_s: float) -> float:
    """The SNR under which the edges' timing noise makes the frame IAS's E exceed :data:`MAX_E`.

    ``E ~ TIMING_E_PER_NOISE (sigma / step)^2 / (T rate)^2`` and ``(sigma / step)^2 = 1 / (4 SNR)`` for a
    square wave: a frame spans fewer samples at 60 fps than at 30, and its IAS feels an edge's jitter more.
    """
    return float(10.0 * np.log10(TIMING_E_PER_NOISE / (4.0 * MAX_E * (frame_period_s * rate_hz) ** 2)))


def detect_edges(samples: np.ndarray, rate_hz: float, *, t0_s: float = 0.0, step_window_s: float | None = None,
                 min_snr: float | None = None, frame_period_s: float | None = None) -> EdgeTrain:
    """Find the edges of a recorded TTL signal with sub-sample precision.

    Parameters
    ----------
    samples : ndarray, shape (n,) or (n, channels)
        The recording (full scale); of a stereo track the channel with the strongest steps is used.
    rate_hz : float
        Sample rate.
    t0_s : float
        Time of sample 0.
    step_window_s : float, optional
        Half-length ``L`` of the step detector; by default from the edge rate (module notes).
    min_snr : float, optional
        Typical step height over the detector's noise needed to call the signal a TTL; by default
        ``2 z(1 - 1 / n)`` (:func:`min_step_to_noise`).
    frame_period_s : float, optional
        The video's frame period: the floor is then also :func:`timing_floor_db`.

    Returns
    -------
    EdgeTrain

    Raises
    ------
    NoEdges
        If the signal is silent or holds no clear steps (the message gives the measured SNR and the floor).
    """
    x, channel = pick_channel(samples)
    n = len(x)
    if not np.isfinite(x).all():
        raise NoEdges("the track holds NaN or infinite samples")
    if n < 16 or np.ptp(x) < 1e-5:
        raise NoEdges("the track is silent")
    cs = np.concatenate(([0.0], np.cumsum(x)))
    largest = max(2, min(int(round(MAX_WINDOW_S * rate_hz)), (n - 1) // 4))
    L = min(largest, max(2, int(round((FIRST_WINDOW_S if step_window_s is None else step_window_s) * rate_hz))))
    f_mark_hz = mark_rate_hz(x, rate_hz)
    if step_window_s is None:
        L = int(np.clip(np.floor(WINDOW_OF_STRIPE * 0.5 * rate_hz / f_mark_hz), 2, largest))
    d, peak = _steps(cs, L)
    if peak.size == 0:
        raise NoEdges("no steps in the track")
    sigma = _snr.white_noise_std(x, ~_near(peak, n, NOISE_GUARD_SAMPLES))
    noise = sigma * np.sqrt(2.0 / L) + 1e-12
    snr_db = _snr.snr_db(x, sigma)
    step = float(np.median(np.abs(d[peak])))
    peak = confirm_steps(x, cs, peak, step, L, largest, sigma)
    # fewer than one edge a second expected lost at the top speed (a rare lost edge is a dropout the tape's
    # pattern bridges)
    k, k_min = step / noise, (min_step_to_noise(2.0 * f_mark_hz) if min_snr is None else float(min_snr))
    floor_db = snr_db + 20.0 * np.log10(k_min / k) if np.isfinite(snr_db) else float("-inf")
    if frame_period_s is not None:
        floor_db = max(floor_db, timing_floor_db(rate_hz, frame_period_s))
    if min_snr is None:
        floor_db = max(floor_db, MIN_FLOOR_DB)
    if peak.size < 2 or k < k_min or snr_db < floor_db:
        raise NoEdges(f"no clear steps in the track: measured SNR {snr_db:.1f} dB (white noise over the full band), "
                      f"under the floor of {floor_db:.1f} dB for its edge rate{' and frame rate' if frame_period_s else ''} "
                      f"(steps {k:.1f} times the detector's noise, {k_min:.1f} needed)")
    lo, hi = np.percentile(x, [1.0, 99.0])
    if step < MIN_STEP_OF_SWING * (hi - lo):
        raise NoEdges(f"no TTL in the track: its steps ({step:.3g} of full scale) are {step / (hi - lo):.2f} of its "
                      f"swing ({hi - lo:.3g}), where a TTL's span most of it")
    # the timing windows stay short whatever L (within them the droop must be a straight line); the peak of a
    # long detector is flat and may lie a few samples off the edge: the window is centred again on the estimate
    short = min(L, max(2, int(round(FIRST_WINDOW_S * rate_hz))))
    edge_idx = _subsample(x, cs, peak, short)
    for _ in range(2):
        again = _subsample(x, cs, np.clip(np.round(edge_idx).astype(int), 0, n - 1), short)
        # an edge moved past its neighbour (noise between two close edges) keeps its first estimate
        order = np.diff(again, prepend=-np.inf) > 0
        edge_idx = np.where(order & np.append(order[1:], True), again, edge_idx)
    if np.any(np.diff(edge_idx) <= 0):
        edge_idx = np.where(np.diff(edge_idx, prepend=-np.inf) > 0, edge_idx, peak.astype(float))
    return EdgeTrain(t_s=t0_s + edge_idx / rate_hz, rising=d[peak] > 0, step=step, noise=float(noise),
                     channel=channel, snr_db=float(snr_db), floor_snr_db=float(floor_db), window_samples=int(L))
