"""What the tests hold the baselines to on the synthetic contests, and running them there (no tests here).

The targets of ``docs/benchmarks.md`` (demo scale; the -tiny contests of ``tests/test_variants.py``), the
``{S, N}`` that unfolds a C2 vibration, each baseline run in this process (``direct``) or through the
runner, and a row per run scored against the exact truth with a verdict. The sweep of every baseline
across conditions is ``harness sweep`` (``docs/sweep.md``), which replaced ``benchmarks/solvers_matrix.py``.
"""

from __future__ import annotations

import importlib
import json
import time
from pathlib import Path

from harness import evaluate, runner
from harness.basis import load_truth
from harness.contest import load_contest
from harness.submissions import load_team

#: Largest E (a fraction, as harness.scoring computes it) each C1 baseline must reach (docs/benchmarks.md).
C1_TARGET_E = {"c1_best": 0.005, "c1_single_frame": 0.015, "c1_frame_to_frame": 0.02, "c1_recursive": 0.02}
#: C2 targets: each mode within this many Hz, f_sh within this fraction, and the right {S, N}.
C2_TARGET_MODE_HZ, C2_TARGET_F_SH_REL = 0.2, 0.01
VARIANTS = ("ltr60", "noisy", "pal25")
DEFAULT_SOLVERS = ("c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive", "c2_unfold")
VIEWS = ("direct", "shadow")


def expected_sn(f_hz: float, f_fr_hz: float) -> tuple[int, int]:
    """The ``{S, N}`` that unfolds a vibration at ``f_hz`` filmed at ``f_fr_hz`` (paper Sec. 4.2):
    ``N`` the nearest multiple of the frame rate, ``S`` the sign of ``f - N f_fr`` (-1 when the beam seems to
    move backwards)."""
    n = int(round(f_hz / f_fr_hz))
    return (1 if f_hz > n * f_fr_hz else -1), n


def challenge_of(solver: str) -> str:
    return "c2" if solver.startswith("c2") else "c1"


def run_solvers(contest_dir: Path, solvers: list[str], runs_dir: Path, *, direct: bool = False,
                no_sandbox: bool = False, rerun: bool = True) -> dict[str, dict]:
    """Run each solver on the contest's video of its challenge: ``{solver: {"dir", "status", "reason", "wall_s"}}``.

    ``direct``: import the solver module and call ``solve_c1``/``solve_c2`` in this process (quick, for tests);
    otherwise :func:`harness.runner.run_all` (the sandbox unless ``no_sandbox``).
    """
    contest = load_contest(contest_dir)
    wanted = [s for s in solvers if challenge_of(s) in contest.challenges]
    out: dict[str, dict] = {}
    if direct:
        for name in wanted:
            c = challenge_of(name)
            folder = runner.run_dir(runs_dir, runner.baseline_entry(name), c)
            folder.mkdir(parents=True, exist_ok=True)
            solve = getattr(importlib.import_module(f"solvers.{name}"), f"solve_{c}")
            t0 = time.perf_counter()
            try:
                solve(contest.challenge(c).mute_video, folder)
                status, reason = "ok", ""
            except Exception as exc:  # a failing solver is a row of the table, not the end of the run
                status, reason = "crashed", f"{type(exc).__name__}: {exc}"
            out[name] = {"dir": folder, "status": status, "reason": reason, "wall_s": time.perf_counter() - t0}
        return out
    entries = [runner.baseline_entry(n) for n in wanted]
    for rec in runner.run_all(entries, contest, runs_dir, rerun=rerun, no_sandbox=no_sandbox):
        out[rec.team] = {"dir": Path(rec.out_dir), "status": rec.status, "reason": rec.reason, "wall_s": rec.wall_s}
    return out


def _json(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}


def _score(folder: Path, truth_dir: Path, challenge: str) -> evaluate.TeamScore:
    return next(r for r in evaluate.score_entry(load_team(folder), [load_truth(truth_dir)])
                if r.challenge in (challenge, None))


def c1_row(solver: str, run: dict, truth_dir: Path) -> dict:
    """Scores and estimates of a C1 run against the truth, and its verdict."""
    truth = _json(Path(truth_dir) / "C1_params.json")
    row = {"solver": solver, "true_f_sh_hz": truth["f_sh_hz"], "true_direction": truth["scan_direction"],
           "true_blades": truth["n_blades"], "true_holes": truth["n_holes"], "wall_s": run["wall_s"],
           "e": None, "f_sh_hz": None, "direction": None, "blades": None, "holes": None, "why": ""}
    if run["status"] != "ok":
        row["why"] = f"run {run['status']}: {run['reason']}"[:120]
        return {**row, "pass": False}
    rec = _score(run["dir"], truth_dir, "c1")
    if not rec.ok:
        return {**row, "why": rec.reason[:120], "pass": False}
    meta = _json(Path(run["dir"]) / "C1.json")
    row.update(e=rec.metric("e", "truth"), f_sh_hz=meta.get("f_sh_hz"), direction=meta.get("scan_direction"),
               blades=meta.get("n_blades"), holes=meta.get("n_holes"))
    target = C1_TARGET_E.get(solver)
    row["pass"] = target is not None and row["e"] is not None and row["e"] <= target
    if not row["pass"]:
        row["why"] = f"E {100 * row['e']:.3g} % > {100 * target:g} %" if target else "no target"
    return row


def c2_row(solver: str, run: dict, truth_dir: Path) -> dict:
    """Scores and estimates of a C2 run against the truth, and its verdict."""
    truth = _json(Path(truth_dir) / "C2_params.json")
    f_fr = truth["f_fr_hz"]
    true_modes = {v: truth["modes"][v]["f_hz"] for v in VIEWS}
    row = {"solver": solver, "true_f_sh_hz": truth["f_sh_hz"], "true_direction": truth["scan_direction"],
           "true_modes": true_modes, "true_sn": {v: expected_sn(true_modes[v], f_fr) for v in VIEWS},
           "wall_s": run["wall_s"], "mode_err_hz": None, "f_sh_hz": None, "f_sh_rel": None, "sn": None,
           "direction": None, "why": ""}
    if run["status"] != "ok":
        return {**row, "why": f"run {run['status']}: {run['reason']}"[:120], "pass": False}
    rec = _score(run["dir"], truth_dir, "c2")
    if not rec.ok:
        return {**row, "why": rec.reason[:120], "pass": False}
    doc = _json(Path(run["dir"]) / "C2.json")
    views = doc.get("views", {})
    row.update(mode_err_hz={v: rec.metric(f"{v}_err_hz", "truth") for v in VIEWS},
               f_sh_hz=rec.submitted.get("shutter_hz"), f_sh_rel=rec.metric("shutter_rel_err", "truth"),
               sn={v: (views[v].get("S"), views[v].get("N")) if v in views else None for v in VIEWS},
               direction=doc.get("scan_direction"))
    fails = [f"{v} off by {row['mode_err_hz'][v]:+.3f} Hz" for v in VIEWS
             if not abs(row["mode_err_hz"][v]) <= C2_TARGET_MODE_HZ]
    if row["f_sh_rel"] is None or not abs(row["f_sh_rel"]) <= C2_TARGET_F_SH_REL:
        fails.append("f_sh " + ("missing" if row["f_sh_rel"] is None else f"off by {100 * row['f_sh_rel']:+.2f} %"))
    fails += [f"{v} {{S, N}} {row['sn'][v]} (true {row['true_sn'][v]})" for v in VIEWS
              if row["sn"][v] != row["true_sn"][v]]
    row["pass"], row["why"] = not fails, "; ".join(fails)
    return row


def score_runs(runs: dict[str, dict], truth_dir: Path) -> list[dict]:
    """A row (:func:`c1_row` or :func:`c2_row`) per run."""
    return [(c2_row if challenge_of(s) == "c2" else c1_row)(s, r, truth_dir) for s, r in runs.items()]
