"""The new synthetic C1 conditions (long exposure, hand drill, bit-rate cap, lens): where each baseline breaks.

Usage::

    python benchmarks/c1_conditions.py                          # tiny preset, every C1 baseline, docs/benchmarks.md
    python benchmarks/c1_conditions.py --knob exposure_s --values 0.004,0.0333 --solvers c1_best

For each value of each knob (one at a time, the others at the preset's) the C1 video is generated and
every solver run on it in this process; E against the truth is printed (``fail`` and the error when a
solver gives up), with the render CPU per frame as a ratio to the preset's own, same process.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import tempfile
from pathlib import Path

from camera import e_vs_truth, render_cpu_s_per_frame

# the project's root before this folder (whose solvers.py would hide the solvers package)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

AXES = {
    "exposure_s": (0.00025, 0.002, 0.004, 0.008, 1 / 60, 1 / 30),
    "video_bitrate_bps": (20e6, 8e6, 4e6, 2e6),
    "trigger_accel_hz_per_s": (10.0, 25.0, 50.0),
    "motor_ripple_rel": (0.05, 0.2),
    "lens_k1": (-0.1, 0.05, 0.2),
}
SOLVERS = ("c1_best", "c1_frame_to_frame", "c1_recursive", "c1_single_frame")


def main() -> None:
    from harness.synth import c1
    from harness.synth.contest import with_knobs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tiny")
    ap.add_argument("--knob", choices=sorted(AXES), help="one knob only (default: every one)")
    ap.add_argument("--values", help="comma-separated values for --knob")
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    base = c1.params_for(args.preset)
    axes = {args.knob: tuple(float(v) for v in args.values.split(","))} if args.knob and args.values else (
        {args.knob: AXES[args.knob]} if args.knob else AXES)
    names = args.solvers.split(",")
    solvers = {name: importlib.import_module(f"solvers.{name}") for name in names}
    base_cpu = render_cpu_s_per_frame(base, args.seed)
    print(f"{args.preset} {base.width_px}x{base.height_px}, {base.duration_s:g} s, seed {args.seed}; E vs truth")
    print(f"{'knob':24s} {'value':>10s} " + " ".join(f"{n:>18s}" for n in names) + f" {'render CPU':>11s}")
    for knob, values in axes.items():
        for value in values:
            params = with_knobs(base, {knob: value})
            cpu = render_cpu_s_per_frame(params, args.seed, frames=20)
            cells = []
            with tempfile.TemporaryDirectory(prefix="conditions-bench-") as tmp:
                tmp = Path(tmp)
                c1.generate(params, seed=args.seed, video_path=tmp / "C1.mp4", truth_dir=tmp)
                for name, solver in solvers.items():
                    out = tmp / name
                    out.mkdir()
                    try:
                        solver.solve_c1(tmp / "C1.mp4", out)
                        cells.append(f"{e_vs_truth(out / 'C1.csv', tmp):18.2e}")
                    except Exception as exc:  # a solver giving up is a result here
                        cells.append(f"{'fail ' + type(exc).__name__:>18s}")
            print(f"{knob:24s} {value:10.4g} " + " ".join(cells) + f" {cpu / base_cpu:11.2f}", flush=True)


if __name__ == "__main__":
    main()
