"""Where ``c2_unfold`` breaks under the C2 conditions: sweep rate, excitation gain, mode gap, beam angle.

Usage::

    python benchmarks/c2_conditions.py [--preset tiny] [--seed 7] [--work DIR] [--only KNOB ...] [--set KNOB=V ...]

For each knob (``docs/synthetic-c2.md``, "Conditions") and each value of its
list, the preset is synthesised with that knob alone changed (cached in
``--work`` by knob and value; ``--set`` changes other knobs of the base),
``c2_unfold`` solves it, and one line prints the errors of the two modes
against the truth (Hz), the ``{S, N}`` of each view and ``f_sh``'s relative
error; a refused video prints its reason. The
breaking point is the first value where a mode is 0.2 Hz off (issue 11's C2
criterion) or the solver refuses; the figures go in ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.errors import HarnessError  # noqa: E402
from harness.synth import c2  # noqa: E402
from solvers import c2_unfold  # noqa: E402

#: The values tried per knob (the preset's own value first where it is one of them).
GRID = {
    "sweep_rate_hz_per_s": (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
    "excitation_gain": (0.02, 0.05, 0.1, 0.25, 1.0, 2.0, 3.0, 4.0),
    "mode_gap_hz": (2.0, 1.0, 0.7, 0.5, 0.35, 0.25, 0.15, 0.1, 0.05),
    "beam_angle_deg": (0.0, 4.0, 8.0, 12.0, 20.0, 30.0, 40.0, 50.0, 60.0, -20.0, -40.0),
}
#: A mode this far from the truth (Hz) is a broken answer (issue 11).
BREAK_HZ = 0.2


def measure(preset: str, seed: int, knob: str, value: float, work: Path, base: dict | None = None) -> dict:
    """Synthesise (cached) and solve one condition; the errors against the truth, or the solver's refusal."""
    base = base or {}
    tag = "".join(f"-{k}-{v:g}" for k, v in sorted(base.items()))
    d = work / f"{preset}-{seed}{tag}-{knob}-{value:g}"
    params = dataclasses.replace(c2.params_for(preset), **{**base, knob: value})
    if not (d / "truth" / "C2_params.json").exists():
        c2.generate(params, seed=seed, video_path=d / "C2.mp4", truth_dir=d / "truth")
    truth = json.loads((d / "truth" / "C2_params.json").read_text())
    try:
        doc, _ = c2_unfold.solve(d / "C2.mp4")
    except HarnessError as exc:
        return {"refused": str(exc).splitlines()[0][:110]}
    err = {v: doc["modes_hz"][v] - truth["modes"][v]["f_hz"] for v in c2.VIEWS}
    return {"err": err, "SN": {v: (doc["views"][v]["S"], doc["views"][v]["N"]) for v in c2.VIEWS},
            "f_sh_rel": doc["shutter_hz"] / truth["f_sh_hz"] - 1.0}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tiny")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--work", type=Path, default=Path("/tmp/c2_conditions"))
    ap.add_argument("--only", nargs="*", choices=sorted(GRID), default=sorted(GRID))
    ap.add_argument("--set", nargs="*", default=[], metavar="KNOB=VALUE", help="other knobs of the base")
    args = ap.parse_args(argv)
    base = {k: float(v) for k, v in (kv.split("=", 1) for kv in args.set)}
    for knob in args.only:
        broken_at = None
        for value in GRID[knob]:
            r = measure(args.preset, args.seed, knob, value, args.work, base)
            if "refused" in r:
                line, broken = f"refused: {r['refused']}", True
            else:
                worst = max(abs(e) for e in r["err"].values())
                sn = " ".join(f"{v} {s:+d},{n}" for v, (s, n) in r["SN"].items())
                line = (f"direct {r['err']['direct']:+.3f} Hz  shadow {r['err']['shadow']:+.3f} Hz  {sn}  "
                        f"f_sh {100 * r['f_sh_rel']:+.2f} %")
                broken = worst > BREAK_HZ
            if broken and broken_at is None:
                broken_at = value
            print(f"{knob:>20} = {value:<6g} {'BROKEN ' if broken else 'ok     '}{line}", flush=True)
        print(f"{knob:>20}: first broken value {broken_at}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
