"""``harness contest new DIR --c1 VIDEO [--c2 VIDEO] ...``: a contest folder from the phone's videos.

Writes ``contest.toml`` (the frame rate and timestamps measured, the values
given or defaulted, each one's source in a comment), ``videos/`` (the
originals and their bit-exact mute copies) and the references, then prints
what ``harness demo`` prints of a contest and the references' lines. The
work: :func:`harness.api.new_contest`; the steps for the SURVISHNO 2019 files
and for one's own: ``docs/real-contest.md``.
"""

from __future__ import annotations

import argparse
import math
import sys

HELP = "make a contest folder from phone videos (contest new DIR --c1 VIDEO [--c2 VIDEO] ...)"

#: Options that declare a ``contest.toml`` key (:attr:`harness.challenges.Challenge.config_keys`).
DECLARING_OPTIONS = {"marks": "zebra_marks", "modes": "modes_hz"}


def _modes_arg(text: str) -> dict[str, float]:
    """``direct=58.6,shadow=55`` -> ``{"direct": 58.6, "shadow": 55.0}`` (positive frequencies, Hz)."""
    modes = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        try:
            hz = float(value)
        except ValueError:
            hz = math.nan
        if not sep or not key.strip() or not (math.isfinite(hz) and hz > 0):
            raise argparse.ArgumentTypeError(f"--modes takes NAME=HZ pairs with positive frequencies, e.g. "
                                             f"direct=58.6,shadow=55.0, not {text!r}")
        modes[key.strip()] = hz
    return modes


def _marks_arg(text: str) -> int:
    try:
        marks = int(text)
    except ValueError:
        marks = 0
    if marks < 2:
        raise argparse.ArgumentTypeError(f"--marks takes the zebra tape's number of marks (>= 2), not {text!r}")
    return marks


def _lag_arg(text: str) -> float:
    try:
        lag = float(text)
    except ValueError:
        lag = math.nan
    if not math.isfinite(lag):
        raise argparse.ArgumentTypeError(f"--audio-lag-ms takes a number of ms, not {text!r}")
    return lag


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from harness import challenges
    from harness.references.compute import with_references

    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    sub.required = True
    new = sub.add_parser("new", help="write a contest folder from each challenge's video, with its references",
                         description="Write DIR/contest.toml, DIR/videos/ (originals and mute copies) and "
                                     "DIR/references/ from the phone's videos (docs/real-contest.md).")
    new.add_argument("dir", metavar="DIR", help="the contest folder to write (new or empty, or see --force)")
    for name in with_references():
        label = challenges.get(name).label
        new.add_argument(f"--{name}", metavar="VIDEO",
                         help=f"the {label} video as the phone wrote it, with its soundtrack (mp4 or mov)")
    new.add_argument("--marks", type=_marks_arg, metavar="N", help="the zebra tape's marks (default 36, the SURVISHNO tape)")
    new.add_argument("--audio-lag-ms", type=_lag_arg, metavar="MS",
                     help="audio lag, ms: the reference at video time t is read at audio time t + lag "
                          "(default 0; SURVISHNO 2019: 127)")
    new.add_argument("--modes", type=_modes_arg, metavar="direct=HZ,shadow=HZ",
                     help="the beam's declared resonance frequencies, when known")
    new.add_argument("--name", help="the contest's name (default: DIR's name)")
    new.add_argument("--force", action="store_true",
                     help="replace what an earlier `contest new` wrote in DIR (contest.toml, videos/C1*, "
                          "videos/C2*, references/), keeping everything else")
    new.add_argument("--no-references", action="store_true", help="do not compute the references")


def run(args: argparse.Namespace) -> int:
    from harness import api
    from harness.commands.references import summary_line
    from harness.commands.synth import print_summary
    from harness.references.compute import with_references

    videos = {name: getattr(args, name) for name in with_references() if getattr(args, name, None)}
    made = api.new_contest(args.dir, videos, declared={key: getattr(args, opt)
                                                       for opt, key in DECLARING_OPTIONS.items()},
                           audio_lag_ms=args.audio_lag_ms, name=args.name, force=args.force,
                           references=not args.no_references)
    print_summary(made.root)
    for result in (made.references.results if made.references else ()):
        print(f"  {summary_line(result)}")
    print(f"wrote {made.root}", file=sys.stderr)
    return 0
