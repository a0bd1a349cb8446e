"""The hand-held camera of the synthetic C1 video: what it does to the C1 baselines, and what it costs to render.

Usage::

    python benchmarks/camera.py                       # tiny preset, c1_best, the conditions of docs/benchmarks.md
    python benchmarks/camera.py --preset survishno2019 --scale 0.5 --duration-s 10 --solver c1_frame_to_frame
    python benchmarks/camera.py --preset survishno2019 --scale 0.5 --duration-s 10 --solver all \\
        --shake 0,2,4,8 --roll 0.5 --videos /tmp/camera-videos

For each camera condition (still, shaken, rolled; plain or checker background) the C1 video is
generated, each solver is run on it in this process, and its E against the truth and its ``f_sh``
(and its error) are printed. ``--shake``/``--roll`` replace the default conditions by those RMS
values (px at the output scale, degrees; checker background); ``--plain`` adds each shake on the
plain background. ``--videos DIR`` keeps the generated videos there and reuses them on the next
run (same preset, scale, duration and seed: the same video). The render cost is the CPU time per
frame of ``FanRenderer.frame`` for each condition, as a ratio to the still camera's in the same
process (the machine may be shared: the ratio holds, the milliseconds do not); not measured with
``--videos``.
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
#: The C1 baselines ``--solver all`` runs.
ALL_SOLVERS = ("c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive")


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


def conditions(shake: str | None, roll: str | None, plain: bool) -> tuple:
    """The default conditions, or those of the ``--shake``/``--roll`` lists (checker background)."""
    if shake is None and roll is None:
        return CONDITIONS
    out = []
    for s in [float(v) for v in (shake or "").split(",") if v]:
        if plain:
            out.append((f"shake {s:g} px RMS, plain", {"shake_rms_px": s}))
        out.append((f"shake {s:g} px RMS, checker", {"shake_rms_px": s, "background": "checker"}))
    for r in [float(v) for v in (roll or "").split(",") if v]:
        out.append((f"roll {r:g} degree RMS, checker", {"roll_rms_deg": r, "background": "checker"}))
    return tuple(out)


def video_dir(params, knobs: dict, preset: str, seed: int, videos: Path) -> Path:
    """The folder under ``videos`` holding the C1 video (``C1.mp4``) and truth of ``params``, generated if absent.

    Named by the preset, width, duration, seed and the condition's ``knobs``, so that a kept video is
    reused only for the same parameters.
    """
    from harness.synth import c1

    key = "_".join(f"{k}-{v}" for k, v in sorted(knobs.items())) or "still"
    out = videos / f"{preset}-{params.width_px}-{params.duration_s:g}s-seed{seed}" / key
    out.mkdir(parents=True, exist_ok=True)
    if not (out / "C1.mp4").exists():
        c1.generate(params, seed=seed, video_path=out / "C1.mp4", truth_dir=out)
    return out


def main() -> None:
    from harness.synth import c1

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tiny")
    ap.add_argument("--scale", type=float, default=None)
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--solver", default="c1_best", help="a C1 solver, a comma list, or 'all'")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shake", default=None, help="comma list of shake RMS (px at the output scale)")
    ap.add_argument("--roll", default=None, help="comma list of roll RMS (degrees)")
    ap.add_argument("--plain", action="store_true", help="also each shake on the plain background")
    ap.add_argument("--videos", type=Path, default=None, help="keep (and reuse) the generated videos here")
    args = ap.parse_args()
    names = ALL_SOLVERS if args.solver == "all" else tuple(args.solver.split(","))
    solvers = {n: importlib.import_module(f"solvers.{n}") for n in names}
    base = c1.params_for(args.preset, scale=args.scale, duration_s=args.duration_s)
    print(f"{','.join(names)} on {args.preset} {base.width_px}x{base.height_px}, {base.duration_s:g} s, "
          f"seed {args.seed}")
    print(f"{'camera':34s} {'solver':18s} {'E':>9s} {'f_sh found / true':>20s} {'f_sh err %':>10s} "
          f"{'render CPU ratio':>17s}")
    still_cpu = None
    for name, knobs in conditions(args.shake, args.roll, args.plain):
        params = dataclasses.replace(base, **knobs)
        ratio = "-"
        if args.videos is None:
            cpu = render_cpu_s_per_frame(params, args.seed)
            still_cpu = cpu if still_cpu is None else still_cpu
            ratio = f"{cpu / still_cpu:.2f}"
        with tempfile.TemporaryDirectory(prefix="camera-bench-") as tmp:
            tmp = Path(tmp)
            vid_dir = video_dir(params, knobs, args.preset, args.seed, args.videos or tmp)
            for sname, solver in solvers.items():
                out = tmp / f"out-{sname}"
                out.mkdir()
                solver.solve_c1(vid_dir / "C1.mp4", out)
                e = e_vs_truth(out / "C1.csv", vid_dir)
                meta = json.loads((out / "C1.json").read_text()) if (out / "C1.json").exists() else {}
                f_sh = meta.get("f_sh_hz")
                found = f"{f_sh:.0f}" if isinstance(f_sh, (int, float)) else "-"
                err = f"{100 * (f_sh / params.f_sh_hz - 1):+.3f}" if isinstance(f_sh, (int, float)) else "-"
                print(f"{name:34s} {sname:18s} {e:9.2e} {found + ' / ' + format(params.f_sh_hz, '.0f'):>20s} "
                      f"{err:>10s} {ratio:>17s}", flush=True)


if __name__ == "__main__":
    main()
