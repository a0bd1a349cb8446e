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

import cv2
import numpy as np
from scipy import signal

from harness import io

NAME = "Demo: causal low-pass (delayed)"
METHOD = "stain (M2) tracked frame to frame, speed smoothed by a causal 2 Hz Butterworth: delayed"
PAPER_SECTION = "3.3.1"

N_PHI = 720                  # samples per revolution on a ring
STILL_FRAMES = 10            # the fan is still at the start (Sec. 3.3.1): geometry from there
STAIN_RING = (0.37, 0.41)    # relative radii sampled for the stain (read off the first frame)
GATE_REV = 0.3               # the stain is searched this far around its predicted angle
WEAK = 0.55                  # a stain peak weaker than this fraction of the still one is not trusted (coast)
CUTOFF_HZ = 2.0              # low-pass cutoff: below the slowest rotation frequency (2.7 rev/s)
ORDER = 2


def _wrap(a):
    """Angle(s) in rev to [-0.5, 0.5)."""
    return (np.asarray(a) + 0.5) % 1.0 - 0.5


def _ring(gray: np.ndarray, cx: float, cy: float, radii) -> np.ndarray:
    """Bilinear samples along circles (rows: radii, columns: N_PHI angles counter-clockwise, y up)."""
    phi = np.arange(N_PHI) / N_PHI
    r = np.asarray(radii, dtype=float)[:, None]
    mx = (cx + r * np.cos(2 * np.pi * phi)).astype(np.float32)
    my = (cy - r * np.sin(2 * np.pi * phi)).astype(np.float32)
    return cv2.remap(gray.astype(np.float32), mx, my, cv2.INTER_LINEAR)


def _geometry(video: Path) -> tuple[float, float, float]:
    """Centre (x, y) and radius of the rotor, px: the bright area of the mean still frame."""
    frames = [g.astype(float) for _, _, g in io.iter_frames(video, gray=True, stop=STILL_FRAMES)]
    mean = np.mean(frames, axis=0).astype(np.uint8)
    _, mask = cv2.threshold(mean, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    ys, xs = np.nonzero(mask)
    cx, cy = xs.mean(), ys.mean()
    return float(cx), float(cy), float(np.percentile(np.hypot(xs - cx, ys - cy), 99.5))


def _stain_score(gray: np.ndarray, cx: float, cy: float, radius: float) -> np.ndarray:
    """Darkness along the stain's ring, local (the lighting gradient and the hub level removed)."""
    dark = -_ring(gray, cx, cy, np.linspace(*STAIN_RING, 3) * radius).sum(axis=0)
    tiled = np.tile(dark, 3)[None, :]
    local = cv2.GaussianBlur(tiled, (0, 0), 3) - cv2.GaussianBlur(tiled, (0, 0), 40)
    return local.ravel()[N_PHI:2 * N_PHI]


def _follow(score: np.ndarray, angles: list[float], steps: list[float], ref_peak: float) -> float:
    """The stain's next continuous angle: the best peak near the previous angle plus the recent step (coast if weak)."""
    pred = angles[-1] + float(np.median(steps[-3:]))
    near = np.abs(_wrap(np.arange(N_PHI) / N_PHI - pred)) <= GATE_REV
    k = int(np.flatnonzero(near)[np.argmax(score[near])])
    return pred + float(_wrap(k / N_PHI - pred)) if score[k] >= WEAK * ref_peak else pred


def _track_stain(video: Path) -> np.ndarray:
    """The stain's continuous angle (rev) per frame, as read at the frame times."""
    cx, cy, radius = _geometry(video)
    angles, steps, ref_peak = [], [0.0], None
    for _, _, gray in io.iter_frames(video, gray=True):
        score = _stain_score(gray, cx, cy, radius)
        if ref_peak is None:                    # first (still) frame: the stain is where it is darkest
            ref_peak = float(score.max())
            angles.append(int(np.argmax(score)) / N_PHI)
        else:
            angles.append(_follow(score, angles, steps, ref_peak))
            steps.append(angles[-1] - angles[-2])
    return np.array(angles)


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
    rows = "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t[:n], omega))
    (out_dir / "C1.csv").write_text("t,ias_hz\n" + rows)
