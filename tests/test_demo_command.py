"""`harness demo` end to end on the tiny preset, from another working folder: synth, references, sandboxed
runs of the baselines and the demo teams, scores, Table 2 and the report."""

import json
import subprocess
import sys

import pytest


@pytest.mark.needs_sandbox
def test_demo_runs_the_whole_pipeline(tmp_path):
    out = subprocess.run([sys.executable, "-m", "harness", "demo", str(tmp_path / "d"), "--preset", "tiny"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Table 2" in out.stdout and "report: " in out.stdout
    records = json.loads((tmp_path / "d" / "results" / "scores.json").read_text())["records"]
    by_team = {(r["team"], r["challenge"]): r for r in records}
    # the baselines beat the paper's best teams (E < 1.2 %) against the exact truth; the demo teams are there too
    for name in ("c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive"):
        assert by_team[(name, "c1")]["truth"]["e"] < 0.012
    assert by_team[("demo_no_unfold", "c1")]["truth"]["e"] > 0.5
    assert abs(by_team[("c2_unfold", "c2")]["truth"]["direct_err_hz"]) < 0.2
    assert (tmp_path / "d" / "results" / "report.html").stat().st_size > 10_000
    # a second demo reuses the contest and the cached runs
    again = subprocess.run([sys.executable, "-m", "harness", "demo", str(tmp_path / "d"), "--preset", "tiny"],
                           capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert again.returncode == 0 and "using the existing contest" in again.stdout
