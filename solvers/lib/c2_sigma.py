"""How sure the C2 baseline is of each mode: ``modes_sigma_hz`` of ``C2.json``, from its own measurements.

Beyond the paper, which reports no uncertainty. A mode is read where the view's swept envelope
peaks (the paper's ``f_j`` at the envelope maximum), then refined by a resonance fit; two things
make it uncertain, added in quadrature (:func:`mode_sigma_hz`):

* the **instantaneous frequency's noise** at the peak: the scatter of the per-frame frequency
  about its running mean over the frames around the peak (a robust scale), over the square root
  of the frames that average it;
* the **model**: how far the resonance fit's natural frequency lies from the envelope-peak
  reading, two estimates of the same mode from the same data (their difference is what the
  choice of model alone moves it by).
"""

from __future__ import annotations

import numpy as np

#: Half-width of the frames around the envelope peak whose frequency scatter is taken, s.
PEAK_HALF_WIDTH_S = 1.0
#: A floor on a mode's sigma, Hz: the modes are written to 4 decimals.
SIGMA_FLOOR_HZ = 1e-3


def mode_sigma_hz(f_hz: np.ndarray, peak_frame: int, f_fr_hz: float, smooth_frames: int, peak_hz: float,
                  fit_hz: float) -> float:
    """1-sigma uncertainty of one view's mode, Hz.

    Parameters
    ----------
    f_hz : (n,) array
        The view's unfolded instantaneous frequency per frame (NaN where not measured).
    peak_frame : int
        Index of the envelope's maximum in ``f_hz``.
    f_fr_hz : float
        Frame rate.
    smooth_frames : int
        Frames of the running mean the peak reading averages.
    peak_hz, fit_hz : float
        The envelope-peak reading and the resonance fit's natural frequency (the mode written).
    """
    f_hz = np.asarray(f_hz, dtype=float)
    half = max(3, int(round(PEAK_HALF_WIDTH_S * f_fr_hz)))
    window = f_hz[max(0, peak_frame - half): peak_frame + half + 1]
    window = window[np.isfinite(window)]
    noise = 0.0
    k = max(1, int(smooth_frames))
    if window.size > k + 2:
        mean = np.convolve(window, np.ones(k) / k, mode="same")
        resid = (window - mean)[k // 2: window.size - k // 2]
        if resid.size:
            noise = 1.4826 * float(np.median(np.abs(resid - np.median(resid)))) / np.sqrt(k)
    model = abs(float(fit_hz) - float(peak_hz)) if np.isfinite(peak_hz) and np.isfinite(fit_hz) else 0.0
    return max(float(np.hypot(noise, model)), SIGMA_FLOOR_HZ)
