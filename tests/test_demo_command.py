"""`harness demo` end to end on the tiny preset, from another working folder (the session's ``tiny_demo``, whose
scores tests/test_demo_submissions.py reads too): synth, references, sandboxed runs of the baselines and the demo
teams, scores, Table 2 and the report; a demo on a folder that holds a contest already uses it; and how it fails: at
once without bubblewrap (exit 2), and with exit 1 when a baseline does not score ok."""

import json
import re
import shutil

import pytest
from harness_cli import run_harness
from scoring_world import overlong_lines
from test_report import _run_chromium

from harness.runner import baseline_entries


def _demo(tmp_path, *args: str, env: dict | None = None):
    return run_harness("demo", *args, cwd=tmp_path, env=env)


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_demo_runs_the_whole_pipeline(tiny_demo, chromium):
    out = tiny_demo
    assert out.returncode == 0, out.stderr[-2000:]
    assert "generating the tiny synthetic contest" in out.stdout
    assert "Table 2" in out.stdout and "report: " in out.stdout
    assert overlong_lines(out.stdout, out.cwd) == []
    records = json.loads((out.dir / "results" / "scores.json").read_text())["records"]
    by_team = {(r["team"], r["challenge"]): r for r in records}
    # the baselines beat the paper's best teams (E < 1.2 %) against the exact truth; the demo teams are there too
    for name in ("c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive"):
        assert by_team[(name, "c1")]["truth"]["e"] < 0.012
    assert by_team[("demo_no_unfold", "c1")]["truth"]["e"] > 0.5
    assert abs(by_team[("c2_unfold", "c2")]["truth"]["direct_err_hz"]) < 0.2
    report = out.dir / "results" / "report.html"
    assert report.stat().st_size > 10_000
    # intervals on every score, the reference's share, the rankings' stability
    best = by_team[("c1_best", "c1")]
    assert best["truth"]["e_lo"] <= best["truth"]["e"] <= best["truth"]["e_hi"] and best["ranking"]["truth"]["group"]
    assert "reference's own error: E %" in out.stdout
    if chromium:  # what a browser shows of the demo's report
        dom = _run_chromium(chromium, report.resolve().as_uri(), "--dump-dom").stdout
        for ident in ("c1-reference-blob", "c1-reference-significance", "c1-truth-blob", "c1-reference-share"):
            assert f'id="{ident}"' in dom, ident
        assert re.search(r"<th>E % 95 %</th>", dom) and "95 % bootstrap" in dom


def test_demo_without_bubblewrap_stops_before_generating_anything(tmp_path):
    empty = tmp_path / "bin"               # a PATH without bwrap
    empty.mkdir()
    out = _demo(tmp_path, str(tmp_path / "d"), "--preset", "tiny", env={"PATH": str(empty)})
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "bubblewrap (bwrap) is not installed" in out.stderr, out.stderr
    assert "apt-get install bubblewrap" in out.stderr
    assert not (tmp_path / "d").exists()


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_demo_fails_when_a_baseline_does_not_score_ok(tmp_path, tiny_contest):
    """A contest whose wall-time limit no run can meet: every baseline times out, and the demo exits 1 naming each.

    The folder holds a contest already, as a second demo finds it: the demo uses it and generates nothing."""
    contest = tmp_path / "d" / "contest"
    shutil.copytree(tiny_contest, contest)          # a copy: this test changes its limits
    with open(contest / "contest.toml", "a", encoding="utf-8") as toml:
        toml.write("\n[limits]\nwall_s = 0.05\n")
    (tmp_path / "no_teams").mkdir()
    out = _demo(tmp_path, str(tmp_path / "d"), "--preset", "tiny", "--submissions", str(tmp_path / "no_teams"))
    assert out.returncode == 1, out.stderr[-2000:]
    assert "using the existing contest" in out.stdout and "generating" not in out.stdout  # a second demo's start
    prefix = "harness demo: baseline "
    named = [line.removeprefix(prefix) for line in out.stderr.splitlines() if line.startswith(prefix)]
    expected = sorted(f"{e.name} ({c})" for e in baseline_entries() for c in e.challenges)
    assert sorted(line.split(": ")[0] for line in named) == expected
    assert all("timeout" in line for line in named), named
