"""Demo team: the blades tracked frame to frame by their smallest apparent step (no wagon-wheel unfolding).

A plausible first attempt at Sec. 3.3: sample the blade ring (0.8 of the rotor
radius, around the centre found on the still start), read the blade pattern's
phase as the argument of its 10th angular harmonic (ten blades: the phase is
known modulo a tenth of a turn), and take, from one frame to the next, the
smallest step that explains the new phase. The speed is the central
difference of the accumulated angle.

The failure it shows (Sec. 2.2, 3.3.1): the wagon wheel. The blades repeat
every 1/10 rev, so a step is only known modulo 0.1 rev: above
f_fr / (2 B) = 1.5 rev/s the smallest step is the wrong one, and the speed
read is the true one folded into [-1.5, 1.5) rev/s (at 14 rev/s a step of
0.467 rev looks like -0.033 rev: -1 rev/s). E is far above 50 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from harness import io
from solvers.lib.c1_stain import N_PHI, ring_samples, still_geometry, write_c1_csv

NAME = "Demo: blades without wagon-wheel unfolding"
METHOD = "blade pattern phase (10th harmonic of the blade ring), smallest step from frame to frame: aliased"
PAPER_SECTION = "3.3.1"

BLADE_RING = 0.8             # relative radius of the blade ring
N_BLADES = 10


def _blade_phase(gray: np.ndarray, cx: float, cy: float, radius: float) -> float:
    """Phase of the blade pattern on the ring, rev, modulo 1 / N_BLADES."""
    profile = ring_samples(gray, cx, cy, [BLADE_RING * radius])[0]
    phi = np.arange(N_PHI) / N_PHI
    harmonic = np.sum(profile * np.exp(-2j * np.pi * N_BLADES * phi))
    return float(np.angle(harmonic) / (2 * np.pi * N_BLADES))


def _track(video: Path) -> np.ndarray:
    """The blade pattern's angle (rev) per frame, every step the smallest one modulo 1 / N_BLADES."""
    cx, cy, radius = still_geometry(video)
    period = 1.0 / N_BLADES
    phases = np.array([_blade_phase(g, cx, cy, radius) for _, _, g in io.iter_frames(video, gray=True)])
    steps = (np.diff(phases) + period / 2) % period - period / 2
    return np.concatenate([[phases[0]], phases[0] + np.cumsum(steps)])


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1.csv: the blades' apparent speed at every frame time."""
    t = io.frame_times_s(video)
    theta = _track(video)
    n = min(len(t), len(theta))
    omega = np.gradient(theta[:n], t[:n])
    write_c1_csv(out_dir, t[:n], omega)
