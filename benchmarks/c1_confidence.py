"""How honest the C1 baselines' self-reported uncertainty is: the 2-sigma coverage of ``ias_sigma_hz``.

Usage::

    python benchmarks/c1_confidence.py                    # tiny preset, the conditions of docs/benchmarks.md
    python benchmarks/c1_confidence.py --preset survishno2019 --scale 0.5 --duration-s 6 --conditions 0 1

For each camera condition (still; shaken by 1, 2 and 3 px RMS and rolled by 0.5 degree RMS, over
the checker background) the C1 video is generated, each baseline is run on it in this process,
and against the truth it prints: E, the share of frames whose error lies within 2 ``ias_sigma_hz``
(:func:`harness.scoring.coverage`; 90-99 % is the target), the solver's ``expected_e`` and
``expect_e_above_2pct`` flag, and the z-score of its f_sh.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

# the project's root before this folder (whose solvers.py would hide the solvers package)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

CONDITIONS = (
    ("still", {}),
    ("shake 1 px RMS (2-8 Hz)", {"shake_rms_px": 1.0, "background": "checker"}),
    ("shake 2 px RMS", {"shake_rms_px": 2.0, "background": "checker"}),
    ("shake 3 px RMS", {"shake_rms_px": 3.0, "background": "checker"}),
    ("roll 0.5 degree RMS (0.5-5 Hz)", {"roll_rms_deg": 0.5, "background": "checker"}),
)
SOLVERS = ("c1_best", "c1_recursive", "c1_single_frame", "c1_frame_to_frame")


def judge(out: Path, truth_dir: Path) -> dict:
    """E, 2-sigma coverage, the solver's expected E and flag, and its f_sh z-score against the truth."""
    from harness import scoring
    from harness.challenges.c1 import load_c1

    est = load_c1(out / "C1.csv")
    truth = np.genfromtxt(truth_dir / "C1_frames.csv", delimiter=",", names=True)
    params = json.loads((truth_dir / "C1_params.json").read_text())
    meta = json.loads((out / "C1.json").read_text())
    n = min(est["t_s"].size, truth.size)
    ref = truth["ias_hz"][:n]
    err = np.abs(est["ias_hz"][:n]) - ref
    w = scoring.trapezoid_weights(truth["t"][:n])
    return {"e": scoring.e_score(ref, np.abs(est["ias_hz"][:n]), w),
            "cover": scoring.coverage(err, est["ias_sigma_hz"][:n]),
            "expected_e": meta["expected_e"], "flag": meta["expect_e_above_2pct"],
            "f_sh_z": scoring.z_score(meta["f_sh_hz"], params["f_sh_hz"], meta["f_sh_sigma_hz"])}


def main() -> None:
    from harness.synth import c1

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tiny")
    ap.add_argument("--scale", type=float, default=None)
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--conditions", type=int, nargs="+", default=None,
                    help="indices of the conditions to run (0 still, 1-3 shake 1-3 px, 4 roll); default all")
    args = ap.parse_args()
    base = c1.params_for(args.preset, scale=args.scale, duration_s=args.duration_s)
    print(f"{args.preset} {base.width_px}x{base.height_px}, {base.duration_s:g} s, seed {args.seed}; against the truth")
    print(f"{'camera':32s} {'solver':18s} {'E':>9s} {'2-sigma cover':>13s} {'expected E':>10s} {'E>2% flag':>9s} "
          f"{'f_sh z':>7s}")
    for k, (name, knobs) in enumerate(CONDITIONS):
        if args.conditions is not None and k not in args.conditions:
            continue
        params = dataclasses.replace(base, **knobs)
        with tempfile.TemporaryDirectory(prefix="confidence-bench-") as tmp:
            tmp = Path(tmp)
            c1.generate(params, seed=args.seed, video_path=tmp / "C1.mp4", truth_dir=tmp)
            for solver in args.solvers:
                out = tmp / solver
                out.mkdir()
                importlib.import_module(f"solvers.{solver}").solve_c1(tmp / "C1.mp4", out)
                r = judge(out, tmp)
                print(f"{name:32s} {solver:18s} {r['e']:9.2e} {100 * r['cover']:12.1f}% {r['expected_e']:10.2g} "
                      f"{str(r['flag']):>9s} {r['f_sh_z']:+7.2f}", flush=True)


if __name__ == "__main__":
    main()
