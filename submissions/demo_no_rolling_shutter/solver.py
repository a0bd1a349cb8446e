"""Demo team: blade tracking, the blade told apart by the stain, with NO rolling-shutter correction.

A plausible contestant of Sec. 3.3 (the winner's recipe of Sec. 3.3.2 minus
its rolling-shutter step): the rotation centre and radius come from the still
start; the "forgotten stain" M2 (no wagon wheel: the fan never turns faster
than f_fr / 2) is tracked from frame to frame by continuity; one blade edge is
picked among its ten clones as the edge nearest the stain's bearing (their
offset measured on the still start), since a blade's sharp edge gives a finer
angle than the soft stain. The speed is the central difference of that
blade's angle over two frame periods.

The failure it shows (Fig. 8, teams 1, 2, 4): both angles are read as if the
whole frame were exposed at the frame time ``t_j``. On this phone the columns
are exposed one after the other over 0.923 frame periods, so the blade edge,
which sweeps across the image, is seen at a time that moves with it: the
speed fluctuates around the reference at the rotation frequency, by a
fraction of the order of (radius / image width) of the speed; and when the
stain's and the blade's reading times differ by more than half a blade period
of rotation, the wrong clone is picked (a spike of a tenth of a turn).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from harness import io

NAME = "Demo: ignores the rolling shutter"
METHOD = "blade edge told apart by the stain, tracked frame to frame; angles read as if the frame were exposed at once"
PAPER_SECTION = "3.3"

N_PHI = 720                  # samples per revolution on a ring
STILL_FRAMES = 10            # the fan is still at the start (Sec. 3.3.1): geometry and offsets from there
STAIN_RING = (0.37, 0.41)    # relative radii sampled for the stain (read off the first frame)
BLADE_RING = 0.8             # relative radius of the blade ring
GATE_REV = 0.3               # the stain is searched this far around its predicted angle
WEAK = 0.55                  # a stain peak weaker than this fraction of the still one is not trusted (coast)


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


def _rising_edges(profile: np.ndarray) -> np.ndarray:
    """Angles (rev) where the ring goes from dark to bright with increasing angle, sub-sample."""
    lo, hi = np.percentile(profile, [5, 95])
    level = profile - (lo + hi) / 2
    nxt = np.roll(level, -1)
    k = np.nonzero((level < 0) & (nxt >= 0))[0]
    return (k + level[k] / (level[k] - nxt[k])) / N_PHI


def _follow(score: np.ndarray, angles: list[float], steps: list[float], ref_peak: float) -> float:
    """The stain's next continuous angle: the best peak near the previous angle plus the recent step (coast if weak)."""
    pred = angles[-1] + float(np.median(steps[-3:]))
    near = np.abs(_wrap(np.arange(N_PHI) / N_PHI - pred)) <= GATE_REV
    k = int(np.flatnonzero(near)[np.argmax(score[near])])
    return pred + float(_wrap(k / N_PHI - pred)) if score[k] >= WEAK * ref_peak else pred


def _nearest(candidates: np.ndarray, aim: float) -> float:
    """The candidate angle nearest ``aim`` modulo one turn, continued next to ``aim``."""
    d = _wrap(candidates - aim)
    return aim + float(d[np.argmin(np.abs(d))])


def _track(video: Path) -> np.ndarray:
    """The tracked blade's continuous angle (rev) per frame, as read at the frame times."""
    cx, cy, radius = _geometry(video)
    stains, steps, blades = [], [0.0], []
    ref_peak = offset = None
    for _, _, gray in io.iter_frames(video, gray=True):
        score = _stain_score(gray, cx, cy, radius)
        if ref_peak is None:                    # first (still) frame: the stain is where it is darkest
            ref_peak = float(score.max())
            stains.append(int(np.argmax(score)) / N_PHI)
        else:
            stains.append(_follow(score, stains, steps, ref_peak))
            steps.append(stains[-1] - stains[-2])
        edges = _rising_edges(_ring(gray, cx, cy, [BLADE_RING * radius])[0])
        if offset is None:                      # the blade nearest the stain's bearing on the still start
            offset = _nearest(edges, stains[0]) - stains[0]
        blades.append(_nearest(edges, stains[-1] + offset))
    return np.array(blades)


def speeds_hz(theta_rev: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Central differences of the angle (one-sided at the ends), rev/s."""
    return np.gradient(theta_rev, t_s)


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1.csv: the blade's speed at every frame time."""
    t = io.frame_times_s(video)
    theta = _track(video)
    n = min(len(t), len(theta))
    omega = speeds_hz(theta[:n], t[:n])
    rows = "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t[:n], omega))
    (out_dir / "C1.csv").write_text("t,ias_hz\n" + rows)
