"""The demo submissions (submissions/demo_*/): real code, run by the real sandbox, failing the way the paper says.

The tiny synthetic contest (seed 0, both challenges) and its references, as ``harness demo --preset tiny`` makes
them: the demo teams go through its ``harness score`` with the baselines, in the sandbox, as a user sees them (the
session's ``tiny_demo``, which tests/test_demo_command.py checks as a whole). The bounds come from measuring the teams
on that contest (docs/demo-submissions.md) with margins, and each one would fail if the team's failure mode went
away.
"""

import importlib.util
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from solvers.lib.c1_stain import still_geometry

ROOT = Path(__file__).resolve().parents[1]
DEMOS = sorted(p for p in (ROOT / "submissions").glob("demo_*") if p.is_dir())


@pytest.fixture(scope="module")
def contest(tiny_contest):
    return tiny_contest


@pytest.fixture(scope="module")
def scored(tiny_demo):
    """The records of the demo teams in scores.json per (team, challenge), and the printed summary."""
    assert tiny_demo.returncode == 0, tiny_demo.stderr[-2000:]   # demo_broken's rejection does not count
    records = json.loads((tiny_demo.dir / "results" / "scores.json").read_text())["records"]
    teams = {demo.name for demo in DEMOS}
    return {(r["team"], r["challenge"]): r for r in records if r["team"] in teams}, tiny_demo.stdout


def test_every_demo_is_labelled_and_documented():
    assert {d.name for d in DEMOS} >= {"demo_no_rolling_shutter", "demo_causal_lowpass", "demo_no_unfold",
                                        "demo_stain_no_rs", "demo_c2_aliased", "demo_broken"}
    for demo in DEMOS:
        team = tomllib.loads((demo / "team.toml").read_text())
        assert team["demo"] is True and team["name"].startswith("Demo: "), demo
        assert team["method"] and team["section"] and team["failure"], demo
        assert (demo / "solver.py").is_file() and (demo / "README.md").is_file(), demo


def _c1(scored, team):
    record = scored[0][(team, "c1")]
    assert record["status"] == "ok", record["reason"]
    return record


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_no_unfold_is_aliased(scored):
    record = _c1(scored, "demo_no_unfold")
    for basis in ("reference", "truth"):
        assert record[basis]["e"] > 0.5              # measured 0.92: speeds folded into [-1.5, 1.5) rev/s
        assert record[basis]["e_at_lag"] > 0.5       # no lag explains it


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_causal_lowpass_is_late(scored):
    record = _c1(scored, "demo_causal_lowpass")
    for basis in ("reference", "truth"):
        assert 0.05 < record[basis]["lag_s"] < 0.15   # measured +92.7 ms (2nd-order Butterworth at 2 Hz)
        assert record[basis]["e_at_lag"] < record[basis]["e"] / 3   # measured 0.057 % vs 0.34 %: the delay is the error
        assert record[basis]["e"] < 0.02


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_no_rolling_shutter_fluctuates(scored):
    record = _c1(scored, "demo_no_rolling_shutter")
    causal = _c1(scored, "demo_causal_lowpass")
    for basis in ("reference", "truth"):
        assert 0.02 < record[basis]["e"] < 0.10      # measured 3.2 % / 3.5 %
        assert record[basis]["e"] > 10 * causal[basis]["e_at_lag"]


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_stain_smallest_step(scored):
    """At the tiny contest's 9 rev/s the read step stays under half a turn: only flutter and the autofocus blur.

    (The fold itself needs the demo contest's 14 rev/s: E 31 % there, docs/demo-submissions.md.)
    """
    record = _c1(scored, "demo_stain_no_rs")
    for basis in ("reference", "truth"):
        assert 0.02 < record[basis]["e"] < 0.12      # measured 5.7 %


@pytest.mark.slow
def test_no_rolling_shutter_error_is_the_rolling_shutter(contest):
    """The same tracked angles, each put at its column's exposure time (truth f_sh): E drops (docs/demo-submissions.md)."""
    spec = importlib.util.spec_from_file_location("demo_no_rs", ROOT / "submissions" / "demo_no_rolling_shutter" / "solver.py")
    solver = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(solver)
    video = contest / "videos" / "C1_mute.mp4"
    params = json.loads((contest / "truth" / "C1_params.json").read_text())
    assert params["scan_direction"] == "rtl"
    truth = np.loadtxt(contest / "truth" / "C1_frames.csv", delimiter=",", skiprows=1)
    t, ref = truth[:, 1], truth[:, 4]
    cx, _, radius = still_geometry(video)
    theta = solver._track(video)
    x = cx + solver.BLADE_RING * radius * np.cos(2 * np.pi * theta)
    t_col = t + (params["width_px"] - 1 - x) / params["f_sh_hz"]

    def e(omega):
        return np.trapezoid((np.abs(omega) - ref) ** 2, t) / np.trapezoid(ref ** 2, t)

    as_read = e(solver.speeds_hz(theta, t))
    corrected = e(np.interp(t, t_col, solver.speeds_hz(theta, t_col)))
    assert as_read > 0.02 and corrected < 0.6 * as_read


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_broken_is_rejected_and_table2_fills_its_bins(scored):
    records, printed = scored
    for challenge, what in (("c1", "C1.csv"), ("c2", "C2.json")):
        record = records[("demo_broken", challenge)]
        assert record["status"] == "rejected" and "invalid_output" in record["reason"] and what in record["reason"]
    e = [r["truth"]["e"] for (team, ch), r in records.items() if ch == "c1" and r["status"] == "ok"]
    bins = np.histogram(e, [0, 0.02, 0.10, 0.50, np.inf])[0]
    assert list(bins) == [1, 2, 0, 1]                # causal; no rolling shutter, stain; (none); no unfold
    assert "contributions rejected            1" in printed


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_c2_reports_the_aliased_frequencies(scored):
    record = scored[0][("demo_c2_aliased", "c2")]
    assert record["status"] == "ok", record["reason"]
    assert abs(record["submitted"]["direct_hz"] - abs(58.6 - 60)) < 0.3    # measured 1.51 Hz
    assert abs(record["submitted"]["shadow_hz"] - abs(55.0 - 60)) < 0.3    # measured 5.11 Hz
    for basis in ("reference", "truth"):
        assert record[basis]["mean_rel_mode_err"] > 0.9
