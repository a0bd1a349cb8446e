"""The signal-to-noise ratio of a soundtrack, measured from the track alone.

Definition (the one :func:`harness.synth.phone.add_noise` uses to make noise,
``docs/references.md``): the power of the clean signal (mean removed) over the
variance of white noise spread over the whole band ``0 .. rate / 2``,

    SNR_dB = 10 log10(P / sigma^2).

The noise variance comes from second differences ``x[n+1] - 2 x[n] + x[n-1]``
(variance ``6 sigma^2`` for white noise), which a TTL's slow droop and a
60-Hz sine leave at noise level; samples next to a TTL edge, where the
difference is the step itself, are left out. The track's variance is
``P + sigma^2`` (the noise is independent of the signal).
"""

from __future__ import annotations

import numpy as np


def white_noise_std(x: np.ndarray, keep: np.ndarray | None = None) -> float:
    """Robust standard deviation of white noise in ``x`` (full scale), from its second differences.

    Parameters
    ----------
    x : ndarray, shape (n,)
    keep : ndarray of bool, shape (n,), optional
        Samples whose second difference may be used (False next to an edge).
    """
    x = np.asarray(x, dtype=float)
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    if keep is not None:
        ok = keep[1:-1] & keep[2:] & keep[:-2]
        d2 = d2[ok] if ok.sum() >= 64 else d2
    if d2.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def snr_db(x: np.ndarray, noise_std: float) -> float:
    """``10 log10(P / sigma^2)`` with ``P = var(x) - sigma^2``; ``inf`` for a noiseless track."""
    x = np.asarray(x, dtype=float)
    var = float(np.var(x))
    if noise_std <= 0:
        return float("inf")
    p = var - noise_std ** 2
    return float(10.0 * np.log10(p / noise_std ** 2)) if p > 0 else float("-inf")
