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

from solvers.lib.c1_speed import column_time_s, scan_sign, unwrap_blades
from solvers.lib.c1_pipeline import Analysis, analyse, main, write_outputs
from solvers.lib.c1_sigma import SLOW_SCATTER_WINDOW, confidence, interpolated_ripple_hz, running_rms, \
    scatter_sigma_hz

NAME = "c1_single_frame"
METHOD = "least-squares blade-edge angle vs rolling-shutter time within each frame, on one circle"
PAPER_SECTION = "3.4"


def single_frame_ias(a: Analysis, *, f_sh_hz: float | None = None, direction: str | None = None) -> np.ndarray:
    """Signed single-frame speed at the frame times (rev/s); ``f_sh_hz``/``direction`` override the estimates."""
    t_obs, omega = centre_column_speed(a, a.f_sh_hz if f_sh_hz is None else f_sh_hz,
                                       a.direction if direction is None else direction)
    return np.interp(a.track.t_s, t_obs, omega)


def centre_column_speed(a: Analysis, f_sh_hz: float, direction: str) -> tuple[np.ndarray, np.ndarray]:
    """Each frame's single-frame speed (rev/s, signed) and its time, the rotor's centre column's (s)."""
    return (column_time_s(a.track, a.geo, a.geo.cx, f_sh_hz, direction),
            scan_sign(direction) * a.fits.slope * f_sh_hz)


def single_frame_sigma_hz(a: Analysis, ias_hz: np.ndarray) -> np.ndarray:
    """1-sigma uncertainty of :func:`single_frame_ias` (rev/s), f_sh's part aside: its scatter about a quadratic
    over :data:`SLOW_SCATTER_WINDOW` frames and, in quadrature, the running RMS of what the interpolation to
    the frame times loses of the fan's once-a-turn ripple (:func:`solvers.lib.c1_sigma.interpolated_ripple_hz`,
    on the measurement circle's radius and the unfolded lattice's angle). Beyond the paper."""
    t_obs, omega = centre_column_speed(a, a.f_sh_hz, a.direction)
    angle = unwrap_blades(a.track, a.geo, a.fits, a.direction, a.f_sh_hz)
    ripple = interpolated_ripple_hz(t_obs, angle, omega, a.track.t_s, a.geo.rings[0].rho / a.f_sh_hz, a.geo.fps_hz)
    return np.hypot(scatter_sigma_hz(ias_hz, window=SLOW_SCATTER_WINDOW), running_rms(ripple))


def solve_c1(video: Path, out_dir: Path) -> None:
    """Write ``out_dir/C1.csv`` and ``C1.json`` for the C1 video ``video``."""
    a = analyse(video, n_rings=1, mark_all_frames=False)  # the mark only votes for the scan direction
    ias = single_frame_ias(a)
    write_outputs(out_dir, a, ias, name=NAME, method=METHOD, paper_section=PAPER_SECTION,
                  confidence=confidence(a, ias, single_frame_sigma_hz(a, ias), proportional_to_f_sh=True))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], solve_c1, NAME))
