"""C1 best: the winner's combination (Sec. 3.3.2 end, 3.4, 5), taken beyond the paper.

Paper part
    A singular spot (screw mark / stain, found automatically as what is left
    of the rings inside the disc once the blade and hole periodicities are
    removed) gives a rough speed that never aliases; the rolling shutter is
    corrected (eq. 1, with the estimated scan direction and ``f_sh``); then
    all the blade edges, on several radii (Sec. 5), give the precise angle.

Beyond the paper (each measurable: see ``docs/solvers-c1.md`` and the tests)
    * every frame is fitted *jointly* on all radii, both edges of every
      blade, each ring's edge offsets calibrated on the still start
      (Sec. 5's "geometry of the blade edges ... from static pictures"):
      ``theta_e = Theta_j + slope_j * (x_e - x_c)`` modulo ``1/B``;
    * the lattice is fitted with a curvature: the speed changes within a
      frame (the once-per-rev ripple turns by about a radian across the
      rotor's scan at 14 rev/s), which a line (Sec. 3.4) cannot follow;
    * the speed is not the frame's slope (Sec. 3.4) nor the difference of
      frame angles at the first column (Sec. 3.3): the curve of frame ``j`` is
      evaluated at the column scanned at ``t_j + T/2``, which lies inside the
      frame's scan, so ``theta(t_j + T/2)`` is interpolated, never
      extrapolated, and the IAS of frame ``j`` is exactly the scored quantity
      ``(theta(t_j + T/2) - theta(t_j - T/2)) / T``. No filter is needed, so
      there is no delay (the paper's team 3 lost to a causal low-pass);
      the optional ``smooth_frames`` is a centred, zero-phase average;
    * the edge angles are rectified for the view's ellipse (Sec. 3.2.2,
      measured on the hub rim), which makes ``f_sh`` right to 0.05 %;
    * the centre is re-found every frame by a circle fit of the hub rim,
      which the rolling shutter does not move (a centroid would);
    * the wagon wheel is unfolded with the single-frame speed (``f_sh``
      known by then, error far below half a blade per frame) and checked,
      step by step, against the singular spot's rolling-shutter-corrected
      track wherever that is sure (``unfold_steps_mark_vs_single_frame_disagree``
      in ``C1.json``, 0 on the synthetic videos); through the start-up the
      spot seeds the recursion that gives ``f_sh``.

Measured (E %, synthetic survishno2019 at scale 0.5): 5.9e-6 (6.5e-5 with a
line per frame) against 5.1e-4 for the paper's single-frame slope and 1.1e-4
for the frame-to-frame tracker; ``docs/solvers-c1.md`` has the rest.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from solvers.lib.c1_speed import column_of_index, ias_from_angles, smooth_zero_phase, unwrap_blades
from solvers.lib.c1_pipeline import Analysis, analyse, main, write_outputs
from solvers.lib.c1_sigma import confidence, frame_speed_sigma_hz

NAME = "c1_best"
METHOD = ("singular-spot rough speed, then a joint rolling-shutter fit (with curvature) of all blade edges on 4 radii "
          "per frame, IAS from the angles interpolated at the ends of each scored frame window")
PAPER_SECTION = "3.3.2 + 3.4 + 5"

#: Blade measurement rings of c1_best.
N_RINGS = 4


def best_ias(a: Analysis, *, smooth_frames: int = 0) -> tuple[np.ndarray, dict]:
    """Signed IAS per frame (rev/s) and unfolding diagnostics."""
    geo, fits = a.geo, a.fits
    T = 1.0 / geo.fps_hz
    ang = unwrap_blades(a.track, geo, fits, a.direction, a.f_sh_hz, prior="single_frame")
    ang_mark = unwrap_blades(a.track, geo, fits, a.direction, a.f_sh_hz, prior="mark")
    good = a.track.mark_quality[1:] > 0.8
    steps_disagree = int(np.sum((np.abs(np.diff(ang - ang_mark)) > 0.5 / geo.n_blades) & good))
    x_end = column_of_index(a.f_sh_hz * T / 2, geo.width, a.direction)
    x_start = column_of_index(-a.f_sh_hz * T / 2, geo.width, a.direction)
    curv = fits.curv if fits.curv is not None else np.zeros_like(fits.slope)
    d_end, d_start = x_end - geo.cx, x_start - geo.cx
    m_end = ang + fits.slope * d_end + curv * d_end ** 2
    m_start0 = ang[0] + fits.slope[0] * d_start  # outside frame 0's scan: no curvature extrapolated
    ias = ias_from_angles(m_end, m_start0, geo.fps_hz, a.track.t_s)
    ias = smooth_zero_phase(ias, smooth_frames)
    info = {"unfold_steps_mark_vs_single_frame_disagree": steps_disagree, "mark_good_steps": int(good.sum()),
            "x_column_of_t_plus_half_T": round(float(x_end), 2),
            "t_plus_half_T_inside_rotor_scan": bool(abs(x_end - geo.cx) <= geo.r_out)}
    return ias, info


def solve_c1(video: Path, out_dir: Path) -> None:
    """Write ``out_dir/C1.csv`` and ``C1.json`` for the C1 video ``video``."""
    a = analyse(video, n_rings=N_RINGS, quadratic=True)
    ias, info = best_ias(a)
    write_outputs(out_dir, a, ias, name=NAME, method=METHOD, paper_section=PAPER_SECTION, extra=info,
                  confidence=confidence(a, ias, frame_speed_sigma_hz(ias, a.geo.fps_hz)))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], solve_c1, NAME))
