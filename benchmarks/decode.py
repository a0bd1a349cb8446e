"""Decode-only throughput of harness.io.iter_frames against OpenCV, and its peak memory.

Usage::

    python benchmarks/decode.py [--width 1920 --height 1080 --frames 150] [--video FILE] [--repeat 2]

Writes a synthetic phone-like video with :func:`harness.io.write_video` (a
smooth moving pattern with sensor-like noise, H.264 crf 18, 30 fps), or
takes ``--video``, then times, for each way of reading it, a loop that only
decodes (nothing is done with the images):

- ``pyav decode only``: PyAV frames, no conversion (the floor of the others);
- ``iter_frames gray``: the luma plane, no colour conversion;
- ``iter_frames gray+crop``: the same, a centred crop of a third of each side;
- ``iter_frames rgb``: RGB24 images;
- ``cv2.VideoCapture``: OpenCV's reader (BGR images), the peer.

It prints frames per second (best of ``--repeat`` rounds in which the loops
take turns) and the ratio of each to the OpenCV figure; the CPU time per
frame (all threads; a fairer comparison when other jobs share the machine)
and OpenCV's CPU time divided by it; and the peak resident memory during each loop (Linux: the
peak is reset before each loop through /proc/self/clear_refs), against the
size of the whole video decoded.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import av
import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness import io  # noqa: E402


def phone_like_frames(n_frames: int, height: int, width: int, seed: int = 0):
    """A rotating-fan-like pattern with noise: compresses like a real scene, not like pure noise."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    r = np.hypot(x - width / 2, y - height / 2)
    a = np.arctan2(y - height / 2, x - width / 2)
    for j in range(n_frames):
        blades = 0.5 + 0.5 * np.sin(5 * (a - 0.2 * j)) * (r < height * 0.45)
        base = 60 + 150 * blades + 20 * np.sin(x / 40 + j / 10)
        noise = rng.normal(0, 3, (height, width)).astype(np.float32)
        g = base + noise
        yield np.clip(np.stack([g * 0.9, g, g * 0.8 + 20], axis=-1), 0, 255).astype(np.uint8)


def peak_rss_reset() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def peak_rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def loop_pyav(path):
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        s.thread_type = "AUTO"
        return sum(1 for _ in c.decode(s))


def loop_iter_frames(path, **kw):
    return sum(1 for _ in io.iter_frames(path, **kw))


def loop_cv2(path):
    cap = cv2.VideoCapture(str(path))
    n = 0
    while True:
        ok, _ = cap.read()
        if not ok:
            break
        n += 1
    cap.release()
    return n


def measure(loops: dict, repeat: int) -> dict[str, tuple[float, float, int]]:
    """Best frames/s of ``repeat`` rounds (the loops taking turns, so that a busy machine hurts all alike),
    the peak RSS during any run of a loop (MB) and its frame count."""
    results = {name: (0.0, float("inf"), 0.0, 0) for name in loops}
    for _ in range(repeat):
        for name, loop in loops.items():
            peak_rss_reset()
            cpu0, t0 = cpu_s(), time.perf_counter()
            n = loop()
            fps, cpu_ms = n / (time.perf_counter() - t0), (cpu_s() - cpu0) / n * 1e3
            best, best_cpu, peak, _ = results[name]
            results[name] = (max(best, fps), min(best_cpu, cpu_ms), max(peak, peak_rss_mb()), n)
    return results


def cpu_s() -> float:
    """CPU time of this process, all threads (the decoders' too), user + system, in s."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def write(path: Path, args) -> None:
    t0 = time.perf_counter()
    io.write_video(path, phone_like_frames(args.frames, args.height, args.width), 30, preset=args.preset)
    print(f"wrote {path}: {time.perf_counter() - t0:.1f} s (x264 preset {args.preset})")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--video", type=Path, help="benchmark this video instead of writing one")
    parser.add_argument("--preset", default="medium", help="x264 preset of the written video")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--write", type=Path, metavar="FILE", help="only write the video to FILE and stop")
    args = parser.parse_args(argv)
    if args.write:
        write(args.write, args)
        return 0

    tmp = tempfile.TemporaryDirectory()
    if args.video is None:
        # Written by a child process, so that the encoder's memory does not count in this one's.
        path = Path(tmp.name) / "bench.mp4"
        subprocess.run([sys.executable, __file__, "--write", str(path), "--width", str(args.width), "--height",
                        str(args.height), "--frames", str(args.frames), "--preset", args.preset], check=True)
    else:
        path = args.video
    info = io.probe(path)
    mbit_s = path.stat().st_size * 8 / info.duration_s / 1e6
    print(f"video: {info.width}x{info.height}, {info.n_frames} frames, {info.fps} fps, {info.codec}, "
          f"{mbit_s:.1f} Mbit/s; decoded whole: {info.n_frames * info.width * info.height * 3 / 2**20:.0f} MB RGB, "
          f"{info.n_frames * info.width * info.height / 2**20:.0f} MB gray")
    w, h = info.width // 3, info.height // 3
    crop = (info.width // 3, info.height // 3, w, h)
    loops = {
        "pyav decode only": lambda: loop_pyav(path),
        "iter_frames gray": lambda: loop_iter_frames(path, gray=True),
        f"iter_frames gray+crop {w}x{h}": lambda: loop_iter_frames(path, gray=True, crop=crop),
        "iter_frames rgb": lambda: loop_iter_frames(path),
        "cv2.VideoCapture (bgr)": lambda: loop_cv2(path),
    }
    print(f"RSS before the loops: {rss_mb():.0f} MB; peak reset per loop: {peak_rss_reset()}")
    results = measure(loops, args.repeat)
    ref = results["cv2.VideoCapture (bgr)"][0]
    width = max(map(len, results))
    ref_cpu = results["cv2.VideoCapture (bgr)"][1]
    print(f"{'reader':<{width}}  {'frames/s':>8}  {'vs cv2':>6}  {'CPU ms/frame':>12}  {'vs cv2':>6}  "
          f"{'peak RSS MB':>11}")
    for name, (fps, cpu_ms, peak, n) in results.items():
        assert n == info.n_frames, (name, n)
        print(f"{name:<{width}}  {fps:8.1f}  {fps / ref:6.2f}  {cpu_ms:12.1f}  {ref_cpu / cpu_ms:6.2f}  {peak:11.0f}")
    print(f"load average (1, 5, 15 min): {' '.join(Path('/proc/loadavg').read_text().split()[:3])}")
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
