"""A first-attempt toolkit for C1: rings sampled with OpenCV, the rotor from the still start, the stain followed.

The simplest reading of a C1 video (paper Sec. 3.3.1): the fan is still on the
first frames, so the rotor is the bright area of their mean; the "forgotten
stain" M2 on the inner disc is a singular spot that no wagon wheel affects,
found where a ring through it is darkest. These are the tools of the demo
teams' solvers (``submissions/demo_*``) and of any team that starts there;
they ignore the rolling shutter, the perspective ellipse and the lighting
model that the baselines (:mod:`solvers.lib.c1_track`) handle.

Angles are in revolutions, counter-clockwise with the image's y axis up
(``docs/conventions.md``); ring samples are ``N_PHI`` per revolution.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from harness import io

#: Samples per revolution on a ring.
N_PHI = 720
#: Frames at the start over which the fan is still (Sec. 3.3.1): the geometry is read from their mean.
STILL_FRAMES = 10
#: Radii, relative to the rotor's, of the ring through the stain.
STAIN_RING = (0.37, 0.41)


def wrap_rev(a) -> np.ndarray:
    """Angle(s) in rev wrapped to [-0.5, 0.5)."""
    return (np.asarray(a) + 0.5) % 1.0 - 0.5


def ring_samples(gray: np.ndarray, cx: float, cy: float, radii) -> np.ndarray:
    """Bilinear samples of ``gray`` along circles around (cx, cy), px.

    Returns
    -------
    ndarray, shape (len(radii), N_PHI), float32
        One row per radius, columns at angles ``k / N_PHI`` rev counter-clockwise (y up).
    """
    phi = np.arange(N_PHI) / N_PHI
    r = np.asarray(radii, dtype=float)[:, None]
    mx = (cx + r * np.cos(2 * np.pi * phi)).astype(np.float32)
    my = (cy - r * np.sin(2 * np.pi * phi)).astype(np.float32)
    return cv2.remap(gray.astype(np.float32), mx, my, cv2.INTER_LINEAR)


def still_geometry(video: str | Path, still_frames: int = STILL_FRAMES) -> tuple[float, float, float]:
    """Centre (x, y) and radius of the rotor, px: the bright (Otsu) area of the mean of the still frames."""
    frames = [g.astype(float) for _, _, g in io.iter_frames(video, gray=True, stop=still_frames)]
    mean = np.mean(frames, axis=0).astype(np.uint8)
    _, mask = cv2.threshold(mean, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    ys, xs = np.nonzero(mask)
    cx, cy = xs.mean(), ys.mean()
    return float(cx), float(cy), float(np.percentile(np.hypot(xs - cx, ys - cy), 99.5))


def stain_score(gray: np.ndarray, cx: float, cy: float, radius: float, ring=STAIN_RING) -> np.ndarray:
    """Darkness along the stain's ring, local: the lighting gradient and the hub level removed.

    Three circles across ``ring`` (relative radii) are summed and negated, then a
    broad circular Gaussian (sigma 40 samples) is subtracted from a narrow one (3).
    Returns an array of ``N_PHI`` values; the stain is at its maximum.
    """
    dark = -ring_samples(gray, cx, cy, np.linspace(*ring, 3) * radius).sum(axis=0)
    tiled = np.tile(dark, 3)[None, :]
    local = cv2.GaussianBlur(tiled, (0, 0), 3) - cv2.GaussianBlur(tiled, (0, 0), 40)
    return local.ravel()[N_PHI:2 * N_PHI]


class StainFollower:
    """The stain's continuous angle, frame after frame, by continuity from the still start.

    On the first frame the stain is where ``score`` is highest; on each next one
    it is the highest peak within ``gate_rev`` of the predicted angle (the last
    angle plus the median of the last three steps), or the prediction itself
    (coasting) when that peak is weaker than ``weak`` times the first frame's.

    Parameters
    ----------
    gate_rev : float
        Half-width of the search window around the prediction, rev.
    weak : float
        Fraction of the first frame's peak below which a peak is not trusted.
    """

    def __init__(self, gate_rev: float = 0.3, weak: float = 0.55):
        self.gate_rev = gate_rev
        self.weak = weak
        self.angles_rev: list[float] = []
        self._steps: list[float] = [0.0]
        self._ref_peak: float | None = None

    def update(self, score: np.ndarray) -> float:
        """Take one frame's :func:`stain_score`; return the stain's continuous angle there, rev."""
        if self._ref_peak is None:
            self._ref_peak = float(score.max())
            self.angles_rev.append(int(np.argmax(score)) / N_PHI)
            return self.angles_rev[-1]
        pred = self.angles_rev[-1] + float(np.median(self._steps[-3:]))
        near = np.abs(wrap_rev(np.arange(N_PHI) / N_PHI - pred)) <= self.gate_rev
        k = int(np.flatnonzero(near)[np.argmax(score[near])])
        angle = pred + float(wrap_rev(k / N_PHI - pred)) if score[k] >= self.weak * self._ref_peak else pred
        self.angles_rev.append(angle)
        self._steps.append(angle - self.angles_rev[-2])
        return angle


def write_c1_csv(out_dir: str | Path, t_s: np.ndarray, ias_hz: np.ndarray) -> None:
    """``C1.csv`` (``t,ias_hz``, six decimals) of the frames both arrays cover."""
    n = min(len(t_s), len(ias_hz))
    rows = "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t_s[:n], ias_hz[:n]))
    (Path(out_dir) / "C1.csv").write_text("t,ias_hz\n" + rows)
