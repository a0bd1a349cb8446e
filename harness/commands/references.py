"""``harness references``: the reference signals computed from a contest video's soundtrack.

Forms::

    harness references CONTEST_DIR [-o DIR]                 # parameters from contest.toml
    harness references c1 VIDEO_OR_WAV --marks 36 --audio-lag-ms 127 [--fps 30] -o DIR
    harness references c2 VIDEO_OR_WAV --audio-lag-ms 127 [--fps 30] -o DIR

``--audio-lag-ms auto --candidates A.csv [B.csv ...]`` estimates the lag that
minimises those solver outputs' E over +/-500 ms (``--lag-search-ms``). In the
contest form each output goes to the challenge its header names (``t,ias_hz``:
C1, ``t,f_hz``: C2); a challenge without one keeps its configured lag. An
estimate on the search edge, or less certain than 50 ms, stops the command.
Method: ``docs/references.md``; the computation: :func:`harness.api.compute_references`.
"""

from __future__ import annotations

import argparse
import math
import sys

from harness import challenges

HELP = "compute the C1 (zebra-tape IAS) and C2 (shaker frequency) references from a soundtrack"


def _lag_arg(text: str):
    if text == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--audio-lag-ms takes a number of ms or 'auto', not {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from harness.references import INTERPOLATIONS, MARKS_MODELS, compute

    parser.add_argument("target", help="a contest folder, or a challenge ('c1' / 'c2') followed by a video or audio file")
    parser.add_argument("source", nargs="?", help="video (with its soundtrack) or WAV/FLAC file, for c1 / c2")
    parser.add_argument("-o", "--out", help="output folder (default: CONTEST_DIR/references, or ./references)")
    parser.add_argument("--marks", type=int, help="c1: marks on the zebra tape (contest: zebra_marks)")
    parser.add_argument("--audio-lag-ms", type=_lag_arg,
                        help="audio lag in ms (reference at video time t read at audio time t + lag), or 'auto'")
    parser.add_argument("--fps", type=float, help="frame rate; required for an audio file")
    parser.add_argument("--candidates", nargs="+", default=[], metavar="CSV",
                        help="solver outputs (t,ias_hz for C1, t,f_hz for C2) for --audio-lag-ms auto")
    parser.add_argument("--lag-search-ms", type=float, default=500.0,
                        help="--audio-lag-ms auto searches +/- this (default 500 ms)")
    parser.add_argument("--marks-model", choices=MARKS_MODELS, default="auto",
                        help="which tape-geometry errors are corrected (default auto; docs/references.md)")
    parser.add_argument("--interp", choices=INTERPOLATIONS, default="pchip",
                        help="angle interpolation between edges (default pchip)")
    parser.add_argument("--still-gap-s", type=float, default=0.25,
                        help="an edge gap longer than this is a still rotor (default 0.25 s)")
    parser.add_argument("--only", choices=compute.with_references(), help="contest form: compute one challenge only")


def _with_uncertainty_ms(value_s: float, sigma_s: float) -> tuple[str, int]:
    """``"128.47 +/- 0.50"`` (ms): the uncertainty to two significant digits, the value to the same decimals."""
    sigma_ms = sigma_s * 1e3
    decimals = max(0, 1 - math.floor(math.log10(sigma_ms))) if sigma_ms > 0 else 1
    return f"{value_s * 1e3:.{decimals}f} ms +/- {sigma_ms:.{decimals}f} ms", decimals


def summary_line(result) -> str:
    """The line ``harness references`` prints for one challenge's reference: what it holds and its lag."""
    m = result.meta
    lag = m["lag"]
    lag_txt = f"lag {m['audio_lag_s'] * 1e3:.1f} ms"
    if lag.get("source") == "auto":
        text, decimals = _with_uncertainty_ms(m["audio_lag_s"], lag["sigma_s"])
        lag_txt = f"lag {text} (auto"
        if "configured_lag_s" in lag:
            lag_txt += (f"; configured {lag['configured_lag_s'] * 1e3:.1f} ms, "
                        f"difference {lag['difference_s'] * 1e3:+.{decimals}f} ms")
        lag_txt += ")"
    elif lag.get("note"):
        lag_txt += f" ({lag['note']})"
    return f"{challenges.get(result.name).reference_summary(m)}, {lag_txt}"


def run(args: argparse.Namespace) -> int:
    from harness import api
    from harness.references import compute

    options = api.ReferenceOptions(marks=args.marks, marks_model=args.marks_model, interp=args.interp,
                                   still_gap_s=args.still_gap_s)
    given = {"audio_lag_ms": args.audio_lag_ms, "fps": args.fps, "candidates": args.candidates,
             "lag_search_ms": args.lag_search_ms, "out_dir": args.out, "options": options}
    if args.target in compute.with_references():
        refs = api.compute_reference(args.target, args.source, **given)
    else:
        refs = api.compute_references(args.target, only=args.only, **given)
    for r in refs.results:
        print(summary_line(r))
    print(f"wrote {refs.out_dir}", file=sys.stderr)
    return 0
