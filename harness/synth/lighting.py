"""Mains flicker: a lamp's light pulses at twice the mains frequency, and a rolling shutter turns it into bands.

A lamp on 50 Hz (60 Hz) mains pulses at 100 Hz (120 Hz): a fluorescent tube by
20 to 40 % of its mean, a cheap LED driver by up to 100 %. A rolling shutter
exposes each column at its own time, so the pulsing becomes bands across the
frame (at f_sh = 35 100 Hz, a 100 Hz period spans 351 columns) that drift from
frame to frame (100 Hz is not a multiple of 30 fps). A column's exposure
integrates the light over its duration: for a sinusoidal pulse of relative
amplitude ``depth`` the column sees ``1 + depth sinc(f e) cos(2 pi (f t + phase))``
with ``e`` the exposure time and ``sinc(x) = sin(pi x) / (pi x)``. An exposure of
a whole number of flicker periods (1/100 s) removes it, which is why phones
offer "anti-banding" exposures.
"""

from __future__ import annotations

import numpy as np


def flicker_gain(t_s, flicker_hz: float, depth: float, phase_rev: float, exposure_s: float) -> np.ndarray:
    """The relative illumination a column exposed around ``t_s`` receives (1 without flicker).

    Parameters
    ----------
    t_s : array_like
        Middle of each exposure, s (the column times ``t_ij``).
    flicker_hz : float
        The light's pulsing frequency (twice the mains frequency), Hz.
    depth : float
        Relative amplitude of the pulsing, 0 (steady light) to 1 (the light goes out at each trough).
    phase_rev : float
        Phase of the pulsing at ``t = 0``, rev.
    exposure_s : float
        Exposure time of a column, s.

    Returns
    -------
    ndarray of float
        ``1 + depth sinc(flicker_hz exposure_s) cos(2 pi (flicker_hz t + phase_rev))``.
    """
    t = np.asarray(t_s, dtype=float)
    if depth == 0 or flicker_hz <= 0:
        return np.ones_like(t)
    return 1.0 + depth * np.sinc(flicker_hz * exposure_s) * np.cos(2 * np.pi * (flicker_hz * t + phase_rev))
