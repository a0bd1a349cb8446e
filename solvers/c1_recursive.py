"""C1 baseline: recursive blade tracking, the rolling shutter transported away (Sec. 3.2.3, 3.3.1 recursion, 3.3.2).

The other method of Sec. 3.3.1: the blades (the cyclic object ``M_4``), whose
wagon wheel is unfolded by the recursion; ``c1_frame_to_frame`` tracks the
singular feature instead.

Centring by the largest inscribed white circle on the still start, then a
circle fit of the hub rim per frame (Sec. 3.2.3). On one circle in the middle of the
blades, every blade edge is moved to the middle of its frame period by
eq. 1 (``theta_0 = theta_i - Omega (t_i - t_0)``, Sec. 3.3.2); the blade
angle of the frame is the circular mean of the moved edges, known modulo
``1/B``. The wagon wheel is unfolded by the recursion of Sec. 3.3.1:
starting from the still start, each frame's angle is predicted from the
previous ones (position and speed) and the closest blade is taken; through
the start-up, the singular mark's increment is the prediction (it never
aliases), which also serves a video that does not start still. The IAS
of frame ``j`` is the angle swept between the middles of frames ``j-1`` and
``j`` times ``f_fr`` (the scored window ``[t_j - T/2, t_j + T/2]``); eq. 1
is then applied again with that speed. Scan direction and ``f_sh`` are
estimated (Sec. 3.3.2 and 3.4).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from solvers.lib.c1_core import circular_mean, unwrap_lattice
from solvers.lib.c1_speed import (circ_mean_per_frame, frame_groups, ias_from_angles, mark_increments, scan_index,
                              start_up_seeds)
from solvers.lib.c1_pipeline import Analysis, analyse, main, write_outputs
from solvers.lib.c1_sigma import confidence, frame_speed_sigma_hz
from solvers.lib.filters import median_few

NAME = "c1_recursive"
METHOD = "blade edges on one circle moved to mid-frame by eq. 1, wagon wheel unfolded by recursion from the still start"
PAPER_SECTION = "3.3.1 (recursion) + 3.3.2"


def recursive_ias(a: Analysis, *, unfold: bool = True) -> np.ndarray:
    """Signed IAS per frame (rev/s) from the frame-to-frame blade angles.

    Parameters
    ----------
    a : Analysis
        The read video.
    unfold : bool
        False keeps the apparent (aliased) blade motion, the nearest blade each frame:
        the naive tracker, for tests.
    """
    tr, geo = a.track, a.geo
    T = 1.0 / geo.fps_hz
    period = 1.0 / geo.n_blades
    groups = frame_groups(tr)
    t_e = tr.t_s[tr.edge_frame] + scan_index(tr.edge_x, geo.width, a.direction) / a.f_sh_hz
    dt_e = t_e - (tr.t_s[tr.edge_frame] + 0.5 * T)
    n = len(groups)
    ang = np.zeros(n)
    # the frames' own time steps: a phone's timestamps wander around j / f_fr, so the recursion
    # predicts a speed (rev/s) and moves it over each step's real duration
    steps = np.diff(tr.t_s).tolist()
    speeds: list[float] = []
    seed = start_up_seeds(mark_increments(tr, geo, a.direction)) if unfold else np.full(n - 1, np.nan)
    for j, g in enumerate(groups):
        step = steps[j - 1] if j else T
        speed = median_few(speeds[-3:]) if (speeds and unfold) else 0.0
        if j and np.isfinite(seed[j - 1]):
            speed = float(seed[j - 1]) / step  # the singular mark, where tracked, seeds the recursion
        moved = tr.edge_theta[g] - speed * dt_e[g]  # eq. 1 with the predicted speed
        m = circular_mean(moved, period) if g.size else ang[j - 1] + speed * step
        if j == 0:
            ang[0] = m
            continue
        pred = ang[j - 1] + speed * step
        ang[j] = a_j = pred + (m - pred - period * math.floor((m - pred) / period + 0.5))  # wrap_half
        speeds.append(float(a_j - ang[j - 1]) / step)
    ias = ias_from_angles(ang, 2 * ang[0] - ang[1], geo.fps_hz, tr.t_s)  # frame 0: the speed of frame 1
    if not unfold:
        return ias
    # Second pass: eq. 1 with the speed of each frame, unfolded along the first pass.
    moved = tr.edge_theta - ias[tr.edge_frame] * dt_e
    ang2 = unwrap_lattice(circ_mean_per_frame(moved, groups, period), period, np.diff(ang))
    return ias_from_angles(ang2, ang2[0] - ias[0] * T, geo.fps_hz, tr.t_s)


def solve_c1(video: Path, out_dir: Path) -> None:
    """Write ``out_dir/C1.csv`` and ``C1.json`` for the C1 video ``video``."""
    a = analyse(video, n_rings=1, mark_all_frames=False)  # the mark only votes for the scan direction
    ias = recursive_ias(a)
    write_outputs(out_dir, a, ias, name=NAME, method=METHOD, paper_section=PAPER_SECTION,
                  confidence=confidence(a, ias, frame_speed_sigma_hz(ias, a.geo.fps_hz)))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], solve_c1, NAME))
