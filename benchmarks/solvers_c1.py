"""Speed, peak memory and error of the C1 solvers against the decode-only frame rate of the same video.

Usage::

    python benchmarks/solvers_c1.py                      # survishno2019 synthetic at scale 0.5 (40.5 s)
    python benchmarks/solvers_c1.py --scale 1 --duration-s 10
    python benchmarks/solvers_c1.py --video C1.mp4       # any video (E only if --truth-dir is given)

The synthetic video is generated once into ``--work`` (kept, reused when
present). Then, each in its own process (peak memory: ``VmHWM`` reset at
the child's start, since ``ru_maxrss`` survives fork and exec): decoding only (``harness.io.iter_frames(gray=True)`` over the
whole frame, what a solver could not do faster), and each solver's
``solve_c1`` (module imports are done before the clock starts, as for the
decoder). Printed: wall time, frames per second, the ratio of the
solver's rate to the decode-only rate (the target is >= 0.70), CPU time
and the CPU ratio (decode CPU / solver CPU, all threads: what the ratio
would be on a machine busy with other work), peak RSS, and the paper's E (Sec. 3.5) when the truth is known. The machine
may be shared: the 1-minute load average is printed, and ``--repeat`` keeps
each process's best wall time.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from decode import peak_rss_mb, peak_rss_reset  # noqa: E402  (benchmarks/decode.py: VmHWM reset and read)

SOLVERS = ("c1_frame_to_frame", "c1_recursive", "c1_single_frame", "c1_best")


def _peak_rss_mb(reset: bool) -> float:
    """Peak RSS of this process since ``peak_rss_reset`` (or since its start, from ``ru_maxrss``)."""
    return peak_rss_mb() if reset else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(task: str, video: Path) -> dict:
    """Run one task in this process: ``decode`` or a solver name; wall and CPU time, peak RSS."""
    from harness import io

    reset = peak_rss_reset()

    module = None if task == "decode" else importlib.import_module(f"solvers.{task}")  # imports: not timed
    start = time.perf_counter()
    cpu0 = time.process_time()
    if module is None:
        n = sum(1 for _ in io.iter_frames(video, gray=True))
        out = {}
    else:
        with tempfile.TemporaryDirectory(prefix="c1solve-") as tmp:
            module.solve_c1(video, Path(tmp))
            csv = (Path(tmp) / "C1.csv").read_text().splitlines()[1:]
            meta = json.loads((Path(tmp) / "C1.json").read_text())
        n = len(csv)
        out = {"ias": [float(line.split(",")[1]) for line in csv],
               "f_sh_hz": meta["f_sh_hz"], "scan_direction": meta["scan_direction"], "n_blades": meta["n_blades"],
               "n_holes": meta["n_holes"]}
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu0
    return {"task": task, "frames": n, "time_s": elapsed, "cpu_s": cpu,
            "peak_rss_mb": _peak_rss_mb(reset), "load_1min": os.getloadavg()[0], **out}


def run_child(task: str, video: Path, repeat: int) -> dict:
    best = None
    for _ in range(repeat):
        proc = subprocess.run([sys.executable, __file__, "--child", task, "--video", str(video)],
                              capture_output=True, text=True, check=True)
        res = json.loads(proc.stdout.strip().splitlines()[-1])
        best = res if best is None or res["time_s"] < best["time_s"] else best
    return best


def ensure_video(work: Path, preset: str, scale: float | None, duration_s: float | None, seed: int) -> Path:
    """The synthetic C1 video and its truth in ``work`` (generated if missing)."""
    video = work / "C1.mp4"
    if not video.exists():
        from harness.synth import c1

        params = c1.params_for(preset, scale=scale, duration_s=duration_s)
        work.mkdir(parents=True, exist_ok=True)
        print(f"generating {params.width_px}x{params.height_px} {params.duration_s} s into {work} ...", flush=True)
        c1.generate(params, seed=seed, video_path=video, truth_dir=work / "truth")
    return video


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="survishno2019")
    parser.add_argument("--scale", type=float, default=None, help="default: the preset's (0.5 for survishno2019)")
    parser.add_argument("--duration-s", type=float, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--video", type=Path, help="benchmark this video instead of a synthetic one")
    parser.add_argument("--truth-dir", type=Path, help="truth folder of --video (C1_frames.csv, C1_params.json)")
    parser.add_argument("--work", type=Path, default=None, help="folder of the synthetic video (kept)")
    parser.add_argument("--solver", action="append", choices=SOLVERS, help="repeatable (default: all)")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, args.video)))
        return 0
    if args.video is None:
        if args.scale is None and args.preset == "survishno2019":
            args.scale = 0.5
        tag = f"{args.preset}-s{args.scale or 'preset'}-d{args.duration_s or 'full'}-seed{args.seed}"
        work = args.work or Path(tempfile.gettempdir()) / f"c1bench-{tag}"
        video = ensure_video(work, args.preset, args.scale, args.duration_s, args.seed)
        truth_dir = work / "truth"
    else:
        video, truth_dir = args.video, args.truth_dir
    ref = truth = None
    if truth_dir is not None and (truth_dir / "C1_frames.csv").exists():
        import numpy as np

        ref = np.abs(np.genfromtxt(truth_dir / "C1_frames.csv", delimiter=",", names=True)["ias_hz"])
        truth = json.loads((truth_dir / "C1_params.json").read_text())
    dec = run_child("decode", video, args.repeat)
    dec_fps = dec["frames"] / dec["time_s"]
    print(f"video {video} ({dec['frames']} frames)")
    if truth:  # once, so that each solver's row fits 120 columns
        print(f"truth: f_sh={truth['f_sh_hz']:.0f} {truth['scan_direction']} B={truth['n_blades']} "
              f"holes={truth['n_holes']}")
    print(f"{'task':18s} {'time s':>7s} {'fps':>7s} {'ratio':>6s} {'cpu s':>6s} {'cpu ratio':>9s} {'peak MB':>8s} "
          f"{'load':>5s} {'E %':>9s}  estimates")
    print(f"{'decode (gray)':18s} {dec['time_s']:7.2f} {dec_fps:7.1f} {1:6.2f} {dec['cpu_s']:6.2f} {1:9.2f} "
          f"{dec['peak_rss_mb']:8.1f} {dec['load_1min']:5.1f}")
    for name in args.solver or SOLVERS:
        r = run_child(name, video, args.repeat)
        fps = r["frames"] / r["time_s"]
        e = ""
        if ref is not None:
            import numpy as np

            ias = np.abs(np.asarray(r["ias"]))
            e = f"{np.sum((ias - ref) ** 2) / np.sum(ref ** 2) * 100:9.2e}"
        est = f"f_sh={r['f_sh_hz']:.0f} {r['scan_direction']} B={r['n_blades']} holes={r['n_holes']}"
        print(f"{name:18s} {r['time_s']:7.2f} {fps:7.1f} {fps / dec_fps:6.2f} {r['cpu_s']:6.2f} "
              f"{dec['cpu_s'] / r['cpu_s']:9.2f} {r['peak_rss_mb']:8.1f} {r['load_1min']:5.1f} {e:>9s}  {est}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
