"""Benchmark: the whole work of ``harness score`` for 200 teams on both challenges (60 s C1, 50 s C2 at 30 fps).

Times each stage: loading and validating every file and all metrics against a
reference and a truth (with the lag diagnostic), then the outputs as the
command writes them: leaderboards, scores.json, Table 2 and the report (Fig. 8,
Fig. 13, the overview of every team, per-team plots for the best
``harness.report.DEFAULT_TEAM_PLOTS`` of each challenge), and what it prints.
The target is under 5 s for all of it, plus the bootstrap of every score
(:func:`harness.uncertainty.assess`, its own target of 5 s: 200 teams x 1000
resamples x 1800 frames, timed first alone on the bare arrays). Then the command
itself, end to end in a fresh process (imports included), on the same files.
``--all-plots`` also times a report with one plot per team, for comparison.

    python benchmarks/score.py [--teams 200] [--all-plots] [--keep DIR]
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

import numpy as np

from harness import bootstrap, report
from harness.basis import Basis
from harness.challenges.c1 import C1Known
from harness.challenges.c2 import C2Known
from harness.evaluate import score_submissions
from harness.results import console_summary, write_results
from harness.uncertainty import assess

TARGET_S = 5.0
#: The bootstrap's own target: 200 teams x 1000 resamples x 1800 frames.
BOOTSTRAP_TARGET_S = 5.0
F_FR = 30.0


def make(root: Path, n_teams: int, seed: int = 0) -> tuple[Basis, Basis]:
    """Reference, truth and ``n_teams`` team folders (C1.csv, C2.json, C2.csv each) under ``root``."""
    rng = np.random.default_rng(seed)
    t1, t2 = np.arange(1800) / F_FR, np.arange(1500) / F_FR
    ias = 10 + 5 * np.sin(np.pi * t1 / 60) ** 2 + 0.5 * np.sin(2 * np.pi * 1.3 * t1)
    f = 53 + 7 * t2 / 50
    modes = {"direct": 58.6, "shadow": 55.0}
    truth = Basis("truth", {"c1": C1Known(t1, ias), "c2": C2Known({"t_s": t2, "f_hz": f}, modes, 35100.0)},
                  source="synthetic")
    ref = Basis("reference", {"c1": C1Known(t1, ias + rng.normal(0, 0.05, t1.size)),
                              "c2": C2Known({"t_s": t2, "f_hz": f + rng.normal(0, 0.02, t2.size)}, modes)},
                source="synthetic")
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


def write_bases(root: Path, ref: Basis, truth: Basis) -> tuple[Path, Path]:
    """The same bases as files: ``root/references/`` and a synthetic contest ``root/contest/`` with its truth."""
    def csv(path: Path, cols: dict) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        names = list(cols)
        path.write_text(",".join(names) + "\n" + "\n".join(",".join(f"{v:.9g}" for v in row)
                                                         for row in zip(*cols.values())) + "\n")

    refs, contest = root / "references", root / "contest"
    r1, r2, t1, t2 = ref.get("c1"), ref.get("c2"), truth.get("c1"), truth.get("c2")
    csv(refs / "C1_ias.csv", {"t": r1.t_s, "ias_hz": r1.ias_hz})
    csv(refs / "C2_shaker.csv", {"t": r2.track["t_s"], "f_hz": r2.track["f_hz"]})
    (refs / "C2_modes.json").write_text(json.dumps(r2.modes))
    csv(contest / "truth" / "C1_frames.csv", {"t": t1.t_s, "ias_hz": t1.ias_hz})
    csv(contest / "truth" / "C2_frames.csv", {"t": t2.track["t_s"], "f_hz": t2.track["f_hz"]})
    (contest / "truth" / "C2_params.json").write_text(json.dumps(
        {"f_sh_hz": t2.shutter_hz, "modes": {m: {"f_hz": f} for m, f in t2.modes.items()}}))
    (contest / "contest.toml").write_text(
        '[contest]\nname = "bench"\nsynthetic = true\n\n[c1]\nvideo = "videos/C1.mp4"\nf_fr_hz = 30.0\n\n'
        '[c2]\nvideo = "videos/C2.mp4"\nf_fr_hz = 30.0\n\n[truth]\ndir = "truth"\n')
    return refs, contest


def _stage(name: str, t0: float, c0: float) -> tuple[float, float]:
    t, c = time.perf_counter(), time.process_time()
    print(f"{name}: {t - t0:.2f} s wall, {c - c0:.2f} s CPU")
    return t, c


def time_bootstrap(n_teams: int, samples: int = 1000, n_frames: int = 1800) -> float:
    """The bootstrap alone on bare arrays: block length, resamples, every team's E, ranks, P(A < B), groups; wall s.

    Also times, for a ratio in this process, the same resamples drawn as index arrays and gathered frame by frame
    (``num[:, idx].sum()``), the way a loop-free but matrix-free bootstrap would.
    """
    rng = np.random.default_rng(0)
    err = np.cumsum(rng.normal(size=(n_teams, n_frames)), axis=1) * 0.01 + rng.normal(size=(n_teams, n_frames))
    num, den = err ** 2, np.ones(n_frames)
    t0, c0 = time.perf_counter(), time.process_time()
    block = bootstrap.block_frames(num, 1 / F_FR)
    counts = bootstrap.block_counts(n_frames, block, samples, np.random.default_rng(1))
    e = bootstrap.ratio(counts, num, den)
    lo_hi = bootstrap.percentile_interval(e)
    ranks = bootstrap.rank_summary(bootstrap.ranks(e))
    p = bootstrap.p_better(e)
    groups = bootstrap.groups(np.argsort(num.sum(axis=1)), p)
    t1, c1 = _stage(f"bootstrap alone: {n_teams} teams x {samples} resamples x {n_frames} frames (block {block} "
                    f"frames; E, interval, ranks, P(A < B), {groups.max()} groups)", t0, c0)
    assert lo_hi.shape == (2, n_teams) and ranks["frequency"].shape == (n_teams, n_teams)
    idx = rng.integers(0, n_frames, size=(samples // 10, n_frames))
    t2 = time.perf_counter()
    gathered = num[:, idx].sum(axis=2) / n_frames  # a tenth of the resamples, gathered
    per = (time.perf_counter() - t2) * 10
    print(f"  for comparison, the E of every resample by gathering frames: {per:.2f} s (extrapolated from "
          f"{samples // 10}); counts and one matrix product: {(t1 - t0):.2f} s for everything "
          f"(ratio {per / max(t1 - t0, 1e-9):.1f}x, shape {gathered.shape})")
    ok = t1 - t0 < BOOTSTRAP_TARGET_S
    print(f"bootstrap alone: {t1 - t0:.2f} s wall, {c1 - c0:.2f} s CPU (target < {BOOTSTRAP_TARGET_S:g} s): "
          f"{'OK' if ok else 'TOO SLOW'}")
    return t1 - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--teams", type=int, default=200)
    p.add_argument("--all-plots", action="store_true", help="also time a report with one plot per team")
    p.add_argument("--keep", type=Path, default=None, help="write the team folders and results here")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        subs = root / "submissions"
        ref, truth = make(subs, args.teams)
        refs_dir, contest_dir = write_bases(root, ref, truth)
        print(f"teams: {args.teams}, C1 1800 frames, C2 1500 frames + track, per-team plots for the "
              f"{report.DEFAULT_TEAM_PLOTS} best of each challenge; load average {os.getloadavg()[0]:.1f} "
              f"on {os.cpu_count()} cores")
        boot_ok = time_bootstrap(args.teams) < BOOTSTRAP_TARGET_S
        t0, c0 = time.perf_counter(), time.process_time()
        records = score_submissions([subs], ref, truth)
        t1, c1 = _stage(f"load + score ({len(records)} records, reference and truth, lag diagnostic)", t0, c0)
        assessment = assess(records, [ref, truth])
        tb, cb = _stage("bootstrap of every score against both bases (intervals, ranks, groups)", t1, c1)
        paths = write_results(records, [ref, truth], root / "results", with_report=False, assessment=assessment)
        t2, c2 = _stage("leaderboards, scores.json, Table 2 written", tb, cb)
        paths = write_results(records, [ref, truth], root / "results", assessment=assessment)
        text = console_summary(records, paths, assessment=assessment)
        t3, c3 = _stage(f"the same with report.html ({paths['report.html'].stat().st_size / 1e6:.1f} MB) "
                        f"and the printed summary ({len(text)} chars)", t2, c2)
        total, cpu = (t1 - t0) + (t3 - t2), (c1 - c0) + (c3 - c2)
        ok = total < TARGET_S and boot_ok and tb - t1 < BOOTSTRAP_TARGET_S
        print(f"harness score work total (score + leaderboards + Table 2 + report): {total:.2f} s wall, {cpu:.2f} s "
              f"CPU (target < {TARGET_S:g} s), plus the bootstrap {tb - t1:.2f} s wall, {cb - c1:.2f} s CPU "
              f"(target < {BOOTSTRAP_TARGET_S:g} s): {'OK' if ok else 'TOO SLOW'}")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t4 = time.perf_counter()
        run = subprocess.run([sys.executable, "-m", "harness", "score", str(subs), "--references", str(refs_dir),
                              "--contest", str(contest_dir), "--no-baselines", "--runs", str(root / "runs"),
                              "--out", str(root / "results-cli")], capture_output=True, text=True, check=False)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        child_cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        if run.returncode != 0:
            print(run.stderr, file=sys.stderr)
            return 1
        print(f"`harness score` end to end in a new process (imports included): {time.perf_counter() - t4:.2f} s "
              f"wall, {child_cpu:.2f} s CPU")
        if args.all_plots:
            t5, c5 = time.perf_counter(), time.process_time()
            html_all = report.build_html(records, [ref, truth], team_plots=len(records))
            _stage(f"for comparison, report.html alone with one plot per team ({len(records)}, "
                   f"{len(html_all) / 1e6:.1f} MB)", t5, c5)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
