"""How honest the C1 baselines' self-reported uncertainty is: the 2-sigma coverage of ``ias_sigma_hz``.

Usage::

    python benchmarks/c1_confidence.py                    # tiny preset, the conditions of benchmarks/camera.py
    python benchmarks/c1_confidence.py --preset survishno2019 --scale 0.5 --duration-s 10 \
        --shake 8 --plain --roll 0.5 --videos /tmp/camera-videos

For each camera condition (those of ``benchmarks/camera.py``: by default still, shaken and rolled
over the checker background; ``--shake``/``--roll``/``--plain`` as there, ``--videos DIR`` keeps
and reuses the videos as there) the C1 video is generated, each baseline is run on it in this
process, and against the truth it prints: E, the share of frames whose error lies within 2 ``ias_sigma_hz``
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
from camera import ALL_SOLVERS, conditions, video_dir

# the project's root before this folder (whose solvers.py would hide the solvers package)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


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
    ap.add_argument("--solvers", nargs="+", default=list(ALL_SOLVERS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shake", default=None, help="comma list of shake RMS (px at the output scale)")
    ap.add_argument("--roll", default=None, help="comma list of roll RMS (degrees)")
    ap.add_argument("--plain", action="store_true", help="also each shake on the plain background")
    ap.add_argument("--videos", type=Path, default=None, help="keep (and reuse) the generated videos here")
    args = ap.parse_args()
    base = c1.params_for(args.preset, scale=args.scale, duration_s=args.duration_s)
    print(f"{args.preset} {base.width_px}x{base.height_px}, {base.duration_s:g} s, seed {args.seed}; against the truth")
    print(f"{'camera':32s} {'solver':18s} {'E':>9s} {'2-sigma cover':>13s} {'expected E':>10s} {'E>2% flag':>9s} "
          f"{'f_sh z':>7s}")
    for name, knobs in conditions(args.shake, args.roll, args.plain):
        params = dataclasses.replace(base, **knobs)
        with tempfile.TemporaryDirectory(prefix="confidence-bench-") as tmp:
            tmp = Path(tmp)
            vid = video_dir(params, knobs, args.preset, args.seed, args.videos or tmp)
            for solver in args.solvers:
                out = tmp / solver
                out.mkdir()
                importlib.import_module(f"solvers.{solver}").solve_c1(vid / "C1.mp4", out)
                r = judge(out, vid)
                print(f"{name:32s} {solver:18s} {r['e']:9.2e} {100 * r['cover']:12.1f}% {r['expected_e']:10.2g} "
                      f"{str(r['flag']):>9s} {r['f_sh_z']:+7.2f}", flush=True)


if __name__ == "__main__":
    main()
