"""Every baseline solver against the decode-only frame rate of its own video, at one or more scales.

Usage::

    python benchmarks/solvers.py                          # C1 and C2, survishno2019 synthetic, scale 0.5
    python benchmarks/solvers.py --scale 0.5 --scale 1    # both scales the solver issue asks for
    python benchmarks/solvers.py --challenge c2 --scale 1 --duration-s 20 --repeat 3
    python benchmarks/solvers.py --preset all --duration-s 10   # every synthetic preset, each at its own scale
    python benchmarks/solvers.py --contest DIR            # the videos of a contest folder (E if it has a truth)

The single entry point of the solver benchmarks: for each scale it runs
``benchmarks/solvers_c1.py`` (``c1_frame_to_frame``, ``c1_recursive``, ``c1_single_frame``,
``c1_best``) and ``benchmarks/solvers_c2.py`` (``c2_unfold``) with the same
preset, duration, seed and repeat count, and prints their tables one after
the other (``--preset`` repeatable, or ``all``: every preset of
``harness.synth.contest.PRESETS``, one after the other). Without ``--scale``, each
preset runs at its own default scale (0.5 for survishno2019). Each of them decodes the same synthetic video alone
(``harness.io.iter_frames(gray=True)``) and runs each solver, each in a
fresh child process, and prints both frame rates, their ratio (solver /
decode, target >= 0.70), the CPU ratio, the peak RSS and the errors against
the truth. The synthetic videos are generated once per scale into
``--work`` and reused. To benchmark a given video, call the per-challenge
scripts with ``--video`` (and ``--truth-dir``), or name a contest folder with
``--contest``: its mute videos (``contest.toml``'s ``mute_video``) and, when it
has one, its truth folder, instead of the synthetic videos.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import solvers_c1  # noqa: E402
import solvers_c2  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--challenge", choices=("c1", "c2", "both"), default="both")
    ap.add_argument("--preset", action="append",
                    help="repeatable, or 'all' (every synthetic preset); default: survishno2019")
    ap.add_argument("--scale", type=float, action="append",
                    help="repeatable (default: each preset's own, 0.5 for survishno2019)")
    ap.add_argument("--duration-s", type=float, default=None, help="shorter synthetic videos (default: the preset's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each process (the best wall time counts)")
    ap.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "harness-bench-solvers",
                    help="folder of the synthetic videos (kept and reused)")
    ap.add_argument("--contest", type=Path, help="benchmark the videos of this contest folder instead")
    args = ap.parse_args(argv)
    if args.contest is not None:
        if args.preset or args.scale or args.duration_s is not None:
            ap.error("--contest takes its videos as they are: no --preset, --scale or --duration-s with it")
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from harness.errors import HarnessError

        try:
            run_contest(args)
        except HarnessError as err:  # no contest there, or not the challenge asked for: one line, exit 2
            print(f"{ap.prog}: error: {err.one_line()}", file=sys.stderr)
            return 2
        return 0
    presets = args.preset or ["survishno2019"]
    if "all" in presets:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from harness.synth.contest import PRESETS
        presets = list(PRESETS)
    for preset in presets:
        for scale in args.scale or [None]:
            run(args, preset, scale)
    return 0


def run(args: argparse.Namespace, preset: str, scale: float | None) -> None:
    """Both tables (or one, ``--challenge``) for one preset at one scale (None: the preset's own)."""
    common = ["--preset", preset, "--seed", str(args.seed), "--repeat", str(args.repeat)]
    if scale is not None:
        common += ["--scale", f"{scale:g}"]
    if args.duration_s is not None:
        common += ["--duration-s", f"{args.duration_s:g}"]
    shown = "its own scale" if scale is None else f"scale {scale:g}"
    tag = f"{preset}-s{'preset' if scale is None else f'{scale:g}'}-d{args.duration_s or 'full'}-seed{args.seed}"
    if args.challenge in ("c1", "both"):
        print(f"== C1, {preset}, {shown}", flush=True)
        solvers_c1.main(common + ["--work", str(args.work / f"c1-{tag}")])
    if args.challenge in ("c2", "both"):
        print(f"== C2, {preset}, {shown}", flush=True)
        solvers_c2.main(common + ["--work", str(args.work / "c2")])


def run_contest(args: argparse.Namespace) -> None:
    """Both tables (or one, ``--challenge``) on the mute videos of the contest folder ``args.contest``."""
    from harness.contest import load_contest

    contest = load_contest(args.contest)
    for name, script in (("c1", solvers_c1), ("c2", solvers_c2)):
        if args.challenge not in (name, "both") or (args.challenge == "both" and name not in contest.challenges):
            continue  # "both" takes the challenges the contest has; one asked for by name must be there
        argv = ["--video", str(contest.challenge(name).mute_video), "--repeat", str(args.repeat)]
        if contest.truth_dir is not None:
            argv += ["--truth-dir", str(contest.truth_dir)]
        print(f"== {name.upper()}, contest {args.contest}", flush=True)
        script.main(argv)


if __name__ == "__main__":
    sys.exit(main())
