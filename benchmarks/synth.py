"""Time and peak memory of generating the synthetic C1 video (``harness.synth.c1.generate``).

Usage::

    python benchmarks/synth.py                  # scales 0.5 and 1, survishno2019 preset (~40 s of video)
    python benchmarks/synth.py --scale 0.5 --duration-s 10
    python benchmarks/synth.py --command --scale 1     # the whole `harness synth` (both videos, mute copies)

Each generation runs in its own process, which reports its wall time, its CPU
time (all threads: rendering and x264), its peak resident memory
(``ru_maxrss``) and the 1-minute load average at its end (the machine may be
shared: wall time then overstates the cost, CPU time does not).

``--command`` measures what a user runs instead: ``harness synth`` as a
subprocess (both challenges, mute copies, truth), its wall time, and the
peak RSS of that process (``RUSAGE_CHILDREN``: the largest child).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def measure(preset: str, scale: float, duration_s: float | None, seed: int) -> dict:
    """Generate C1 once into a temporary folder; wall time, peak RSS and output size."""
    from harness.synth import c1

    params = c1.params_for(preset, scale=scale, duration_s=duration_s)
    with tempfile.TemporaryDirectory(prefix="c1bench-") as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        c1.generate(params, seed=seed, video_path=tmp / "C1.mp4", truth_dir=tmp / "truth")
        elapsed = time.perf_counter() - start
        size = (tmp / "C1.mp4").stat().st_size
    usage = resource.getrusage(resource.RUSAGE_SELF)
    peak_kib = usage.ru_maxrss  # KiB on Linux
    return {"preset": preset, "scale": scale, "size": f"{params.width_px}x{params.height_px}",
            "frames": params.n_frames, "duration_s": params.n_frames / params.f_fr_hz, "time_s": elapsed,
            "cpu_s": usage.ru_utime + usage.ru_stime, "load_1min": os.getloadavg()[0],
            "peak_rss_mb": peak_kib / 1024, "video_mb": size / 1e6}


def measure_command(preset: str, scale: float, duration_s: float | None, seed: int) -> dict:
    """Run ``harness synth`` into a temporary folder; wall time, CPU time and the peak RSS of the command."""
    with tempfile.TemporaryDirectory(prefix="synthcmd-") as tmp:
        cmd = [sys.executable, "-m", "harness", "synth", str(Path(tmp) / "contest"), "--preset", preset,
               "--scale", str(scale), "--seed", str(seed)] + ([] if duration_s is None else
                                                              ["--duration-s", str(duration_s)])
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
        size = sum(f.stat().st_size for f in (Path(tmp) / "contest" / "videos").iterdir())
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"time_s": elapsed, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_rss_mb": usage.ru_maxrss / 1024,
            "videos_mb": size / 1e6, "load_1min": os.getloadavg()[0]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="survishno2019")
    parser.add_argument("--scale", type=float, action="append", help="repeatable (default 0.5 and 1)")
    parser.add_argument("--duration-s", type=float, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--command", action="store_true", help="measure the whole `harness synth` command")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    scales = args.scale or [0.5, 1.0]
    if args.child and args.command:
        print(json.dumps(measure_command(args.preset, scales[0], args.duration_s, args.seed)))
        return 0
    if args.command:
        for scale in scales:  # one child per scale: RUSAGE_CHILDREN keeps the largest child it ever had
            cmd = [sys.executable, __file__, "--child", "--command", "--preset", args.preset, "--scale", str(scale),
                   "--seed", str(args.seed)] + ([] if args.duration_s is None else
                                               ["--duration-s", str(args.duration_s)])
            r = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1])
            print(f"harness synth --preset {args.preset} --scale {scale:g}"
                  f"{'' if args.duration_s is None else f' --duration-s {args.duration_s:g}'}: "
                  f"{r['time_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, peak RSS {r['peak_rss_mb']:.0f} MB, "
                  f"videos {r['videos_mb']:.1f} MB, load {r['load_1min']:.1f}", flush=True)
        return 0
    if args.child:
        print(json.dumps(measure(args.preset, scales[0], args.duration_s, args.seed)))
        return 0
    print(f"{'preset':14s} {'scale':>5s} {'size':>10s} {'frames':>6s} {'video s':>7s} {'time s':>7s} "
          f"{'fps':>6s} {'cpu s':>6s} {'peak MB':>8s} {'mp4 MB':>7s} {'load':>5s}")
    for scale in scales:
        cmd = [sys.executable, __file__, "--child", "--preset", args.preset, "--scale", str(scale),
               "--seed", str(args.seed)] + ([] if args.duration_s is None else ["--duration-s", str(args.duration_s)])
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        print(f"{r['preset']:14s} {r['scale']:5.2f} {r['size']:>10s} {r['frames']:6d} {r['duration_s']:7.1f} "
              f"{r['time_s']:7.1f} {r['frames'] / r['time_s']:6.1f} {r['cpu_s']:6.1f} {r['peak_rss_mb']:8.0f} "
              f"{r['video_mb']:7.1f} {r['load_1min']:5.1f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
