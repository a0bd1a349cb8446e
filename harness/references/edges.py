"""TTL edge detection in a phone soundtrack: step detector, hysteresis, sub-sample timing.

A phone records the optical probe's TTL through an AC-coupled input (the levels
droop between edges), band-limits it (the AAC codec rings around each edge),
adds noise and may invert it. A bare sign test fails on all of these: when
the rotor is slow the droop brings both levels back to zero. The edges are
found instead as *steps*:

1. a step detector ``d[n] = mean(x[n+1 .. n+L]) - mean(x[n-L .. n-1])``
   (``L`` about 0.15 ms), insensitive to the slow droop;
2. hysteresis on ``d``: a rising (falling) edge is a region where ``d`` exceeds
   ``+h`` (``-h``), ``h`` half the typical step height; consecutive regions of
   one sign are merged (a TTL's edges alternate), so noise or ringing never
   makes a double edge;
3. sub-sample time by area: around the step, the fraction of a window that
   lies after the edge is ``sum((x - lo) / (hi - lo))`` with the local levels
   ``lo``, ``hi`` measured on either side. The estimate is exact for a
   box-filtered step and unbiased for any symmetric band-limiting (AAC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
        Robust noise level of the step detector (full scale).
    channel : int
        The channel used.
    """

    t_s: np.ndarray
    rising: np.ndarray
    step: float
    noise: float
    channel: int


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


def detect_edges(samples: np.ndarray, rate_hz: float, *, t0_s: float = 0.0, step_window_s: float = 1.5e-4,
                 min_snr: float = 5.0) -> EdgeTrain:
    """Find the edges of a recorded TTL signal with sub-sample precision.

    Parameters
    ----------
    samples : ndarray, shape (n,) or (n, channels)
        The recording (full scale); of a stereo track the channel with the strongest steps is used.
    rate_hz : float
        Sample rate.
    t0_s : float
        Time of sample 0.
    step_window_s : float
        Half-length ``L`` of the step detector.
    min_snr : float
        Typical step height over the detector's noise needed to call the signal a TTL.

    Returns
    -------
    EdgeTrain

    Raises
    ------
    NoEdges
        If the signal is silent or holds no clear steps.
    """
    x, channel = pick_channel(samples)
    n = len(x)
    if n < 16 or not np.isfinite(x).all() or np.ptp(x) < 1e-5:
        raise NoEdges("the track is silent")
    L = max(2, int(round(step_window_s * rate_hz)))
    cs = np.concatenate(([0.0], np.cumsum(x)))
    idx = np.arange(n)
    d = np.zeros(n)
    core = slice(L, n - L)
    d[core] = (cs[idx[core] + L + 1] - cs[idx[core] + 1] - (cs[idx[core]] - cs[idx[core] - L])) / L
    noise = 1.4826 * np.median(np.abs(d[core] - np.median(d[core]))) + 1e-12
    top = np.percentile(np.abs(d[core]), 99.9)
    h = 0.5 * top
    sign = np.where(d > h, 1, np.where(d < -h, -1, 0))
    nz = np.flatnonzero(sign)
    if nz.size == 0:
        raise NoEdges("no steps in the track")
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
    peak = nz[first]
    rising = d[peak] > 0
    heights = np.abs(d[peak])
    step = float(np.median(heights))
    if peak.size < 2 or step < min_snr * noise:
        raise NoEdges(f"no clear steps in the track (step/noise = {step / noise:.1f})")
    # sub-sample timing by area, in a window bounded by the neighbouring edges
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
    edge_idx = np.where(bad, peak, edge_idx)
    return EdgeTrain(t_s=t0_s + edge_idx / rate_hz, rising=rising, step=step, noise=float(noise), channel=channel)
