"""The decode-only entrant: a program run as entrants are that decodes the video and does nothing else.

A sweep's ``fps`` is a sandboxed run's frames per second: the sandbox's and the interpreter's start, the
imports, the decoding, the solver's work and its writing all count. The floor to compare it with is a run
of the same kind that only decodes: this module, run by :func:`harness.runner.run_one` in the same
sandbox, limits and threads as every entrant (command form of the solver contract,
``python -m harness.sweep.decode_only --challenge NAME --video PATH --out DIR --contest-json FILE``).

It decodes every frame of ``--video`` to a gray numpy array through :func:`harness.io.iter_frames`
(the decoder's threads from the run's ``threads`` limit, as the baselines read frames), prints one JSON
line ``{"frames": N}`` and exits 0. It writes no result file, so the runner calls its run
``invalid_output`` (no result to score): a cell takes its wall time when it exited 0 having decoded as
many frames as the video holds (:func:`rate_of`). It is not a baseline (it lives in ``harness/``, not
``solvers/``) and appears in no leaderboard.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: The entry's name, and the folder of a contest's cache its runs are kept in (beside ``runs/``).
NAME = "decode-only"


def decode_all(video: Path) -> int:
    """Decode every frame of ``video`` to a gray image (:func:`harness.io.iter_frames`); the frame count."""
    from harness import io

    n = 0
    for _ in io.iter_frames(video, gray=True):
        n += 1
    return n


def entry():
    """The runner's :class:`harness.runner.Entry` of this program (command form, every challenge).

    Its root, the folder mounted as the run's code, is this package's folder: the cache key covers its
    files (and, as for every run, the harness' source).
    """
    from harness import challenges, runner

    return runner.Entry(NAME, "submission", Path(__file__).resolve().parent, None,
                        (sys.executable, "-m", "harness.sweep.decode_only"), challenges.names(),
                        "decode only", "decode every frame to gray and nothing else", "")


def frames_printed(stdout: str) -> int | None:
    """The frame count the program printed (its last JSON line), None if there is none."""
    for line in reversed(stdout.strip().splitlines()):
        try:
            return int(json.loads(line)["frames"])
        except (ValueError, KeyError, TypeError):
            continue
    return None


def rate_of(exit_code: int | None, wall_s: float | None, stdout: str, n_frames: int) -> tuple[float | None, str]:
    """The decode-only run's frames per second, or None and why not.

    Parameters
    ----------
    exit_code, wall_s
        Of the run (:class:`harness.runner.RunRecord`).
    stdout : str
        What it printed (``stdout.log``).
    n_frames : int
        The video's frame count, as decoded on the worker.
    """
    if exit_code != 0 or not wall_s:
        return None, f"the decode-only run did not finish (exit code {exit_code})"
    decoded = frames_printed(stdout)
    if decoded != n_frames:
        return None, f"the decode-only run decoded {decoded} frames of {n_frames}"
    return n_frames / wall_s, ""


def main(argv: list[str] | None = None) -> int:
    """The command contract's arguments; only ``--video`` is used."""
    p = argparse.ArgumentParser(prog="python -m harness.sweep.decode_only",
                                description="Decode every frame of a video and nothing else (a sweep's floor).")
    p.add_argument("--challenge", required=True)
    p.add_argument("--video", required=True, type=Path)
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--contest-json", type=Path, default=None)
    args = p.parse_args(argv)
    print(json.dumps({"frames": decode_all(args.video)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
