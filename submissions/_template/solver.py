"""A minimal working solver: copy this folder, rename it after your team, and replace the two functions.

The harness runs it sandboxed as
``python -m harness.solver_api solver.py --challenge c1|c2 --video PATH --out DIR``
(see docs/adding-a-solver.md). The video is the only input; write into out_dir only.
"""

from pathlib import Path

import av  # PyAV, installed with the harness; numpy, scipy, opencv-python-headless are there too

NAME = "template"
METHOD = "constant guesses on the video's own frame times (replace me)"
PAPER_SECTION = "none"


def frame_times(video: Path) -> list[float]:
    """Presentation time (s) of every frame, the first one at 0 (docs/conventions.md)."""
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        times = [float(f.pts * f.time_base) for f in container.decode(stream)]
    return [t - times[0] for t in times]


def solve_c1(video: Path, out_dir: Path) -> None:
    """C1: the fan's instantaneous angular speed (rev/s) at each frame time."""
    rows = [f"{t:.6f},{10.0:.6f}" for t in frame_times(video)]
    (out_dir / "C1.csv").write_text("t,ias_hz\n" + "\n".join(rows) + "\n")


def solve_c2(video: Path, out_dir: Path) -> None:
    """C2: the beam's two resonance frequencies and the camera's column rate (Hz)."""
    (out_dir / "C2.json").write_text('{"modes_hz": {"direct": 58.0, "shadow": 55.0}, "shutter_hz": 35000.0}\n')
