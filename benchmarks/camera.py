"""The hand-held camera of the synthetic C1 video: what it does to a baseline, and what it costs to render.

Usage::

    python benchmarks/camera.py                       # tiny preset, c1_best, the conditions of docs/benchmarks.md
    python benchmarks/camera.py --preset survishno2019 --scale 0.5 --duration-s 10 --solver c1_frame_to_frame

For each camera condition (still, shaken, rolled; plain or checker background) the C1 video is
generated, the solver is run on it in this process, and its E against the truth and its ``f_sh`` are
printed. The render cost is the CPU time per frame of ``FanRenderer.frame`` for each condition,
as a ratio to the still camera's in the same process (the machine may be shared: the ratio holds,
the milliseconds do not).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

# the project's root before this folder (whose solvers.py would hide the solvers package)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

CONDITIONS = (
    ("still, plain background", {}),
    ("still, checker background", {"background": "checker"}),
    ("shake 1 px RMS (2-8 Hz)", {"shake_rms_px": 1.0, "background": "checker"}),
    ("shake 2 px RMS", {"shake_rms_px": 2.0, "background": "checker"}),
    ("roll 0.5 degree RMS (0.5-5 Hz)", {"roll_rms_deg": 0.5, "background": "checker"}),
    ("roll 1 degree RMS", {"roll_rms_deg": 1.0, "background": "checker"}),
)


def e_vs_truth(csv: Path, truth_dir: Path) -> float:
    """E of the magnitude of ``C1.csv`` against the truth's ``ias_hz`` over the frames both cover."""
    est, truth = pd.read_csv(csv), pd.read_csv(truth_dir / "C1_frames.csv")
    n = min(len(est), len(truth))
    t, ref = truth.t.to_numpy()[:n], truth.ias_hz.to_numpy()[:n]
    return float(np.trapezoid((np.abs(est.ias_hz.to_numpy()[:n]) - ref) ** 2, t) / np.trapezoid(ref ** 2, t))


def render_cpu_s_per_frame(params, seed: int, frames: int = 60) -> float:
    from harness.synth import c1

    render = c1.renderer(params, seed)
    render.frame(0)
    start = time.process_time()
    for j in range(1, 1 + min(frames, params.n_frames - 1)):
        render.frame(j)
    return (time.process_time() - start) / min(frames, params.n_frames - 1)


def main() -> None:
    from harness.synth import c1

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tiny")
    ap.add_argument("--scale", type=float, default=None)
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--solver", default="c1_best")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    solver = importlib.import_module(f"solvers.{args.solver}")
    base = c1.params_for(args.preset, scale=args.scale, duration_s=args.duration_s)
    print(f"{args.solver} on {args.preset} {base.width_px}x{base.height_px}, {base.duration_s:g} s, seed {args.seed}")
    print(f"{'camera':34s} {'E':>9s} {'f_sh found / true':>20s} {'render CPU ratio':>17s}")
    still_cpu = None
    for name, knobs in CONDITIONS:
        params = dataclasses.replace(base, **knobs)
        cpu = render_cpu_s_per_frame(params, args.seed)
        still_cpu = cpu if still_cpu is None else still_cpu
        with tempfile.TemporaryDirectory(prefix="camera-bench-") as tmp:
            tmp = Path(tmp)
            (tmp / "out").mkdir()
            c1.generate(params, seed=args.seed, video_path=tmp / "C1.mp4", truth_dir=tmp)
            solver.solve_c1(tmp / "C1.mp4", tmp / "out")
            e = e_vs_truth(tmp / "out" / "C1.csv", tmp)
            meta = json.loads((tmp / "out" / "C1.json").read_text()) if (tmp / "out" / "C1.json").exists() else {}
        f_sh = meta.get("f_sh_hz")
        found = f"{f_sh:.0f}" if isinstance(f_sh, (int, float)) else "-"
        print(f"{name:34s} {e:9.2e} {found + ' / ' + format(params.f_sh_hz, '.0f'):>20s} {cpu / still_cpu:17.2f}")


if __name__ == "__main__":
    main()
