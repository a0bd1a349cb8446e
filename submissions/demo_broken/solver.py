"""Demo team: results the harness must reject (one C1 row is NaN; the C2 answer lacks a mode).

Not a method: this team exists so that the leaderboards, Table 2's
"contributions rejected" row and the report's rejected list are exercised by
real runs. Its C1 speed is a constant guess whose first row, "no previous
frame", is padded with NaN (a common bug of frame-difference code); its C2
answer gives the direct mode only. The sandbox marks both runs
``invalid_output`` and ``harness score`` rejects them with that reason.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from harness import io

NAME = "Demo: rejected (NaN row, missing mode)"
METHOD = "none: a constant guess padded with NaN, and a C2 answer without the shadow mode"
PAPER_SECTION = "none"


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1.csv with a NaN in its first row: rejected as invalid output."""
    t = io.frame_times_s(video)
    omega = np.full(len(t), 10.0)
    omega[0] = np.nan                   # "no previous frame"
    rows = "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t, omega))
    (out_dir / "C1.csv").write_text("t,ias_hz\n" + rows)


def solve_c2(video: Path, out_dir: Path) -> None:
    """C2.json without the shadow mode: rejected as invalid output."""
    (out_dir / "C2.json").write_text(json.dumps({"modes_hz": {"direct": 58.0}, "shutter_hz": 35000.0}) + "\n")
