"""Sandbox overhead per run: the same command run directly and through the sandbox, and a whole runner run.

    python benchmarks/sandbox.py [--repeat N]

Prints a Markdown table (median and 90th percentile of N runs, seconds):

- ``true``: ``/usr/bin/true`` directly vs. :func:`harness.sandbox.execute` (bwrap + cgroup + rlimits);
- ``python``: ``python -c pass`` the same two ways;
- ``solver``: a trivial solver module, ``python -m harness.solver_api`` directly vs.
  :func:`harness.runner.run_one` (hashing, staging, sandbox, checks, run.json, rename), cache off.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness import runner, sandbox  # noqa: E402
from harness.sandbox import Limits, View  # noqa: E402

SOLVER = 'def solve_c1(video, out_dir):\n    (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")\n'


def timed(fn, repeat: int) -> list[float]:
    fn()  # warm-up (page cache, probe)
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=20)
    args = p.parse_args()
    ok, why = sandbox.bwrap_status()
    if not ok:
        print(f"bubblewrap unavailable: {why}", file=sys.stderr)
        return 1
    limits = Limits(wall_s=30)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "out").mkdir()
        view = View(rw=((str(tmp / "out"), "/out"),), cwd="/tmp", env={"PATH": "/usr/bin:/bin"})

        def boxed(argv):
            def go():
                o = sandbox.execute(argv, view, limits, stdout_path=tmp / "o",
                                    stderr_path=tmp / "e", watch_dir=tmp / "out")
                assert o.verdict is None and o.exit_code == 0, o
                go.enforcement = o.enforcement
            return go

        def direct(argv):
            return lambda: subprocess.run(argv, check=True, stdin=subprocess.DEVNULL, capture_output=True)

        team = tmp / "team"
        team.mkdir()
        (team / "solver.py").write_text(SOLVER)
        video = tmp / "video.mp4"
        video.write_bytes(b"\0" * 1000)
        (tmp / "direct-out").mkdir()
        entry = runner.submission_entry(team)

        def whole_run():
            r = runner.run_one(entry, "c1", video, tmp / "runs" / "c1", limits, rerun=True)
            assert r.status == "ok", r

        py = [sys.executable, "-c", "pass"]
        wrap = [sys.executable, "-m", "harness.solver_api", str(team / "solver.py"), "--challenge", "c1",
                "--video", str(video), "--out", str(tmp / "direct-out")]
        box_true = boxed(["/usr/bin/true"])
        rows = [("true", direct(["/usr/bin/true"]), box_true),
                ("python -c pass", direct(py), boxed(py)),
                ("trivial solver (whole run)", direct(wrap), whole_run)]
        print(f"sandbox overhead, {args.repeat} runs each (seconds; enforcement: ", end="")
        box_true()
        print(f"{box_true.enforcement})\n")
        print("| command | direct median | sandboxed median | sandboxed p90 | overhead (median) |")
        print("| --- | --- | --- | --- | --- |")
        for name, d, b in rows:
            td, tb = timed(d, args.repeat), timed(b, args.repeat)
            md, mb = statistics.median(td), statistics.median(tb)
            p90 = sorted(tb)[int(0.9 * (len(tb) - 1))]
            print(f"| {name} | {md:.3f} | {mb:.3f} | {p90:.3f} | {mb - md:+.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
