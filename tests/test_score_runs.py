"""`harness score --contest`: code submissions run in the sandbox first, then everything is scored.

A real tiny synthetic contest (C1 only), a real template submission run by the
real sandbox, a crashing one and a result-only team, through a real subprocess.
"""

import json
import shutil
from pathlib import Path

import pytest
from harness_cli import run_harness

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.needs_sandbox


@pytest.fixture(scope="module")
def contest(synthetic_contest):
    return synthetic_contest("tiny", seed=3, challenges=("c1",))


@pytest.mark.slow
def test_code_submissions_are_run_then_scored(contest, tmp_path):
    subs = tmp_path / "submissions"
    shutil.copytree(ROOT / "submissions" / "_template", subs / "good")
    crash = subs / "crash"
    crash.mkdir()
    (crash / "solver.py").write_text('NAME = "crash"\nMETHOD = "raises"\nPAPER_SECTION = "-"\n'
                                     "def solve_c1(video, out_dir):\n    raise SystemExit(3)\n")
    frames = (contest / "truth" / "C1_frames.csv").read_text().splitlines()[1:]
    rows = ["t,ias_hz"] + [f"{line.split(',')[1]},{line.split(',')[4]}" for line in frames]
    (subs / "oracle").mkdir()
    (subs / "oracle" / "C1.csv").write_text("\n".join(rows) + "\n")
    shutil.copytree(ROOT / "submissions" / "_template", subs / "_template")   # the folder to copy: not a team
    (subs / "notes_only").mkdir()
    (subs / "notes_only" / "notes.txt").write_text("no results, sorry\n")
    out = run_harness("score", subs, "--contest", contest, "--out", tmp_path / "results", "--runs", tmp_path / "runs",
                      "--no-baselines", "--no-report", cwd=tmp_path)
    assert out.returncode == 1, out.stderr  # one team rejected
    records = {r["team"]: r for r in json.loads((tmp_path / "results" / "scores.json").read_text())["records"]}
    assert records["oracle"]["status"] == "ok"
    assert records["oracle"]["truth"]["e"] < 1e-9
    assert records["good"]["status"] == "ok" and records["good"]["truth"]["e"] > 0.1
    assert records["good"]["info"]["runs"]["c1"]["status"] == "ok"
    team_toml = (ROOT / "submissions" / "_template" / "team.toml").read_text()
    assert records["good"]["name"] != "good" and records["good"]["name"] in team_toml  # team.toml's name is kept
    assert records["crash"]["status"] == "rejected" and "crashed" in records["crash"]["reason"]
    assert records["notes_only"]["status"] == "rejected"
    assert records["notes_only"]["reason"].startswith("no result files (C1.csv or C2.json) (found notes.txt); put ")
    assert "_template" not in records
    # the runs are kept and cached: a second score does not re-run them
    run_json = tmp_path / "runs" / "submissions" / "good" / "c1" / "run.json"
    before = (run_json.stat().st_mtime_ns, run_json.read_bytes())
    again = run_harness("score", subs, "--contest", contest, "--out", tmp_path / "results2", "--runs",
                        tmp_path / "runs", "--no-baselines", "--no-report", cwd=tmp_path)
    again_records = {r["team"]: r for r in
                     json.loads((tmp_path / "results2" / "scores.json").read_text())["records"]}
    assert again_records["good"]["truth"]["e"] == records["good"]["truth"]["e"]
    assert (run_json.stat().st_mtime_ns, run_json.read_bytes()) == before
    assert again.returncode == 1


@pytest.mark.slow
def test_a_missing_contest_video_rejects_the_code_team_only(contest, tmp_path):
    bare = tmp_path / "bare"
    shutil.copytree(contest, bare, ignore=shutil.ignore_patterns("videos"))
    subs = tmp_path / "submissions"
    shutil.copytree(ROOT / "submissions" / "_template", subs / "good")
    frames = (contest / "truth" / "C1_frames.csv").read_text().splitlines()[1:]
    (subs / "oracle").mkdir()
    (subs / "oracle" / "C1.csv").write_text(
        "t,ias_hz\n" + "\n".join(f"{r.split(',')[1]},{r.split(',')[4]}" for r in frames) + "\n")
    out = run_harness("score", subs, "--contest", bare, "--out", tmp_path / "results", "--runs", tmp_path / "runs",
                      "--no-report", cwd=tmp_path)
    assert out.returncode == 1, out.stderr
    assert "Traceback" not in out.stderr
    records = {r["team"]: r for r in json.loads((tmp_path / "results" / "scores.json").read_text())["records"]}
    assert records["oracle"]["status"] == "ok"
    assert records["good"]["status"] == "rejected" and "video for c1 is missing" in records["good"]["reason"]
    assert "baselines not run on c1" in out.stdout


@pytest.mark.slow
def test_a_code_submissions_estimates_and_centre_track_are_kept_and_scored(contest, tmp_path):
    subs = tmp_path / "submissions"
    team = subs / "estimator"
    team.mkdir(parents=True)
    (team / "solver.py").write_text(
        'import json\nfrom harness import io\nNAME = "estimator"\nMETHOD = "constant"\nPAPER_SECTION = "-"\n'
        "def solve_c1(video, out_dir):\n"
        "    t = io.frame_times_s(video)\n"
        '    (out_dir / "C1.csv").write_text("t,ias_hz\\n" + "".join(f"{x:.6f},5\\n" for x in t))\n'
        '    (out_dir / "C1_centre.csv").write_text("t,x_px,y_px\\n" + "".join(f"{x:.6f},60,110\\n" for x in t))\n'
        '    (out_dir / "C1.json").write_text(json.dumps({"f_sh_hz": 4000.0, "scan_direction": "ltr", '
        '"n_blades": 10, "n_holes": 6}))\n')
    out = run_harness("score", subs, "--contest", contest, "--out", tmp_path / "results", "--runs", tmp_path / "runs",
                      "--no-baselines", "--no-report", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "runs" / "submissions" / "estimator" / "c1" / "C1_centre.csv").is_file()
    truth = json.loads((tmp_path / "results" / "scores.json").read_text())["records"][0]["truth"]
    params = json.loads((contest / "truth" / "C1_params.json").read_text())
    assert truth["f_sh_rel_err"] == pytest.approx(4000.0 / params["f_sh_hz"] - 1)
    assert truth["direction_ok"] is (params["scan_direction"] == "ltr") and truth["n_blades_ok"] is True
    assert truth["centre_rms_px"] is not None and truth["centre_rms_px"] > 0
