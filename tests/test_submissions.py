"""One broken team never stops the others: each broken folder is rejected with its reason; exit codes."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scoring_world import (c1_team, c2_team, frame_times, ias_profile, make_contest, make_references, run_harness,
                           write_csv)

from harness.basis import load_references
from harness.evaluate import score_submissions
from harness.submissions import CODE_SUBMISSION_REASON, MAX_CSV_BYTES, load_team

GOOD_CSV = "t,ias_hz\n" + "".join(f"{j / 30},{ias_profile(j / 30)}\n" for j in range(300))


def _lines(replace: dict[int, str] | None = None, drop=()):
    lines = GOOD_CSV.splitlines()
    for i, v in (replace or {}).items():
        lines[i] = v
    return "\n".join(v for i, v in enumerate(lines) if i not in drop) + "\n"


BROKEN_C1 = {
    "wrong_header": ("time,speed\n0,1\n0.1,2\n", "header is 'time,speed'"),
    "text_in_number": (_lines({5: "0.133,fast"}), "row 6, column ias_hz: 'fast' is not a number"),
    "nan": (_lines({7: "0.2,nan"}), "row 8, column ias_hz: nan is not a finite number"),
    "inf": (_lines({9: "inf,3"}), "row 10, column t: inf is not a finite number"),
    "empty": ("", "empty file"),
    "header_only": ("t,ias_hz\n", "no data rows"),
    "wrong_row_count": (_lines(drop=range(150, 301)), "does not cover the video: missing 4.933-9.967 s (149 rows"),
    "missing_rows_inside": (_lines(drop=range(100, 110)), "gap of 0.367 s"),
    "times_not_increasing": (_lines({20: "0.5,9"}), "times not increasing at row 21"),
    "duplicated_row": (_lines({31: _lines().splitlines()[30]}), "duplicated time at row 32"),
    "extra_field": (_lines({3: "0.066,1,2"}), "row 4 has 3 fields, expected 2"),
    "huge_value": (_lines({4: "0.1,1e300"}), "row 5, column ias_hz: 1e+300 is out of range"),
}


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("world")
    refs = make_references(root / "references")
    subs = root / "submissions"
    c1_team(subs, "good_c1")
    c2_team(subs, "good_c2", track=True)
    for name, (text, _) in BROKEN_C1.items():
        (subs / name).mkdir(parents=True)
        (subs / name / "C1.csv").write_text(text)
    (subs / "non_utf8").mkdir()
    (subs / "non_utf8" / "C1.csv").write_bytes(GOOD_CSV.encode()[:50] + b"\xff\xfe" + GOOD_CSV.encode()[50:])
    (subs / "huge").mkdir()
    with open(subs / "huge" / "C1.csv", "wb") as f:  # sparse: costs no disk
        f.truncate(2 * 1024 ** 3)
    for name, text in {"json_list": "[58.6, 55.0]", "json_broken": "{\"modes_hz\": ", "json_no_shadow":
                       json.dumps({"modes_hz": {"direct": 58.6}}), "json_text_mode":
                       json.dumps({"modes_hz": {"direct": "58.6", "shadow": 55}}),
                       "json_nan": '{"modes_hz": {"direct": NaN, "shadow": 55}}'}.items():
        (subs / name).mkdir()
        (subs / name / "C2.json").write_text(text)
    (subs / "track_only").mkdir()
    write_csv(subs / "track_only" / "C2.csv", "t,f_hz,view", [[0, 1], [55, 55], ["direct", "direct"]])
    c2_team(subs, "bad_view", track=True)
    (subs / "bad_view" / "C2.csv").write_text("t,f_hz,view\n0,55,direct\n0.0333,55,sideways\n")
    (subs / "empty_folder").mkdir()
    (subs / "code_only").mkdir()
    (subs / "code_only" / "solver.py").write_text("print('hi')\n")
    c1_team(subs, "timed_out")
    (subs / "timed_out" / "run.json").write_text(json.dumps({"status": "timeout", "reason": "over 600 s"}))
    c1_team(subs, "ran_ok")
    (subs / "ran_ok" / "run.json").write_text(json.dumps({"status": "ok", "reason": ""}))
    c1_team(subs, "bad_toml")
    (subs / "bad_toml" / "team.toml").write_text("name = \n")
    c1_team(subs, "team_is_a_string")
    (subs / "team_is_a_string" / "team.toml").write_text('team = "x"\n')
    c1_team(subs, "named")
    (subs / "named" / "team.toml").write_text('name = "The Named Ones"\nmembers = ["A", "B"]\nmethod = "blades"\n')
    c1_team(subs, "typo_in_team")
    (subs / "typo_in_team" / "team.toml").write_text('name = "T"\nmembres = ["A"]\n')
    records = score_submissions([subs], load_references(refs))
    return root, {(r.team, r.challenge): r for r in records}


@pytest.mark.parametrize("team", sorted(BROKEN_C1))
def test_each_broken_c1_file_rejects_that_team_with_its_reason(world, team):
    rec = world[1][(team, "c1")]
    assert rec.status == "rejected"
    assert BROKEN_C1[team][1] in rec.reason


@pytest.mark.parametrize("team, reason", [
    ("non_utf8", "not UTF-8 text (byte 0xff at offset 50)"),
    ("huge", "C1.csv: more than 512 MiB in all (this file is 2048.0 MiB)"),  # the folder's cap, before the file's
])
def test_bytes_and_size(world, team, reason):
    rec = world[1][(team, "c1")]
    assert rec.status == "rejected" and reason in rec.reason


@pytest.mark.parametrize("team, reason", [
    ("json_list", "JSON must be an object, not list"),
    ("json_broken", "not valid JSON"),
    ("json_no_shadow", "modes_hz lacks shadow"),
    ("json_text_mode", "modes_hz.direct must be a number"),
    ("json_nan", "modes_hz.direct must be a positive finite number"),
    ("track_only", "C2.csv without C2.json"),
    ("bad_view", "row 3: view 'sideways' is not direct or shadow"),
])
def test_each_broken_c2_file_rejects_that_team(world, team, reason):
    rec = world[1][(team, "c2")]
    assert rec.status == "rejected" and reason in rec.reason


def test_folders_without_results_and_failed_runs(world):
    recs = world[1]
    assert recs[("empty_folder", None)].reason.startswith("no result files (C1.csv or C2.json); put ")
    assert recs[("code_only", None)].reason == CODE_SUBMISSION_REASON
    assert recs[("timed_out", "c1")].reason == "run timeout: over 600 s"
    assert recs[("ran_ok", "c1")].ok
    assert recs[("team_is_a_string", "c1")].reason.startswith(
        'team.toml: [team]: found "x" (a string), expected a table; see docs/submission-format.md')
    assert recs[("typo_in_team", "c1")].reason.startswith(
        "team.toml: membres: unknown key (did you mean members?), expected one of name, members, ")
    assert "team.toml: not valid TOML" in recs[("bad_toml", "c1")].reason


def test_the_good_teams_are_scored_beside_the_broken_ones(world):
    recs = world[1]
    c1, c2 = recs[("good_c1", "c1")], recs[("good_c2", "c2")]
    assert c1.ok and c1.metric("e") == pytest.approx(0, abs=1e-20)
    assert c2.ok and c2.metric("mean_rel_mode_err") == 0 and c2.metric("track_e") == pytest.approx(0, abs=1e-20)
    assert recs[("named", "c1")].name == "The Named Ones"
    assert recs[("named", "c1")].info == {"members": ["A", "B"], "method": "blades"}
    json.dumps([r.to_json() for r in recs.values()], allow_nan=False)


def test_the_size_cap_is_checked_before_reading(tmp_path):
    (tmp_path / "t").mkdir()
    with open(tmp_path / "t" / "C1.csv", "wb") as f:
        f.truncate(MAX_CSV_BYTES + 1)
    assert "over the" in load_team(tmp_path / "t").rejected["c1"]


def test_a_signed_candidate_is_scored_on_its_magnitude(tmp_path):
    refs = load_references(make_references(tmp_path / "refs"))
    c1_team(tmp_path / "s", "negative", sign=-1.0)
    (rec,) = score_submissions([tmp_path / "s"], refs)
    assert rec.metric("e") == 0.0


def test_a_c2_track_that_does_not_cover_the_video_is_noted_not_rejected(tmp_path):
    refs = load_references(make_references(tmp_path / "refs"))
    team = c2_team(tmp_path / "s", "partial", track=True)
    text = (team / "C2.csv").read_text().splitlines()
    (team / "C2.csv").write_text("\n".join(text[:100]) + "\n")
    (rec,) = score_submissions([tmp_path / "s"], refs)
    assert rec.ok and rec.metric("track_e") is None and "C2.csv not scored" in rec.notes[0]


def _score(*args, cwd, capsys=None):
    return run_harness("score", *args, cwd=cwd, capsys=capsys)


def test_exit_codes_of_harness_score(tmp_path, capsys):
    refs = make_references(tmp_path / "references")
    contest = make_contest(tmp_path / "contest")
    ok, mixed = tmp_path / "ok", tmp_path / "mixed"
    c1_team(ok, "a")
    c2_team(ok, "b")
    c1_team(mixed, "a", ias_profile(frame_times(300)) * 1.05)
    (mixed / "broken").mkdir()
    (mixed / "broken" / "C1.csv").write_text("nope\n")
    run = _score(ok, "--references", refs, "--out", tmp_path / "r0", "--no-report", cwd=tmp_path, capsys=capsys)
    assert run.returncode == 0, run.stderr
    run = _score(mixed, "--contest", contest, "--out", tmp_path / "r1", "--no-report", cwd=tmp_path)
    assert run.returncode == 1, run.stderr
    assert "rejected: C1.csv: header is 'nope'" in run.stdout
    doc = json.loads((tmp_path / "r1" / "scores.json").read_text())
    by_team = {r["team"]: r for r in doc["records"]}
    assert by_team["a"]["reference"]["e"] == pytest.approx(0.0025, rel=1e-9)  # (1.05 - 1)^2
    assert by_team["a"]["truth"]["e"] == pytest.approx(0.0025, rel=1e-9)
    assert by_team["broken"]["status"] == "rejected"
    header = (tmp_path / "r1" / "leaderboard.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["team", "name", "challenge", "status", "reason"]
    assert "reference.e" in header and "truth.e" in header and "truth.mean_rel_mode_err" in header
    assert "| rank " in (tmp_path / "r1" / "leaderboard.md").read_text()
    assert "report: " not in run.stdout and "results: " in run.stdout
    run = _score(ok, "--references", tmp_path / "nowhere", "--out", tmp_path / "r2", cwd=tmp_path, capsys=capsys)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "harness references" in run.stderr
    assert not (tmp_path / "r2").exists()


def test_a_contest_without_references_says_so_and_scores_against_the_truth(tmp_path, capsys):
    contest = make_contest(tmp_path / "contest")
    c1_team(tmp_path / "subs", "a")
    run = _score(tmp_path / "subs", "--contest", contest, "--out", tmp_path / "r", "--no-report", cwd=tmp_path,
                 capsys=capsys)
    assert run.returncode == 0, run.stderr
    assert f"harness references {contest}" in run.stderr and run.stderr.count("\n") == 1
    rec = json.loads((tmp_path / "r" / "scores.json").read_text())["records"][0]
    assert rec["truth"]["e"] == 0.0 and "reference" not in rec


def test_records_hold_no_nan(tmp_path):
    refs = load_references(make_references(tmp_path / "refs"))
    c1_team(tmp_path / "s", "short", n=12)  # too short for the lag diagnostic... and rejected for coverage
    c1_team(tmp_path / "s", "noisy", ias_profile(frame_times(300)) + np.random.default_rng(0).normal(0, 1, 300))
    for r in score_submissions([tmp_path / "s"], refs):
        json.dumps(r.to_json(), allow_nan=False)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(st.text(max_size=300),
                      st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                                         st.floats(allow_nan=True, allow_infinity=True)),
                               max_size=40).map(lambda rows: "t,ias_hz\n" + "".join(f"{a},{b}\n" for a, b in rows))))
def test_no_c1_file_makes_the_scorer_raise(tmp_path, text):
    if not (tmp_path / "refs").exists():
        make_references(tmp_path / "refs", n=30)
    team = tmp_path / "s" / "fuzz"
    team.mkdir(parents=True, exist_ok=True)
    (team / "C1.csv").write_text(text)
    for rec in score_submissions([tmp_path / "s"], load_references(tmp_path / "refs")):
        assert rec.status in ("ok", "rejected")
        json.dumps(rec.to_json(), allow_nan=False)


def test_a_pipe_in_a_reason_does_not_break_the_markdown_table(tmp_path):
    from harness.leaderboard import to_markdown
    refs = load_references(make_references(tmp_path / "refs", n=30))
    (tmp_path / "s" / "pipes").mkdir(parents=True)
    (tmp_path / "s" / "pipes" / "C1.csv").write_text("t|ias_hz\n0|1\n")
    md = to_markdown(score_submissions([tmp_path / "s"], refs))
    header = next(line for line in md.splitlines() if line.startswith("| rank"))
    row = next(line for line in md.splitlines() if "pipes" in line)
    assert "\\|" in row and row.count("|") - row.count("\\|") == header.count("|")


def test_one_result_folder_per_challenge_as_harness_run_lays_them_out(tmp_path):
    refs = load_references(make_references(tmp_path / "refs"))
    runs = tmp_path / "runs"
    c1_team(runs / "team_a", "c1")
    (runs / "team_a" / "c1" / "run.json").write_text(json.dumps({"status": "ok", "challenge": "c1"}))
    (runs / "team_a" / "c2").mkdir()
    (runs / "team_a" / "c2" / "run.json").write_text(json.dumps({"status": "crashed", "challenge": "c2",
                                                                 "reason": "exit code 1"}))
    (runs / "team_b" / "c2").mkdir(parents=True)  # an empty result folder
    recs = {(r.team, r.challenge): r for r in score_submissions([runs], refs)}
    assert recs[("team_a", "c1")].ok and recs[("team_a", "c1")].metric("e") == 0.0
    assert recs[("team_a", "c2")].reason == "run crashed: exit code 1"
    assert recs[("team_b", "c2")].reason.startswith("no result files (C2.json) in c2/; put C2.json in ")


def test_team_folders_are_found_below_groups(tmp_path):
    from harness.submissions import team_folders
    c1_team(tmp_path / "runs" / "baselines" / "base_a", "c1")
    c1_team(tmp_path / "runs" / "submissions", "team_x")
    (tmp_path / "runs" / "submissions" / "empty").mkdir()
    (tmp_path / "runs" / ".hidden").mkdir()
    names = [p.name for p in team_folders([tmp_path / "runs"])]
    assert names == ["base_a", "empty", "team_x"]
    assert [p.name for p in team_folders([tmp_path / "runs" / "submissions" / "team_x"])] == ["team_x"]


def test_the_modes_file_that_harness_references_writes(tmp_path):
    from harness.contest import load_contest
    refs = make_references(tmp_path / "refs")
    contest = load_contest(make_contest(tmp_path / "contest"))
    (refs / "C2_modes.json").write_text(json.dumps({"declared": True, "modes_hz": {"direct": 58.0, "shadow": 55.5},
                                                    "source": "contest.toml", "f_range_hz": [53, 60]}))
    assert load_references(refs).get("c2").modes == {"direct": 58.0, "shadow": 55.5}
    (refs / "C2_modes.json").write_text(json.dumps({"declared": False, "modes_hz": {}, "source": None}))
    assert load_references(refs, contest).get("c2").modes == {"direct": 58.6, "shadow": 55.0}  # the contest's
    basis = load_references(refs)
    assert basis.get("c2").modes is None
    c2_team(tmp_path / "s", "tracked", track=True, track_bias_hz=0.5)
    (rec,) = score_submissions([tmp_path / "s"], basis)
    assert rec.ok and rec.metric("mean_rel_mode_err") is None and rec.metric("track_e") > 0


def test_a_team_with_no_result_file_is_rejected_with_or_without_contest(tmp_path, capsys):
    """Only notes.txt, or c1.csv in lower case: a rejected row and exit 1, whether --contest is given or not."""
    refs = make_references(tmp_path / "references")
    contest = make_contest(tmp_path / "contest")
    subs = tmp_path / "subs"
    c1_team(subs, "good")
    (subs / "notes_only").mkdir()
    (subs / "notes_only" / "notes.txt").write_text("we ran out of time\n")
    (subs / "lower_case").mkdir()
    (subs / "lower_case" / "c1.csv").write_text(GOOD_CSV)
    (subs / "empty").mkdir()
    found = {}
    for how, extra in (("plain", ()), ("contest", ("--contest", contest, "--no-baselines"))):
        out = tmp_path / f"results_{how}"
        run = _score(subs, "--references", refs, *extra, "--out", out, "--no-report", cwd=tmp_path, capsys=capsys)
        assert run.returncode == 1, (how, run.stderr)
        records = json.loads((out / "scores.json").read_text())["records"]
        found[how] = {r["team"]: (r["status"], r["reason"]) for r in records}
    assert found["contest"] == found["plain"]
    assert found["plain"]["good"][0] == "ok"
    assert found["plain"]["notes_only"] == ("rejected", found["plain"]["notes_only"][1])
    assert "no result files (C1.csv or C2.json) (found notes.txt); put C1.csv or C2.json" in \
        found["plain"]["notes_only"][1]
    assert "(found c1.csv)" in found["plain"]["lower_case"][1] and "case-sensitive" in found["plain"]["lower_case"][1]
    assert found["plain"]["empty"][0] == "rejected"


def test_the_template_is_not_a_team(tmp_path):
    from harness.submissions import team_folders
    c1_team(tmp_path / "subs", "a")
    (tmp_path / "subs" / "_template").mkdir()
    (tmp_path / "subs" / "_template" / "solver.py").write_text("def solve_c1(video, out_dir):\n    pass\n")
    assert [p.name for p in team_folders([tmp_path / "subs"])] == ["a"]
    assert [p.name for p in team_folders([tmp_path / "subs" / "_template"])] == ["_template"]  # named: it is read


@pytest.mark.parametrize("text, reason", [
    (json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}}), None),
    (json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}, "shutter_hz": None}), None),
    (json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}, "shutter_hz": 35100}), None),
    (json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}, "shutter_hz": -1}), "C2.json: shutter_hz must be"),
    ('{"modes_hz": {"direct": 58.6, "shadow": 55.0}, "shutter_hz": Infinity}', "finite number up to 1e+09, not inf"),
])
def test_shutter_hz_is_optional_but_checked_when_given(tmp_path, text, reason):
    from harness.submissions import check_results
    (tmp_path / "C2.json").write_text(text)
    entry = load_team(tmp_path)
    assert check_results(tmp_path, "c2") == entry.rejected.get("c2")  # the runner's check is the scorer's
    if reason is None:
        assert entry.results.get("c2") is not None and not entry.rejected
    else:
        assert reason in entry.rejected["c2"] and "; give the frequency in Hz" in entry.rejected["c2"]


_COVERAGE = ("wrong_row_count", "missing_rows_inside")  # judged when scoring (harness.evaluate), not on reading


@pytest.mark.parametrize("team", sorted(set(BROKEN_C1) - set(_COVERAGE)) + [
    "non_utf8", "huge", "json_list", "json_broken", "json_no_shadow", "json_text_mode", "json_nan", "track_only",
    "bad_view", "empty_folder", "code_only", "bad_toml"])
def test_each_reason_names_the_file_what_is_wrong_and_what_to_do(world, team):
    (rec,) = [r for (t, _), r in world[1].items() if t == team]
    what, _, hint = rec.reason.partition("; ")
    assert what.startswith(("C1.csv:", "C2.json:", "C2.csv", "team.toml:", "no result files (", "code submission:"))
    assert len(hint) > 10, rec.reason


def test_a_broken_reference_file_is_a_user_error_with_a_hint(tmp_path, capsys):
    refs = make_references(tmp_path / "badrefs")
    (refs / "C1_ias.csv").write_text("garbage\n1\n")
    c1_team(tmp_path / "subs", "a")
    run = _score(tmp_path / "subs", "--references", refs, "--out", tmp_path / "r", cwd=tmp_path, capsys=capsys)
    assert run.returncode == 2 and run.stderr.count("\n") == 1
    assert "C1_ias.csv: no column 't' (columns: garbage); rebuild them with `harness references" in run.stderr


def test_results_inside_the_submissions_folder_are_refused(tmp_path, capsys):
    refs = make_references(tmp_path / "references")
    subs = tmp_path / "subs"
    c1_team(subs, "good")
    run = _score(subs, "--references", refs, "--out", subs / "results", "--no-report", cwd=tmp_path, capsys=capsys)
    assert run.returncode == 2 and "inside the submissions folder" in run.stderr
    assert not (subs / "results").exists()
