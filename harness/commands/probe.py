"""``harness probe VIDEO [--json]``: what a video holds (frames, exact rate, size, codecs, audio streams)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from harness.io import VideoInfo

HELP = "describe a video: frames, fps, resolution, duration, codecs and audio streams"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare ``VIDEO`` and ``--json``."""
    parser.add_argument("video", metavar="VIDEO", help="the video file to describe")
    parser.add_argument("--json", action="store_true", help="print a JSON object instead of a table")


def as_json(info: VideoInfo) -> dict:
    """``info`` as JSON-ready data (the exact frame rate as the string ``"30000/1001"``)."""
    data = asdict(info)
    data["fps"] = f"{info.fps.numerator}/{info.fps.denominator}"
    data["audio"] = [asdict(a) for a in info.audio]
    return data


def as_table(info: VideoInfo) -> str:
    """``info`` as a small two-column table, one line per field and per audio stream."""
    rows = [
        ("file", info.path),
        ("frames", str(info.n_frames)),
        ("fps", f"{info.fps_hz:.6g} ({info.fps.numerator}/{info.fps.denominator})"),
        ("resolution", f"{info.width}x{info.height}"),
        ("duration", f"{info.duration_s:.3f} s"),
        ("video codec", info.codec),
        ("rotation", f"{info.rotation_deg} deg" + (f" (stored {info.coded_width}x{info.coded_height}; frames are read "
                                                    f"upright, as displayed)" if info.rotation_deg else "")),
    ]
    for a in info.audio:
        duration = "" if a.duration_s is None else f", {a.duration_s:.3f} s"
        rows.append((f"audio {a.index}", f"{a.codec}, {a.rate_hz} Hz, {a.channels} ch{duration}"))
    if not info.audio:
        rows.append(("audio", "none"))
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def run(args: argparse.Namespace) -> int:
    """Print the description of ``args.video``; a missing or unreadable file is a HarnessError (exit 2)."""
    from harness.io import probe  # here: the command line imports every command to build its parser

    info = probe(args.video)
    print(json.dumps(as_json(info), indent=2) if args.json else as_table(info))
    return 0
