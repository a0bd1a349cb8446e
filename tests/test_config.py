"""The typed reader of contest.toml, team.toml and solver.toml (harness.config), and the exit codes of the commands.

Each broken value gives one line naming the file, the key, what was found and what is expected: exit 2 for
the organisers' contest.toml; a team's broken file rejects that team only, and the others are scored.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from harness_cli import run_harness
from hypothesis import given
from hypothesis import strategies as st
from scoring_world import c1_team, c2_team, make_contest, make_references
from test_sandbox_kit import make_contest as make_sandbox_contest

from harness import config
from harness.contest import contest_keys, load_contest
from harness.errors import HarnessError
from harness.submissions import TEAM_FILE_KEYS, solver_keys

ROOT = Path(__file__).resolve().parents[1]
GOOD_C1 = '[c1]\nvideo = "videos/C1.mp4"\nf_fr_hz = 30.0\n'


@pytest.mark.parametrize("toml, line", [
    ('[c1]\nvideo = "v.mp4"\nf_fr_hz = "thirty"\n',
     '[c1].f_fr_hz: found "thirty" (a string), expected a number (Hz), 0 < x <= 10000'),
    ('[c1]\nvideo = 5\nf_fr_hz = 30\n', "[c1].video: found 5 (an integer), expected a string"),
    ("c1 = 3\n", "[c1]: found 3 (an integer), expected a table"),
    ('[c1]\nvideo = "v.mp4"\nf_fr_hx = 30\n', "[c1].f_fr_hx: unknown key (did you mean f_fr_hz?), expected one of "
                                              "video, mute_video, f_fr_hz, audio_lag_s, zebra_marks"),
    ('[c1]\nvideo = "v.mp4"\n', "[c1].f_fr_hz: missing, expected a number (Hz), 0 < x <= 10000"),
    ('[c1]\nf_fr_hz = 30\n', "[c1].video: missing, expected a string"),
    (GOOD_C1 + "zebra_marks = 1\n", "[c1].zebra_marks: found 1 (an integer), expected an integer, 2 <= x <= 10000"),
    (GOOD_C1 + "audio_lag_s = 127\n", "[c1].audio_lag_s: found 127 (an integer), expected a number (s), "
                                      "-10 <= x <= 10"),
    ('[c2]\nvideo = "v.mp4"\nf_fr_hz = 30\nmodes_hz = { direct = 58.6 }\n',
     "[c2].modes_hz.shadow: missing, expected a number (Hz)"),
    (GOOD_C1 + "[limits]\nmemory = 3\n", "[limits].memory: unknown key (did you mean memory_mb?)"),
    (GOOD_C1 + "[limits]\nwall_s = 0\n", "[limits].wall_s: found 0 (an integer), expected a number (s), x > 0"),
    (GOOD_C1 + "[contest]\nsynthetic = \"yes\"\n", '[contest].synthetic: found "yes" (a string), expected true or '
                                                   "false"),
    (GOOD_C1 + "[c3]\nvideo = 1\n", "[c3]: unknown table, expected one of [contest], [c1], [c2], [truth], [limits]"),
])
def test_each_bad_value_of_contest_toml_is_one_line_and_exit_2(tmp_path, capsys, toml, line):
    (tmp_path / "contest.toml").write_text(toml)
    p = run_harness("run", "constant", "--contest", tmp_path, "--out", tmp_path / "runs", capsys=capsys)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith(f"harness run: error: {tmp_path / 'contest.toml'}: {line}"), p.stderr
    assert p.stderr.rstrip().endswith("; see docs/contest-format.md")
    assert not (tmp_path / "runs").exists()


def test_a_word_for_a_number_is_one_line_from_a_real_subprocess(tmp_path):
    (tmp_path / "contest.toml").write_text('[c1]\nvideo = "v.mp4"\nf_fr_hz = "thirty"\n')
    p = run_harness("references", tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr == (f'harness references: error: {tmp_path / "contest.toml"}: [c1].f_fr_hz: found "thirty" '
                        "(a string), expected a number (Hz), 0 < x <= 10000; see docs/contest-format.md\n")


def test_the_reader_fills_defaults_and_types(tmp_path):
    (tmp_path / "contest.toml").write_text(
        GOOD_C1 + 'zebra_marks = 36\n[c2]\nvideo = "videos/C2.mp4"\nmute_video = "videos/C2_mute.mp4"\n'
                  'f_fr_hz = 30\naudio_lag_s = -1\nmodes_hz = { direct = 58, shadow = 55.0 }\n[limits]\nwall_s = 3\n')
    contest = load_contest(tmp_path)
    c1, c2 = contest.challenge("c1"), contest.challenge("c2")
    assert (c1.mute_video, c1.audio_lag_s, c1.zebra_marks, contest.name, contest.synthetic) == \
        (tmp_path / "videos/C1.mp4", 0.0, 36, tmp_path.name, False)
    assert type(c2.f_fr_hz) is float and c2.audio_lag_s == -1.0 and c2.modes_hz == {"direct": 58.0, "shadow": 55.0}
    assert type(c2.modes_hz["direct"]) is float and c2.mute_video == tmp_path / "videos/C2_mute.mp4"


@pytest.mark.slow
def test_a_synthetic_contest_passes_its_own_reader(tiny_contest):
    contest = load_contest(tiny_contest)
    assert contest.synthetic and set(contest.challenges) == {"c1", "c2"}


def test_not_toml_and_not_utf8_are_one_line(tmp_path):
    (tmp_path / "contest.toml").write_text("[c1\n")
    with pytest.raises(HarnessError, match=r"contest.toml: not valid TOML \(.*line 1"):
        load_contest(tmp_path)
    (tmp_path / "contest.toml").write_bytes(b'[c1]\nvideo = "\xff"\n')
    with pytest.raises(HarnessError, match="not UTF-8 text"):
        load_contest(tmp_path)


def _leaves(keys, parts=()):
    for key in keys:
        yield (*parts, key.name), key
        yield from _leaves(key.keys, (*parts, key.name))


def _valid_contest() -> dict:
    return {"contest": {}, "c1": {"video": "v.mp4", "f_fr_hz": 30.0},
            "c2": {"video": "v.mp4", "f_fr_hz": 30.0, "modes_hz": {"direct": 58.6, "shadow": 55.0}},
            "truth": {}, "limits": {}}


#: (file, its schema, a valid document, a key of it): every key of the three files.
LEAVES = [(file, keys, valid, leaf) for file, keys, valid in (
    ("contest.toml", contest_keys(), _valid_contest), ("team.toml", TEAM_FILE_KEYS, dict),
    ("solver.toml", solver_keys(), lambda: {"command": ["./solve"]})) for leaf in _leaves(keys)]
WRONG = {
    "string": st.integers() | st.booleans() | st.lists(st.integers(), max_size=2),
    "integer": st.text(max_size=5) | st.floats(allow_nan=False) | st.booleans(),
    "number": st.text(max_size=5) | st.booleans() | st.lists(st.floats(), max_size=2),
    "boolean": st.integers() | st.text(max_size=5),
    "table": st.integers() | st.text(max_size=5) | st.lists(st.integers(), max_size=2),
    "strings": st.integers() | st.text(max_size=5) | st.lists(st.integers(), min_size=1, max_size=2),
    "command": st.integers() | st.just([]) | st.just("  ") | st.lists(st.integers(), min_size=1, max_size=2),
}


@given(st.sampled_from(LEAVES), st.data())
def test_any_wrong_type_or_range_is_one_line_naming_its_key(leaf, data):
    file, keys, valid, (parts, key) = leaf
    wrong = WRONG[key.kind]
    if key.lo is not None:
        below = key.lo if key.lo_open else key.lo - (1 if key.kind == "integer" else 1e-6)
        wrong = wrong | st.just(int(below) if key.kind == "integer" else below)
    if key.hi is not None:
        wrong = wrong | st.just(int(key.hi) + 1 if key.kind == "integer" else key.hi * 1.001 + 1e-3)
    value = data.draw(wrong)
    doc = valid()
    table = doc
    for name in parts[:-1]:
        table = table.setdefault(name, {})
    table[parts[-1]] = value
    with pytest.raises(HarnessError) as err:
        config.check(doc, keys, file, hint="see docs/contest-format.md")
    line = err.value.one_line()
    where = config.dotted(parts, len(parts) > 1 or key.kind == "table")
    assert line.startswith(f"{file}: {where}: found ") and "\n" not in line, line
    assert f"expected {key.expected()}; see docs/contest-format.md" in line


# --------------------------------------------------------------------------------------------- team files


def _world(tmp_path: Path) -> tuple[Path, Path]:
    """A contest with its truth (no videos) and a submissions folder of three good result-file teams."""
    contest = make_contest(tmp_path / "contest")
    subs = tmp_path / "subs"
    c1_team(subs, "good_c1")
    c1_team(subs, "bad_team")
    c2_team(subs, "good_c2")
    (subs / "good_c2" / "team.toml").write_text('[team]\nname = "Good Two"\nmembers = ["A"]\n')
    return contest, subs


SOLVER_LINE = ("solver.toml: command: found 5 (an integer), expected a string or a non-empty list of strings; "
               "see docs/adding-a-solver.md")
TEAM_LINE = ('team.toml: nmae: unknown key (did you mean name?), expected one of name, members, method, section, '
             "paper_section, demo, failure, baseline, team; see docs/submission-format.md")


def test_one_broken_solver_toml_and_one_broken_team_toml_reject_those_teams_only(tmp_path, capsys):
    contest, subs = _world(tmp_path)
    (subs / "bad_solver").mkdir()
    (subs / "bad_solver" / "solver.toml").write_text("command = 5\n")
    (subs / "bad_team" / "team.toml").write_text('nmae = "Typo"\n')
    p = run_harness("score", subs, "--contest", contest, "--no-baselines", "--runs", tmp_path / "runs",
                    "--out", tmp_path / "results", "--no-report", capsys=capsys)
    assert p.returncode == 1, p.stderr
    records = {r["team"]: r for r in json.loads((tmp_path / "results" / "scores.json").read_text())["records"]}
    assert set(records) == {"good_c1", "good_c2", "bad_solver", "bad_team"}
    assert records["good_c1"]["status"] == "ok" and records["good_c2"]["status"] == "ok"
    assert records["good_c2"]["name"] == "Good Two"
    assert (records["bad_solver"]["status"], records["bad_solver"]["reason"]) == ("rejected", SOLVER_LINE)
    assert (records["bad_team"]["status"], records["bad_team"]["reason"]) == ("rejected", TEAM_LINE)
    p = run_harness("score", subs, "--references", make_references(tmp_path / "refs"), "--out", tmp_path / "plain",
                    "--no-report", capsys=capsys)          # without --contest: the same reasons
    records = {r["team"]: r for r in json.loads((tmp_path / "plain" / "scores.json").read_text())["records"]}
    assert p.returncode == 1 and records["bad_solver"]["reason"] == SOLVER_LINE
    assert records["bad_team"]["reason"] == TEAM_LINE and records["good_c1"]["status"] == "ok"


def test_harness_run_rejects_a_broken_solver_toml_and_exits_1(tmp_path, capsys):
    contest = make_sandbox_contest(tmp_path)                      # fake mute videos: nothing here runs
    subs = tmp_path / "subs"
    for name, text in {"number": "command = 5\n", "empty": "command = []\n", "quote": "command = 'run \"x'\n",
                       "typo": 'command = ["./x"]\nchalenges = ["c1"]\n',
                       "unknown_challenge": 'command = ["./x"]\nchallenges = ["c3"]\n'}.items():
        (subs / name).mkdir(parents=True)
        (subs / name / "solver.toml").write_text(text)
    (subs / "bad_team").mkdir()                                    # good code, broken team.toml: not run either
    (subs / "bad_team" / "solver.py").write_text("def solve_c1(video, out_dir):\n    pass\n")
    (subs / "bad_team" / "team.toml").write_text('nmae = "Typo"\n')
    p = run_harness("run", subs, "--contest", contest, "--out", tmp_path / "runs", capsys=capsys)
    assert p.returncode == 1, p.stderr
    said = dict(re.findall(r"^\S+/subs/(\w+): rejected: (.*)$", p.stderr, flags=re.M))
    assert said["number"] == SOLVER_LINE
    assert said["empty"].startswith("solver.toml: command: found [] (a list), expected a string or a non-empty")
    assert said["quote"].startswith("solver.toml: command: No closing quotation")
    assert said["typo"].startswith("solver.toml: chalenges: unknown key (did you mean challenges?)")
    assert said["unknown_challenge"].startswith(
        "solver.toml: challenges: found ['c3'] (a list) ('c3' is not one), expected a list of strings among c1, c2")
    assert said["bad_team"] == TEAM_LINE
    assert "harness run: 6 team folders rejected" in p.stderr and not (tmp_path / "runs").exists()


def test_the_tables_of_docs_contest_format_are_the_schema():
    text = (ROOT / "docs" / "contest-format.md").read_text()
    for keys in (contest_keys(), TEAM_FILE_KEYS, solver_keys()):
        table = config.markdown_table(keys)
        assert table in text, f"docs/contest-format.md: the table of {keys[0].name}... should read\n{table}"


def test_every_key_has_a_doc_and_a_kind():
    def walk(keys):
        for key in keys:
            yield key
            yield from walk(key.keys)
    for key in walk(contest_keys() + TEAM_FILE_KEYS + solver_keys()):
        assert key.doc and key.kind in config.KINDS
        assert key.lo is None or key.kind in ("integer", "number")


# --------------------------------------------------------------------------------------------- exit codes

BUGGY_CHALLENGE = '''
from harness.challenges import Challenge


class Buggy(Challenge):
    """A challenge plug-in with a bug: reading a result divides by zero."""

    name = "buggy"
    label = "BUG"
    result_file = "BUG.json"
    entry_files = ("BUG.json",)

    def load_result(self, folder, present):
        return 1 / 0


CHALLENGE = Buggy()
'''


def _buggy_world(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "buggy.py").write_text(BUGGY_CHALLENGE)
    (tmp_path / "subs" / "team").mkdir(parents=True)
    (tmp_path / "subs" / "team" / "BUG.json").write_text("{}")
    (tmp_path / "tmp").mkdir()
    return {"HARNESS_CHALLENGE_PATH": str(tmp_path / "plugins"), "TMPDIR": str(tmp_path / "tmp")}


@pytest.mark.slow
def test_an_internal_error_is_one_line_exit_3_and_a_crash_report(tmp_path):
    env = _buggy_world(tmp_path)
    refs = make_references(tmp_path / "refs")
    out = tmp_path / "out"
    out.mkdir()
    p = run_harness("score", tmp_path / "subs", "--references", refs, "--out", out, env=env)
    assert p.returncode == 3 and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith("harness score: internal error of the harness (ZeroDivisionError: division by zero, "
                               f"at {tmp_path / 'plugins' / 'buggy.py'}:14 in load_result); the traceback is in ")
    (report,) = out.glob("harness-crash-*.txt")
    assert re.fullmatch(r"harness-crash-\d{8}T\d{6}Z\.txt", report.name) and str(report) in p.stderr
    text = report.read_text()
    assert "Traceback (most recent call last)" in text and "return 1 / 0" in text and "command: harness score" in text
    assert list(out.iterdir()) == [report]                        # nothing else, nothing half-written
    p = run_harness("score", tmp_path / "subs", "--references", refs, "--out", tmp_path / "new",
                    env=env)                                       # no output folder yet: the temporary folder
    assert p.returncode == 3 and not (tmp_path / "new").exists()
    (report,) = (tmp_path / "tmp").glob("harness-crash-*.txt")
    assert str(report) in p.stderr


@pytest.mark.slow
def test_ctrl_c_exits_130_and_leaves_nothing_half_written(tmp_path):
    out = tmp_path / "contest"
    proc = subprocess.Popen([sys.executable, "-m", "harness", "synth", str(out), "--preset", "tiny"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(p.is_file() for p in out.glob(".staging-*/**/*")):
        time.sleep(0.01)                                           # until the synthesis writes its first file
    assert proc.poll() is None, "the synthesis ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.strip().endswith("harness synth: interrupted"), err
    assert not out.exists() or list(out.iterdir()) == []          # no contest.toml, no video, no staging
