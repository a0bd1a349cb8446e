"""``harness synth OUT_DIR``: write a synthetic contest with exact ground truth."""

from __future__ import annotations

import argparse
import time

from harness import progress
from harness.contest import load_contest
from harness.conventions import STORAGES
from harness.synth.contest import PRESETS, check_options, synthesizable, synthesize

HELP = "write a synthetic SURVISHNO-like contest (videos with soundtracks, mute copies, exact truth)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", metavar="OUT_DIR", help="contest folder to write")
    parser.add_argument("--preset", choices=PRESETS, default="survishno2019")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--scale", type=float, default=None,
                        help="image scale relative to 1080x1920 (default: the preset's; survishno2019 uses 1)")
    parser.add_argument("--duration-s", type=float, default=None, help="override each video's duration")
    parser.add_argument("--challenge", choices=synthesizable(), action="append",
                        help="make only this challenge's video (repeatable; default all)")
    parser.add_argument("--frame-jitter-ms", type=float, default=None,
                        help="RMS wander of the frame timestamps around j / f_fr, ms, as a phone's (default 0)")
    parser.add_argument("--storage", choices=STORAGES, default="upright",
                        help="upright: the frames as shown (the paper's 1080x1920 file); sensor: as a phone writes "
                             "them, landscape sensor frames with a display rotation (the same scene, read upright)")


def check_arguments(args: argparse.Namespace) -> None:
    """Raise HarnessError for a scale, duration, seed or frame jitter the synthesis cannot honour."""
    check_options(scale=args.scale, duration_s=args.duration_s, seed=args.seed,
                  frame_jitter_ms=getattr(args, "frame_jitter_ms", None))


def run(args: argparse.Namespace) -> int:
    check_arguments(args)
    start = time.perf_counter()
    out = synthesize(args.out_dir, args.preset, seed=args.seed, scale=args.scale, duration_s=args.duration_s,
                     challenges=tuple(args.challenge or synthesizable()), storage=args.storage,
                     frame_jitter_s=None if args.frame_jitter_ms is None else args.frame_jitter_ms / 1e3,
                     progress=progress.bar)
    print_summary(out, time.perf_counter() - start)
    return 0


def print_summary(out_dir, elapsed_s: float | None = None) -> None:
    """Print what a contest folder holds: one line per video (frames, fps, size, duration, audio)."""
    from harness import io

    contest = load_contest(out_dir)
    took = f" in {elapsed_s:.1f} s" if elapsed_s is not None else ""
    print(f"contest {contest.name}{took}: {contest.root}")
    for name, spec in contest.challenges.items():
        info = io.probe(spec.video)
        audio = ", ".join(f"{a.codec} {a.rate_hz} Hz x{a.channels}" for a in info.audio) or "no audio"
        modes = ", ".join(f"{k} {v:g}" for k, v in (spec.modes_hz or {}).items())
        known = f"zebra marks {spec.zebra_marks}" if spec.zebra_marks else f"modes {modes or '?'} Hz"
        print(f"  {name}: {spec.video.relative_to(contest.root)}  {info.n_frames} frames  {info.fps_hz:g} fps  "
              f"{info.width}x{info.height}{f' (stored rotated {info.rotation_deg} deg)' if info.rotation_deg else ''}"
              f"  {info.duration_s:.1f} s  {audio}  lag {spec.audio_lag_s * 1e3:g} ms  {known}")
