"""Benchmark of the C2 solver ``c2_unfold``: speed against decoding alone, peak memory, accuracy against the truth.

Usage::

    python benchmarks/solvers_c2.py --preset survishno2019 --scale 0.5   # generate (cached in --work), then measure
    python benchmarks/solvers_c2.py --video C2.mp4 [--truth-dir TRUTH_DIR]

Decoding alone (``harness.io.iter_frames(gray=True)`` over every frame) and
the solver (``solve_c2``) each run in a fresh child process, which reports
its wall time, CPU time and peak resident memory (``VmHWM`` reset at the
child's start, since ``ru_maxrss`` survives fork and exec); each runs ``--repeat``
times, alternated, and the best counts (the machine may be shared). The
rates are frames per second of wall time and the ratio is solver rate /
decode rate (target >= 0.7); the CPU ratio (decode CPU / solver CPU) is
printed too, being less sensitive to other load. With a
truth folder (``C2_params.json``), the errors of the modes, of ``f_sh``, and
the ``{S, N}`` and scan direction found are printed too; ``--paper`` adds
the same figures for steps 2-3 exactly as the paper writes them, and for
step 1 with the paper's row of the minimum instead of the darkness centroid.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from decode import peak_rss_mb, peak_rss_reset  # noqa: E402  (benchmarks/decode.py: VmHWM reset and read)


def _child(kind: str, video: str, out: str) -> None:
    sys.path.insert(0, str(ROOT))
    from harness import io
    from solvers import c2_unfold

    if not peak_rss_reset():
        sys.exit("cannot reset the peak RSS (/proc/self/clear_refs): the figure would include the parent's")
    t0, c0 = time.perf_counter(), time.process_time()
    if kind == "decode":
        n = sum(1 for _ in io.iter_frames(video, gray=True))
    else:
        c2_unfold.solve_c2(Path(video), Path(out))
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    if kind != "decode":
        n = io.probe(video).n_frames
    rss_mb = peak_rss_mb()
    print(json.dumps({"frames": n, "s": dt, "cpu_s": cpu, "peak_rss_mb": rss_mb}))


def _run(kind: str, video: Path, out: Path) -> dict:
    cmd = [sys.executable, __file__, "--child", kind, str(video), str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode:
        sys.exit(f"{kind} failed:\n{res.stderr}")
    return json.loads(res.stdout.splitlines()[-1])


def landscape(params):
    """The preset's scene on a landscape frame: width and height swapped, the geometry and ``f_sh`` recomputed
    for it (the scan still lasts the same fraction of a frame period, the beam still lies along the rows)."""
    from harness.synth import c2

    w, h = params.height_px, params.width_px
    return dataclasses.replace(params, width_px=w, height_px=h, f_sh_hz=params.f_sh_hz * w / params.width_px,
                               **c2.PRESETS[params.preset].geometry(params.scale, w, h))


def _generate(preset: str, scale: float | None, duration_s: float | None, seed: int, workdir: Path,
              shape: str = "portrait", storage: str = "upright") -> Path:
    sys.path.insert(0, str(ROOT))
    from harness.conventions import sensor_rotation_deg
    from harness.synth import c2

    params = c2.params_for(preset, scale=scale, duration_s=duration_s)
    if shape == "landscape":
        params = landscape(params)
    if storage == "sensor":
        params = dataclasses.replace(params, stored_rotation_deg=sensor_rotation_deg(params.scan_direction))
    d = workdir / (f"{preset}_s{params.scale:g}_d{params.duration_s:g}_seed{seed}"
                   + ("" if shape == "portrait" else f"_{params.width_px}x{params.height_px}")
                   + ("" if storage == "upright" else f"_{storage}"))
    if not (d / "C2.mp4").exists() or not (d / "truth" / "C2_params.json").exists():
        print(f"generating {d} ...", file=sys.stderr)
        c2.generate(params, seed=seed, video_path=d / "C2.mp4", truth_dir=d / "truth")
    return d


def _paper_comparison(video: Path, tr: dict) -> None:
    """Steps 2-3 as the paper writes them, on the solver's centroids and on the paper's row of the minimum."""
    sys.path.insert(0, str(ROOT))
    from solvers import c2_unfold

    for position in ("centroid", "argmin"):
        views, info, _, _ = c2_unfold.read_views(video, position=position)
        for paper in (True, False):
            res = c2_unfold.analyse(views, info.fps_hz, paper=paper)
            errs = ", ".join(f"{v} {res['modes_hz'][v] - tr['modes'][v]['f_hz']:+.3f} Hz "
                             f"(S={res['views'][v]['S']} N={res['views'][v]['N']})" for v in ("direct", "shadow"))
            label = f"{'paper' if paper else 'solver'} steps 2-3, {position:8s}"
            print(f"{label} modes {errs}; f_sh error {100 * (res['shutter_hz'] / tr['f_sh_hz'] - 1):+.2f} %, "
                  f"direction {res['scan_direction']}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--video", type=Path)
    ap.add_argument("--truth-dir", type=Path, help="truth folder of --video (C2_params.json)")
    ap.add_argument("--preset", default="survishno2019")
    ap.add_argument("--scale", type=float, default=None, help="default: the preset's (0.5 for survishno2019)")
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--shape", choices=("portrait", "landscape"), default="portrait",
                    help="landscape: the preset's scene on a frame of its height x width (e.g. 960x540 at scale 0.5)")
    ap.add_argument("--storage", choices=("upright", "sensor"), default="upright",
                    help="sensor: the file stores the sensor's frames and a display rotation")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each (the best counts)")
    ap.add_argument("--paper", action="store_true", help="also run steps 2-3 exactly as the paper (for comparison)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/harness-bench-c2"), help="folder of the synthetic video (kept)")
    args = ap.parse_args(argv)
    if args.child:
        _child(*args.child)
        return 0
    if args.scale is None and args.preset == "survishno2019":
        args.scale = 0.5
    if args.video is None:
        d = _generate(args.preset, args.scale, args.duration_s, args.seed, args.work, args.shape, args.storage)
        video, truth = d / "C2.mp4", d / "truth"
    else:
        video, truth = args.video, args.truth_dir
    out = args.work / "out"
    runs = {"decode": [], "solve": []}
    for _ in range(args.repeat):  # alternated, the best of each: the machine may be shared
        for kind in runs:
            runs[kind].append(_run(kind, video, out))
    dec, sol = (min(runs[k], key=lambda r: r["s"]) for k in ("decode", "solve"))
    cpu_dec, cpu_sol = (min(r["cpu_s"] for r in runs[k]) for k in ("decode", "solve"))
    r_dec, r_sol = dec["frames"] / dec["s"], sol["frames"] / sol["s"]
    print(f"video            {video} ({dec['frames']} frames), best of {args.repeat}")
    print(f"decode only      {r_dec:8.1f} frames/s  ({dec['s']:.2f} s wall, {cpu_dec:.2f} s CPU, "
          f"peak RSS {dec['peak_rss_mb']:.0f} MB)")
    print(f"c2_unfold        {r_sol:8.1f} frames/s  ({sol['s']:.2f} s wall, {cpu_sol:.2f} s CPU, "
          f"peak RSS {sol['peak_rss_mb']:.0f} MB)")
    print(f"ratio            {r_sol / r_dec:8.2f} wall, {cpu_dec / cpu_sol:.2f} CPU  (target >= 0.70)")
    doc = json.loads((out / "C2.json").read_text())
    if truth is not None and (truth / "C2_params.json").exists():
        tr = json.loads((truth / "C2_params.json").read_text())
        for v in ("direct", "shadow"):
            f_true = tr["modes"][v]["f_hz"]
            vd = doc["views"][v]
            print(f"{v:7s} mode      {doc['modes_hz'][v]:.3f} Hz, error {doc['modes_hz'][v] - f_true:+.3f} Hz "
                  f"(paper's envelope peak {vd['peak_hz']:.3f}, error {vd['peak_hz'] - f_true:+.3f}); "
                  f"S={vd['S']} N={vd['N']} rho={vd['rho']:.4f}")
        err = doc["shutter_hz"] / tr["f_sh_hz"] - 1
        print(f"f_sh             {doc['shutter_hz']:.1f} Hz (true {tr['f_sh_hz']:.1f}), error {100 * err:+.2f} %")
        print(f"scan direction   {doc['scan_direction']} (true {tr['scan_direction']}); per direction:")
        for d, per in doc["direction_scores"].items():  # a line each, within 120 columns
            print(f"  {d} (readout {per['readout_fraction']:.3f}): "
                  + ", ".join(f"{v} S={per[v]['S']} N={per[v]['N']} rho={per[v]['rho']:.4f}"
                              for v in ("direct", "shadow")))
        if args.paper:
            _paper_comparison(video, tr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
