"""Benchmark: score 200 teams on both challenges (a 60 s C1 video and a 50 s C2 video at 30 fps).

Prints the time of each stage; the target is under 5 s for the scoring (loading
and validating every file, all metrics against reference and truth, the lag
diagnostic, leaderboards, scores.json and Table 2). The report is timed apart,
with and without the per-team plots.

    python benchmarks/score.py [--teams 200] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from harness import leaderboard, report, table2
from harness.basis import Basis
from harness.evaluate import score_submissions
from harness.results import write_results

F_FR = 30.0


def make(root: Path, n_teams: int, seed: int = 0) -> tuple[Basis, Basis]:
    """Reference, truth and ``n_teams`` team folders (C1.csv, C2.json, C2.csv each) under ``root``."""
    rng = np.random.default_rng(seed)
    t1, t2 = np.arange(1800) / F_FR, np.arange(1500) / F_FR
    ias = 10 + 5 * np.sin(np.pi * t1 / 60) ** 2 + 0.5 * np.sin(2 * np.pi * 1.3 * t1)
    f = 53 + 7 * t2 / 50
    modes = {"direct": 58.6, "shadow": 55.0}
    truth = Basis("truth", c1={"t_s": t1, "ias_hz": ias}, c2_track={"t_s": t2, "f_hz": f}, c2_modes=modes,
                  shutter_hz=35100.0, source="synthetic")
    ref = Basis("reference", c1={"t_s": t1, "ias_hz": ias + rng.normal(0, 0.05, t1.size)},
                c2_track={"t_s": t2, "f_hz": f + rng.normal(0, 0.02, t2.size)}, c2_modes=modes, source="synthetic")
    view = np.where(t2 < 25, "direct", "shadow")
    for k in range(n_teams):
        d = root / f"team{k:03d}"
        d.mkdir(parents=True)
        scale = 10 ** rng.uniform(-3, 0)
        v = -(ias * (1 + scale * rng.normal()) + scale * 5 * rng.normal(size=t1.size))
        (d / "C1.csv").write_text("t,ias_hz\n" + "\n".join(f"{a:.6f},{b:.6f}" for a, b in zip(t1, v)) + "\n")
        (d / "C2.json").write_text(json.dumps({"modes_hz": {m: x * (1 + 0.02 * rng.normal()) for m, x in modes.items()},
                                               "shutter_hz": 35100 * (1 + 0.01 * rng.normal())}))
        g = f + rng.normal(0, 0.3, t2.size)
        (d / "C2.csv").write_text("t,f_hz,view\n" + "\n".join(f"{a:.6f},{b:.5f},{c}" for a, b, c in zip(t2, g, view))
                                  + "\n")
    return ref, truth


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--teams", type=int, default=200)
    p.add_argument("--keep", type=Path, default=None, help="write the team folders and results here")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        subs, out = root / "submissions", root / "results"
        ref, truth = make(subs, args.teams)
        c0, t0 = time.process_time(), time.perf_counter()
        records = score_submissions([subs], ref, truth)
        t1 = time.perf_counter()
        write_results(records, [ref, truth], out, with_report=False)
        text = leaderboard.render(records) + table2.render(table2.from_records([r.to_json() for r in records]))
        t2, c2 = time.perf_counter(), time.process_time()
        html_figs = report.build_html(records, [ref, truth], team_plots=0)
        t3 = time.perf_counter()
        html_all = report.build_html(records, [ref, truth])
        t4 = time.perf_counter()
    n_ok = sum(r.ok for r in records)
    scoring_s = t2 - t0
    print(f"teams: {args.teams}, records: {len(records)} ({n_ok} ok), C1 1800 frames, C2 1500 frames + track")
    print(f"load + score (reference and truth, lag diagnostic): {t1 - t0:.2f} s")
    print(f"leaderboards, scores.json, Table 2 written and rendered: {t2 - t1:.2f} s ({len(text)} chars)")
    print(f"scoring total: {scoring_s:.2f} s wall, {c2 - c0:.2f} s CPU (target < 5 s): "
          f"{'OK' if scoring_s < 5 else 'TOO SLOW'}")
    print(f"report, leaderboards + Fig. 8 + Fig. 13 only: {t3 - t2:.2f} s ({len(html_figs) / 1e6:.1f} MB)")
    print(f"report with {len(records)} per-team plots: {t4 - t3:.2f} s ({len(html_all) / 1e6:.1f} MB)")
    return 0 if scoring_s < 5 else 1


if __name__ == "__main__":
    sys.exit(main())
