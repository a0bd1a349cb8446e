"""Every baseline solver on every synthetic contest: scored against the exact truth, checked against the targets.

Usage::

    python benchmarks/solvers_matrix.py                                 # the variants at scale 0.5, sandboxed runs
    python benchmarks/solvers_matrix.py --presets ltr60 noisy pal25 survishno2019 survishno2019@1:c2
    python benchmarks/solvers_matrix.py --presets ltr60-tiny --solvers c1_best c2_unfold --direct

A preset item is ``NAME[@SCALE][:CHALLENGES][:DURATION_S]``: ``survishno2019@1:c2`` is the full-resolution
C2 video (1080x1920), ``survishno2019@0.5`` the demo-scale contest, ``survishno2019@1:c1:12`` its
full-resolution C1 video cut to 12 s; without ``@SCALE``, ``--scale`` or else the preset's own scale (0.5,
the demo scale the targets are set on, for the variants; 1 for survishno2019). Each contest is synthesised once into ``--cache``
(``harness synth``'s own :func:`harness.synth.contest.synthesize`; a folder with its ``contest.toml`` is
reused) and every baseline of ``--solvers`` runs on its mute videos through the harness's runner
(:func:`harness.runner.run_all`: the sandbox, or ``--no-sandbox``), or in this process with ``--direct``
(each solver module's ``solve_c1`` / ``solve_c2``). Results are scored against the truth folder by
:func:`harness.evaluate.score_entry` (what ``harness score --contest`` does), and what the solvers report
about the camera (``C1.json``, ``C2.json``: scan direction, ``f_sh``, blade count, ``{S, N}``) is set
beside the truth (``truth/C1_params.json``, ``truth/C2_params.json``). Targets (demo scale):
c1_best E <= 0.5 %, c1_single_frame <= 1.5 %, c1_frame_to_frame and c1_recursive <= 2 %; c2_unfold both modes within
0.2 Hz, ``f_sh`` within 1 %, the right ``{S, N}`` on both views. Results: ``docs/benchmarks.md``,
section "Solvers on every contest"; the contests: ``docs/variants.md``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from harness import evaluate, runner  # noqa: E402
from harness.basis import load_truth  # noqa: E402
from harness.contest import load_contest  # noqa: E402
from harness.submissions import load_team  # noqa: E402
from harness.synth.contest import synthesize  # noqa: E402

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


@dataclass(frozen=True)
class Item:
    """One contest of the matrix: a preset at a scale, some challenges, an optional duration."""

    preset: str
    scale: float | None  # None: the preset's own
    challenges: tuple[str, ...] = ("c1", "c2")
    duration_s: float | None = None

    @classmethod
    def parse(cls, text: str, default_scale: float | None = None) -> "Item":
        """``NAME[@SCALE][:CHALLENGES][:DURATION_S]``, CHALLENGES ``c1``, ``c2`` or ``c1+c2``; without a scale,
        ``default_scale`` (None: the preset's own, 0.5 for the variants)."""
        head, *rest = text.split(":")
        name, _, scale = head.partition("@")
        challenges, duration = ("c1", "c2"), None
        for part in rest:
            if set(part.split("+")) <= {"c1", "c2"}:
                challenges = tuple(sorted(set(part.split("+"))))
            else:
                duration = float(part)
        return cls(name, float(scale) if scale else default_scale, challenges, duration)

    @property
    def label(self) -> str:
        scale = "" if self.scale is None else f"@{self.scale:g}"
        return f"{self.preset}{scale}" + (f" ({self.duration_s:g} s)" if self.duration_s else "")

    def folder(self, cache: Path, seed: int) -> Path:
        dur = f"-{self.duration_s:g}s" if self.duration_s else ""
        scale = "" if self.scale is None else f"-x{self.scale:g}"
        return Path(cache) / f"{self.preset}{scale}{dur}-{'+'.join(self.challenges)}-seed{seed}"


def ensure_contest(item: Item, cache: Path, seed: int = 0, log=None) -> tuple[Path, float | None]:
    """The contest folder of ``item`` in ``cache``, synthesised unless already there; its synthesis time (None if
    reused)."""
    folder = item.folder(cache, seed)
    if (folder / "contest.toml").is_file():
        return folder, None
    log = log or (lambda msg: print(msg, file=sys.stderr))
    log(f"synthesising {item.label} {'+'.join(item.challenges)} into {folder} ...")
    t0 = time.perf_counter()
    synthesize(folder, item.preset, seed=seed, scale=item.scale, duration_s=item.duration_s,
               challenges=item.challenges)
    return folder, time.perf_counter() - t0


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


def _fmt(x, spec: str, none: str = "-") -> str:
    return none if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _sn(sn) -> str:
    return "-" if sn is None or None in sn else f"({sn[0]:+d}, {sn[1]})"


def c1_table(rows: list[tuple[str, dict]]) -> list[list[str]]:
    out = []
    for label, r in rows:
        f_sh = f"{_fmt(r['f_sh_hz'], '.1f')} / {r['true_f_sh_hz']:.1f}"
        if r["f_sh_hz"]:
            f_sh += f" ({100 * (r['f_sh_hz'] / r['true_f_sh_hz'] - 1):+.3f} %)"
        out.append([label, r["solver"], _fmt(None if r["e"] is None else 100 * r["e"], ".2e"),
                    f"{100 * C1_TARGET_E.get(r['solver'], math.nan):g}", f_sh,
                    f"{r['direction'] or '-'} / {r['true_direction']}",
                    f"{_fmt(r['blades'], 'd')}, {_fmt(r['holes'], 'd')} / {r['true_blades']}, {r['true_holes']}",
                    _fmt(r["wall_s"], ".1f"), "PASS" if r["pass"] else f"FAIL: {r['why']}"])
    return out


def c2_table(rows: list[tuple[str, dict]]) -> list[list[str]]:
    out = []
    for label, r in rows:
        err = r["mode_err_hz"] or {}
        sn = r["sn"] or {}
        out.append([label, r["solver"],
                    " / ".join(f"{r['true_modes'][v]:g}" for v in VIEWS),
                    " / ".join(_fmt(err.get(v), "+.3f") for v in VIEWS),
                    f"{_fmt(r['f_sh_hz'], '.1f')} / {r['true_f_sh_hz']:.1f} ({_fmt(None if r['f_sh_rel'] is None else 100 * r['f_sh_rel'], '+.2f')} %)",
                    " ".join(_sn(sn.get(v)) for v in VIEWS) + " / " + " ".join(_sn(r["true_sn"][v]) for v in VIEWS),
                    f"{r['direction'] or '-'} / {r['true_direction']}",
                    _fmt(r["wall_s"], ".1f"), "PASS" if r["pass"] else f"FAIL: {r['why']}"])
    return out


C1_HEADERS = ["contest", "solver", "E %", "target %", "f_sh Hz est / true", "scan est / true",
              "blades, holes est / true", "wall s", "verdict"]
C2_HEADERS = ["contest", "solver", "modes Hz (direct / shadow)", "mode errors Hz", "f_sh Hz est / true (err)",
              "{S, N} est / true", "scan est / true", "wall s", "verdict"]


def main(argv: list[str] | None = None) -> int:
    from tabulate import tabulate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=list(VARIANTS), metavar="ITEM",
                    help="NAME[@SCALE][:CHALLENGES][:DURATION_S] (default: the variants %(default)s)")
    ap.add_argument("--scale", type=float, default=None,
                    help="scale of the items without one (default: the preset's own; 0.5, the demo scale, for the "
                         "variants; survishno2019 is 1)")
    ap.add_argument("--solvers", nargs="+", default=list(DEFAULT_SOLVERS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/harness-matrix"), help="contest and run folders")
    ap.add_argument("--direct", action="store_true", help="call the solvers in this process (no runner)")
    ap.add_argument("--no-sandbox", action="store_true", help="runner without bubblewrap (trusted code only)")
    ap.add_argument("--format", default="github", help="tabulate format (default github)")
    args = ap.parse_args(argv)

    c1_rows, c2_rows, synth_times = [], [], []
    commit = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%h %cI"], capture_output=True,
                            text=True).stdout.strip()
    print(f"harness {commit or '(not a git checkout)'}; seed {args.seed}; runs: "
          f"{'in-process' if args.direct else 'runner, ' + ('no sandbox' if args.no_sandbox else 'sandbox')}\n")
    for text in args.presets:
        item = Item.parse(text, args.scale)
        folder, synth_s = ensure_contest(item, args.cache, args.seed)
        synth_times.append([item.label, "+".join(item.challenges), _fmt(synth_s, ".0f", "cached")])
        runs = run_solvers(folder, list(args.solvers), folder / "runs", direct=args.direct,
                           no_sandbox=args.no_sandbox)
        rows = score_runs(runs, folder / "truth")
        for row in rows:
            (c2_rows if challenge_of(row["solver"]) == "c2" else c1_rows).append((item.label, row))
        print(f"{item.label}: " + ", ".join(f"{r['solver']} {'PASS' if r['pass'] else 'FAIL'}" for r in rows),
              file=sys.stderr)
    print(tabulate(synth_times, ["contest", "challenges", "synthesis s"], tablefmt=args.format))
    if c1_rows:
        print("\nC1 (E against the exact truth; f_sh, scan direction, blades and holes as the solver reports them)\n")
        print(tabulate(c1_table(c1_rows), C1_HEADERS, tablefmt=args.format, disable_numparse=True))
    if c2_rows:
        print("\nC2 (mode errors = estimate - truth; {S, N} per view, direct then shadow)\n")
        print(tabulate(c2_table(c2_rows), C2_HEADERS, tablefmt=args.format, disable_numparse=True))
    rows = [r for _, r in c1_rows + c2_rows]
    print(f"\n{sum(r['pass'] for r in rows)} of {len(rows)} runs meet their targets")
    return 0 if all(r["pass"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
