"""Demo team: the stain tracked by its smallest step, "it never aliases", with no rolling-shutter correction.

A plausible contestant of Sec. 3.3.1 taking the paper's own argument at its
word: the "forgotten stain" M2 is a singular spot, and the fan never turns
faster than f_fr / 2 = 15 rev/s, so the angle the stain sweeps between two
frames is the one measured, within half a turn. Each frame the stain is
found where the ring through it is darkest; the step from the previous frame
is taken in [-0.5, 0.5) rev; the speed is the central difference.

The failure it shows: the argument holds for the true angles at the frame
times, not for angles read off a rolling-shutter image. The stain's column is
exposed at a time that moves with it (up to 0.14 of a frame period on either
side of the centre column's), so near the top speed (14 rev/s, 0.47 rev per
frame) the step *read* exceeds half a turn on about one frame in ten and is
folded to the wrong direction: spikes of -30 rev/s. Measured on the demo
contest: no true step beyond 0.5 rev at the frame times, 122 at the stain's
column times, 120 steps read the wrong way. At the tiny contest's 9 rev/s
nothing folds; what remains is the flutter and the autofocus blur.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from harness import io

NAME = "Demo: stain by its smallest step (rolling shutter ignored)"
METHOD = "stain (M2) found each frame, smallest step in [-0.5, 0.5) rev: the rolling shutter makes it alias near 14 rev/s"
PAPER_SECTION = "3.3.1"

N_PHI = 720                  # samples per revolution on a ring
STILL_FRAMES = 10            # the fan is still at the start: geometry from there
STAIN_RING = (0.37, 0.41)    # relative radii sampled for the stain (read off the first frame)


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


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1.csv: the stain's speed at every frame time."""
    t = io.frame_times_s(video)
    cx, cy, radius = _geometry(video)
    found = np.array([np.argmax(_stain_score(g, cx, cy, radius)) / N_PHI
                      for _, _, g in io.iter_frames(video, gray=True)])
    theta = np.concatenate([found[:1], found[0] + np.cumsum(_wrap(np.diff(found)))])
    n = min(len(t), len(theta))
    omega = np.gradient(theta[:n], t[:n])
    rows = "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t[:n], omega))
    (out_dir / "C1.csv").write_text("t,ias_hz\n" + rows)
