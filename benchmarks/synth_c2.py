"""Generation time and peak memory of the C2 synthetic video (survishno2019 preset).

Usage::

    python benchmarks/synth_c2.py [--scale 0.5 --scale 1] [--duration-s 50] [--seed 0]

Each scale runs in a fresh child process (so that its peak resident memory,
``ru_maxrss``, is its own), which calls :func:`harness.synth.c2.generate`
into a temporary folder: model integration, rendering, soundtrack, H.264/AAC
encoding and truth files, as ``harness synth`` does for C2. Printed per
scale: frame size, frames, wall time, CPU time (all threads, the encoder's
included), frames per second, peak RSS, video size; and a Markdown table row
for ``docs/benchmarks.md``.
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _child(scale: float, duration_s: float | None, seed: int) -> dict:
    from harness.synth import c2

    p = c2.params_for("survishno2019", scale=scale, duration_s=duration_s)
    with tempfile.TemporaryDirectory(prefix="synth_c2_bench_") as tmp:
        video = Path(tmp) / "C2.mp4"
        wall0, cpu0 = time.perf_counter(), time.process_time()
        c2.generate(p, seed=seed, video_path=video, truth_dir=Path(tmp) / "truth")
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        size_mb = video.stat().st_size / 1e6
    return {"scale": scale, "width": p.width_px, "height": p.height_px, "frames": p.n_frames,
            "duration_s": p.duration_s, "wall_s": wall, "cpu_s": cpu, "fps": p.n_frames / wall,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, "video_mb": size_mb}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scale", type=float, action="append", help="image scale (repeatable; default 0.5 and 1)")
    ap.add_argument("--duration-s", type=float, default=None, help="override the 50 s duration")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_child(args.scale[0], args.duration_s, args.seed)))
        return 0
    rows = []
    for scale in args.scale or [0.5, 1.0]:
        cmd = [sys.executable, __file__, "--child", "--scale", str(scale), "--seed", str(args.seed)]
        if args.duration_s is not None:
            cmd += ["--duration-s", str(args.duration_s)]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=os.environ).stdout
        r = json.loads(out.strip().splitlines()[-1])
        rows.append(r)
        print(f"scale {r['scale']:g}: {r['width']}x{r['height']}, {r['frames']} frames ({r['duration_s']:g} s): "
              f"{r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, {r['fps']:.1f} frames/s, "
              f"peak RSS {r['peak_rss_mb']:.0f} MB, video {r['video_mb']:.1f} MB", flush=True)
    print("\n| scale | frame | frames | wall time | CPU time | frames/s | peak RSS | video |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['scale']:g} | {r['width']}x{r['height']} | {r['frames']} | {r['wall_s']:.1f} s | {r['cpu_s']:.1f} s "
              f"| {r['fps']:.1f} | {r['peak_rss_mb']:.0f} MB | {r['video_mb']:.1f} MB |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
