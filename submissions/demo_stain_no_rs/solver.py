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

import numpy as np

from harness import io
from solvers.lib.c1_stain import N_PHI, stain_score, still_geometry, wrap_rev, write_c1_csv

NAME = "Demo: stain by its smallest step (rolling shutter ignored)"
METHOD = "stain (M2) found each frame, smallest step in [-0.5, 0.5) rev: the rolling shutter makes it alias near 14 rev/s"
PAPER_SECTION = "3.3.1"


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1.csv: the stain's speed at every frame time."""
    t = io.frame_times_s(video)
    cx, cy, radius = still_geometry(video)
    found = np.array([np.argmax(stain_score(g, cx, cy, radius)) / N_PHI
                      for _, _, g in io.iter_frames(video, gray=True)])
    theta = np.concatenate([found[:1], found[0] + np.cumsum(wrap_rev(np.diff(found)))])
    n = min(len(t), len(theta))
    omega = np.gradient(theta[:n], t[:n])
    write_c1_csv(out_dir, t[:n], omega)
