"""C1 baseline: single-frame IAS from the rolling-shutter skew of the blades (Sec. 3.4).

On one circle through the blades, the sub-pixel edges of every blade are
found by thresholding; their times come from their columns
(``t_b = t_j + i(x_b) / f_sh``); the least-squares line
``theta_0^(b) = Omega t_b + Theta`` gives the frame's mean speed
``Omega``. Blade labels within the frame follow the previous frame's
slope. The scan direction comes from the start-up (the singular mark
gives the true sign of the rotation, Sec. 3.3.2) and ``f_sh`` from the
ratio of the single-frame to the frame-to-frame speed (end of Sec. 3.4).
Each frame's speed, centred at the time of the rotor's centre column, is
interpolated (zero phase) to the frame times.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from solvers.lib.c1_speed import column_time_s, scan_sign
from solvers.lib.c1_pipeline import Analysis, analyse, main, write_outputs
from solvers.lib.c1_sigma import SLOW_SCATTER_WINDOW, confidence, scatter_sigma_hz

NAME = "c1_single_frame"
METHOD = "least-squares blade-edge angle vs rolling-shutter time within each frame, on one circle"
PAPER_SECTION = "3.4"


def single_frame_ias(a: Analysis, *, f_sh_hz: float | None = None, direction: str | None = None) -> np.ndarray:
    """Signed single-frame speed at the frame times (rev/s); ``f_sh_hz``/``direction`` override the estimates."""
    f_sh = a.f_sh_hz if f_sh_hz is None else f_sh_hz
    d = a.direction if direction is None else direction
    omega = scan_sign(d) * a.fits.slope * f_sh
    t_obs = column_time_s(a.track, a.geo, a.geo.cx, f_sh, d)
    return np.interp(a.track.t_s, t_obs, omega)


def solve_c1(video: Path, out_dir: Path) -> None:
    """Write ``out_dir/C1.csv`` and ``C1.json`` for the C1 video ``video``."""
    a = analyse(video, n_rings=1, mark_all_frames=False)  # the mark only votes for the scan direction
    ias = single_frame_ias(a)
    sigma = scatter_sigma_hz(ias, window=SLOW_SCATTER_WINDOW)
    write_outputs(out_dir, a, ias, name=NAME, method=METHOD, paper_section=PAPER_SECTION,
                  confidence=confidence(a, ias, sigma, proportional_to_f_sh=True))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], solve_c1, NAME))
