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

import numpy as np

from harness import io
from solvers.lib.c1_stain import N_PHI, StainFollower, ring_samples, stain_score, still_geometry, wrap_rev, write_c1_csv

NAME = "Demo: ignores the rolling shutter"
METHOD = "blade edge told apart by the stain, tracked frame to frame; angles read as if the frame were exposed at once"
PAPER_SECTION = "3.3"

BLADE_RING = 0.8             # relative radius of the blade ring


def _rising_edges(profile: np.ndarray) -> np.ndarray:
    """Angles (rev) where the ring goes from dark to bright with increasing angle, sub-sample."""
    lo, hi = np.percentile(profile, [5, 95])
    level = profile - (lo + hi) / 2
    nxt = np.roll(level, -1)
    k = np.nonzero((level < 0) & (nxt >= 0))[0]
    return (k + level[k] / (level[k] - nxt[k])) / N_PHI


def _nearest(candidates: np.ndarray, aim: float) -> float:
    """The candidate angle nearest ``aim`` modulo one turn, continued next to ``aim``."""
    d = wrap_rev(candidates - aim)
    return aim + float(d[np.argmin(np.abs(d))])


def _track(video: Path) -> np.ndarray:
    """The tracked blade's continuous angle (rev) per frame, as read at the frame times."""
    cx, cy, radius = still_geometry(video)
    follower, blades, offset = StainFollower(), [], None
    for _, _, gray in io.iter_frames(video, gray=True):
        stain = follower.update(stain_score(gray, cx, cy, radius))
        edges = _rising_edges(ring_samples(gray, cx, cy, [BLADE_RING * radius])[0])
        if offset is None:                      # the blade nearest the stain's bearing on the still start
            offset = _nearest(edges, stain) - stain
        blades.append(_nearest(edges, stain + offset))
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
    write_c1_csv(out_dir, t[:n], omega)
