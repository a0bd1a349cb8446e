"""Benchmark of ``c2_unfold`` with and without the C1 camera: run times against decoding both videos, results.

Usage::

    python benchmarks/solvers_c2_camera.py --contest CONTEST [--repeat 3]
    python benchmarks/solvers_c2_camera.py --preset readout70 [--scale 0.5]   # synthesised into --work (kept)

Each measurement runs in a fresh child process (wall and CPU time), ``--repeat`` times alternated, the best
counting (the machine may be shared): decoding the C2 video alone (every frame, gray), decoding the C1 video
alone (every frame, gray), ``solve_c2`` given the C2 video alone, ``solve_c2`` given the contest's videos
(which estimates the C1 camera from the C1 video's first seconds, :data:`solvers.lib.c1_pipeline.CAMERA_S`),
and that camera estimate alone. The ratios are times over the decoding of both videos. The modes, ``f_sh``,
``{S, N}``, ``f_sh_source`` and ``sn_warning`` of both C2 runs are printed, with their errors when the contest
has a truth folder.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

KINDS = ("decode_c2", "decode_c1", "c2_alone", "c2_with_c1", "camera")


def _child(kind: str, contest: str, out: str) -> None:
    sys.path.insert(0, str(ROOT))
    from harness import io
    from harness.contest import load_contest
    from harness.runner import contest_videos
    from harness.solver_api import ContestVideos
    from solvers import c2_unfold
    from solvers.lib.c1_pipeline import camera

    videos = contest_videos(load_contest(contest), "c2")
    t0, c0 = time.perf_counter(), time.process_time()
    if kind.startswith("decode_"):
        sum(1 for _ in io.iter_frames(videos.video(kind.split("_")[1]), gray=True))
    elif kind == "camera":
        camera(videos.video("c1"))
    else:
        given = videos if kind == "c2_with_c1" else ContestVideos("c2", {"c2": videos.video("c2")})
        c2_unfold.solve_c2(videos.video("c2"), Path(out) / kind, given)
    print(json.dumps({"s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}))


def _run(kind: str, contest: Path, out: Path) -> dict:
    res = subprocess.run([sys.executable, __file__, "--child", kind, str(contest), str(out)], capture_output=True,
                         text=True, check=False)
    if res.returncode:
        sys.exit(f"{kind} failed:\n{res.stderr}")
    return json.loads(res.stdout.splitlines()[-1])


def _result(doc: dict, truth: dict | None) -> str:
    parts = []
    for v in ("direct", "shadow"):
        f = doc["modes_hz"][v]
        err = f" ({f - truth['modes'][v]['f_hz']:+.3f})" if truth else ""
        parts.append(f"{v} {f:.3f}{err} Hz {{{doc['views'][v]['S']:+d}, {doc['views'][v]['N']}}}")
    err = f" ({100 * (doc['shutter_hz'] / truth['f_sh_hz'] - 1):+.2f} %)" if truth else ""
    parts.append(f"f_sh {doc['shutter_hz']:.1f}{err} Hz {doc['scan_direction']}")
    parts.append(f"source {doc['f_sh_source']}, warning {'yes' if doc.get('sn_warning') else 'no'}")
    return "; ".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--contest", type=Path, help="a contest folder with C1 and C2 (default: synthesise --preset)")
    ap.add_argument("--preset", default="readout70")
    ap.add_argument("--scale", type=float, default=None)
    ap.add_argument("--repeat", type=int, default=3, help="runs of each (the best counts)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/harness-bench-c2-camera"), help="outputs (kept)")
    args = ap.parse_args(argv)
    if args.child:
        _child(*args.child)
        return 0
    contest = args.contest
    if contest is None:
        sys.path.insert(0, str(ROOT))
        from harness.synth.contest import synthesize

        contest = args.work / f"{args.preset}_s{args.scale}"
        if not (contest / "contest.toml").exists():
            print(f"generating {contest} ...", file=sys.stderr)
            synthesize(contest, args.preset, scale=args.scale)
    out = args.work / "out"
    runs: dict[str, list[dict]] = {k: [] for k in KINDS}
    for _ in range(args.repeat):  # alternated, the best of each: the machine may be shared
        for kind in KINDS:
            runs[kind].append(_run(kind, contest, out))
    best = {k: min(r["s"] for r in runs[k]) for k in KINDS}
    cpu = {k: min(r["cpu_s"] for r in runs[k]) for k in KINDS}
    decode = best["decode_c2"] + best["decode_c1"]
    print(f"contest          {contest}, best of {args.repeat}")
    print(f"{'':16s} {'wall s':>8s} {'CPU s':>8s} {'/ decode both':>14s}")
    for kind in KINDS:
        print(f"{kind:16s} {best[kind]:8.2f} {cpu[kind]:8.2f} {best[kind] / decode:14.2f}")
    print(f"{'decode both':16s} {decode:8.2f} {cpu['decode_c2'] + cpu['decode_c1']:8.2f} {1.0:14.2f}")
    print(f"with / without C1 {best['c2_with_c1'] / best['c2_alone']:7.2f} wall, "
          f"{cpu['c2_with_c1'] / cpu['c2_alone']:.2f} CPU")
    tp = contest / "truth" / "C2_params.json"
    truth = json.loads(tp.read_text()) if tp.exists() else None
    for kind in ("c2_alone", "c2_with_c1"):
        print(f"{kind:16s} {_result(json.loads((out / kind / 'C2.json').read_text()), truth)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
