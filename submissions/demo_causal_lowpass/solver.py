"""Demo team: the stain tracked frame to frame, its speed smoothed by a causal low-pass filter (delayed).

A plausible contestant of Sec. 3.3.1: the "forgotten stain" M2 on the inner
disc is a singular spot, so no wagon wheel affects it (the fan never turns
faster than f_fr / 2); it is tracked from frame to frame by continuity from
the still start, and the speed is the central difference of its angle. That
raw speed flutters once per revolution (the stain is read as if the whole
frame were exposed at once, and the rolling shutter exposes its column at a
time that moves with it), so the team smooths it as a real-time system would:
a causal Butterworth low-pass (order 2, cutoff 2 Hz, below the slowest set
point's rotation frequency, ``scipy.signal.lfilter``).

The failure it shows (Fig. 8, team 3): a causal filter delays what it
smooths. Its group delay at low frequency is sqrt(2) / (2 pi f_c), about
0.11 s: the curve follows the reference about 0.1 s late, visible in every
speed change, and the scoring's lag diagnostic finds it (``lag_s`` > 0).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from harness import io
from solvers.lib.c1_stain import StainFollower, stain_score, still_geometry, write_c1_csv

NAME = "Demo: causal low-pass (delayed)"
METHOD = "stain (M2) tracked frame to frame, speed smoothed by a causal 2 Hz Butterworth: delayed"
PAPER_SECTION = "3.3.1"

CUTOFF_HZ = 2.0              # low-pass cutoff: below the slowest rotation frequency (2.7 rev/s)
ORDER = 2


def _track_stain(video: Path) -> np.ndarray:
    """The stain's continuous angle (rev) per frame, as read at the frame times."""
    cx, cy, radius = still_geometry(video)
    follower = StainFollower()
    for _, _, gray in io.iter_frames(video, gray=True):
        follower.update(stain_score(gray, cx, cy, radius))
    return np.array(follower.angles_rev)


def lowpass(omega_hz: np.ndarray, f_fr_hz: float) -> np.ndarray:
    """The causal Butterworth low-pass of a speed sampled at the frame rate (the fan starts still: zero state)."""
    b, a = signal.butter(ORDER, CUTOFF_HZ, btype="low", fs=f_fr_hz)
    return signal.lfilter(b, a, omega_hz)


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1.csv: the smoothed speed of the stain at every frame time."""
    t = io.frame_times_s(video)
    theta = _track_stain(video)
    n = min(len(t), len(theta))
    omega = lowpass(np.gradient(theta[:n], t[:n]), 1.0 / float(np.median(np.diff(t[:n]))))
    write_c1_csv(out_dir, t[:n], omega)
