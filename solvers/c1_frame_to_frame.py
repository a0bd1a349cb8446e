"""C1 baseline: frame-to-frame blade tracking with the rolling shutter transported away (Sec. 3.2.3, 3.3).

Centring by the largest inscribed white circle on the still start, then a
soft centroid per frame (Sec. 3.2.3); the blade edges of one circle in the
middle of the blades, each moved to the middle of its frame period by
eq. 1 (``theta_0 = theta_i - Omega * i / f_sh``, Sec. 3.3.2) with the
rough speed of a singular feature (screw mark or stain, which never
aliases: Sec. 3.3.1); the blade angle of each frame is the circular mean
of its transported edges, known modulo ``1/B``; the wagon wheel is
unfolded with the rough speed; the IAS of frame ``j`` is the angle swept
between the middles of frames ``j-1`` and ``j``, times ``f_fr`` (the
scored window ``[t_j - T/2, t_j + T/2]``). Eq. 1 is iterated once with
that speed. Scan direction and ``f_sh`` are estimated (Sec. 3.3.2, 3.4).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from solvers._c1_post import (circ_mean_per_frame, column_time_s, frame_groups, ias_from_angles,
                              mark_angle_at_ref, scan_index, scan_sign)
from solvers._c1_lib import unwrap_lattice
from solvers._c1_run import Analysis, analyse, main, write_outputs

NAME = "c1_frame_to_frame"
METHOD = "blade edges on one circle, rolling shutter transported by eq. 1, wagon wheel unfolded by a singular mark"
PAPER_SECTION = "3.3"


def rough_speed_hz(a: Analysis) -> np.ndarray:
    """Signed speed per frame from the singular feature, rolling-shutter corrected (single-frame slope if none)."""
    if a.geo.mark_ref_spec is None:
        return scan_sign(a.direction) * a.fits.slope * a.f_sh_hz
    t_ref = column_time_s(a.track, a.geo, a.geo.cx, a.f_sh_hz, a.direction)
    return np.gradient(mark_angle_at_ref(a.track, a.geo, a.f_sh_hz, a.direction), t_ref)


def frame_to_frame_ias(a: Analysis, *, unfold: bool = True, n_iter: int = 2) -> np.ndarray:
    """Signed IAS per frame (rev/s) from the frame-to-frame blade angles.

    Parameters
    ----------
    a : Analysis
        The read video.
    unfold : bool
        False keeps the apparent (aliased) blade motion: the naive tracker, for tests.
    n_iter : int
        Passes of eq. 1 (the second uses the first pass's speed).
    """
    tr, geo = a.track, a.geo
    T = 1.0 / geo.fps_hz
    period = 1.0 / geo.n_blades
    groups = frame_groups(tr)
    t_e = tr.t_s[tr.edge_frame] + scan_index(tr.edge_x, geo.width, a.direction) / a.f_sh_hz
    t_mid = tr.t_s + 0.5 * T
    w = rough_speed_hz(a)
    ias = w
    for _ in range(n_iter if unfold else 1):
        moved = tr.edge_theta - w[tr.edge_frame] * (t_e - t_mid[tr.edge_frame])  # eq. 1, to t_j + T/2
        ang = circ_mean_per_frame(moved, groups, period)
        inc = 0.5 * (w[1:] + w[:-1]) * T if unfold else np.zeros(ang.size - 1)
        ang = unwrap_lattice(ang, period, inc)
        ias = ias_from_angles(ang, ang[0] - w[0] * T, geo.fps_hz)
        w = ias
    return ias


def solve_c1(video: Path, out_dir: Path) -> None:
    """Write ``out_dir/C1.csv`` and ``C1.json`` for the C1 video ``video``."""
    a = analyse(video, n_rings=1)
    ias = frame_to_frame_ias(a)
    write_outputs(out_dir, a, ias, name=NAME, method=METHOD, paper_section=PAPER_SECTION)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], solve_c1, NAME))
