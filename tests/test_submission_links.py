"""A team folder cannot make the harness read, quote or list anything through a link.

Each leak a team could try is built here for real (symbolic links to a file
and to a folder outside, a hard link, a link to another team's file, a team
folder that is itself a link, a link named ``C2.json``): ``harness score``
rejects that team with a reason that names the link and nothing of its
target, scores the other teams, and no written file (``leaderboard.md``,
``scores.json``, ``report.html``) nor its printed output holds the target's
name or content.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from scoring_world import c1_team, c2_team, make_references, run_harness

from harness import safe_files
from harness.submissions import excerpt, load_team, read_text

#: What the organiser's own files hold: none of it may appear in what the harness writes or prints.
SECRET_HEADER = "ORGSECRET_HEADER,ORGSECRET_COLUMN"
SECRET_NAMES = ("ORGSECRET_notes_for_the_jury.txt", "ORGSECRET_marks.csv")
SECRET_JSON = '{"ORGSECRET_KEY": [1, 2, 3]}'
#: Strings of the host's /etc the issue saw published (the first line of /etc/passwd, the names in /etc).
ETC_LEAKS = ("root:x:0:0", "/bin/bash", "adduser.conf", "PackageKit", "alternatives")
WRITTEN = ("leaderboard.md", "scores.json", "report.html")

LEAKS = {
    # team -> what the reason must say (the entry found, never its target)
    "passwd_link": "C1.csv: a symbolic link",
    "secret_link": "C1.csv: a symbolic link",
    "etc_folder": "the team folder etc_folder is a symbolic link",
    "secret_folder": "the team folder secret_folder is a symbolic link",
    "c1_dir_link": "c1: a symbolic link",
    "hard_link": "C1.csv: a hard link (the file has 2 names)",
    "other_team": "C1.csv: a symbolic link",
    "c2_link": "C2.json: a symbolic link",
    "c2_passwd": "C2.json: a symbolic link",
    "stray_link": "notes: a symbolic link",
}


@pytest.fixture(scope="module")
def leaky(tmp_path_factory):
    """Submissions with every leak of :data:`LEAKS` beside two good teams, scored once by ``harness score``."""
    root = tmp_path_factory.mktemp("leaky")
    organiser = root / "organiser"
    organiser.mkdir()
    for name in SECRET_NAMES:
        (organiser / name).write_text(SECRET_HEADER + "\n0,1\n")
    (organiser / "secret.json").write_text(SECRET_JSON)
    refs = make_references(root / "references")
    subs = root / "submissions"
    c1_team(subs, "good_c1")
    c2_team(subs, "good_c2")
    for team in LEAKS:
        if "folder" not in team:
            (subs / team).mkdir()
    (subs / "passwd_link" / "C1.csv").symlink_to("/etc/passwd")
    (subs / "secret_link" / "C1.csv").symlink_to(organiser / SECRET_NAMES[1])
    (subs / "etc_folder").symlink_to("/etc")
    (subs / "secret_folder").symlink_to(organiser)
    (subs / "c1_dir_link" / "c1").symlink_to(organiser)
    os.link(organiser / SECRET_NAMES[1], subs / "hard_link" / "C1.csv")
    (subs / "other_team" / "C1.csv").symlink_to("../good_c1/C1.csv")
    (subs / "c2_link" / "C2.json").symlink_to(organiser / "secret.json")
    (subs / "c2_passwd" / "C2.json").symlink_to("/etc/passwd")
    c1_team(subs, "stray_link")
    (subs / "stray_link" / "notes").symlink_to(organiser)
    out = root / "results"
    done = run_harness("score", subs, "--references", refs, "--out", out, "--team-plots", "0", cwd=root)
    assert done.returncode == 1, done.stderr  # some teams rejected
    records = json.loads((out / "scores.json").read_text())["records"]
    return root, out, {r["team"]: r for r in records}, done.stdout + done.stderr


def _forbidden(root: Path) -> list[str]:
    return [*ETC_LEAKS, "ORGSECRET", str(root / "organiser"), "organiser/", *SECRET_NAMES]


@pytest.mark.parametrize("team", sorted(LEAKS))
def test_each_leak_rejects_its_team_saying_what_it_found_and_nothing_of_the_target(leaky, team):
    root, _, by_team, _ = leaky
    rec = by_team[team]
    assert rec["status"] == "rejected"
    assert LEAKS[team] in rec["reason"]
    assert not [s for s in _forbidden(root) if s in rec["reason"]], rec["reason"]
    assert "passwd" not in rec["reason"] and "/etc" not in rec["reason"]


def test_the_other_teams_are_scored(leaky):
    _, _, by_team, _ = leaky
    assert by_team["good_c1"]["status"] == "ok" and by_team["good_c2"]["status"] == "ok"
    assert by_team["good_c1"]["reference"]["e"] == pytest.approx(0.0, abs=1e-12)


def test_nothing_of_the_targets_is_written_or_printed(leaky):
    root, out, _, printed = leaky
    texts = {name: (out / name).read_text() for name in WRITTEN}
    texts["output"] = printed
    etc = [n for n in os.listdir("/etc") if len(n) >= 6]
    for name, text in texts.items():
        assert not [s for s in _forbidden(root) if s in text], name
        # the names in /etc, as a listing of the folder would show them ("found PackageKit, X11, ...")
        assert not [n for n in etc if f"found {n}" in text or f", {n}," in text], name
    assert all(team in texts["leaderboard.md"] for team in LEAKS)


def test_a_fifo_or_a_badly_named_file_rejects_the_team_without_waiting(tmp_path):
    c1_team(tmp_path, "fifo")
    os.mkfifo(tmp_path / "fifo" / "C1.json")
    c1_team(tmp_path, "named")
    (tmp_path / "named" / os.fsdecode(b"caf\xe9.txt")).write_text("x")
    assert load_team(tmp_path / "fifo").rejected["c1"].startswith("C1.json: a FIFO (named pipe); send plain files")
    reason = load_team(tmp_path / "named").rejected["c1"]
    assert reason.startswith("caf\\xe9.txt: the name is not valid UTF-8")


def test_read_text_refuses_a_link_or_hard_link_even_when_called_alone(tmp_path):
    (tmp_path / "real.csv").write_text("t,ias_hz\n")
    (tmp_path / "sym.csv").symlink_to(tmp_path / "real.csv")
    os.link(tmp_path / "real.csv", tmp_path / "hard.csv")
    for name, what in (("sym.csv", "a symbolic link"), ("hard.csv", "a hard link")):
        with pytest.raises(Exception) as info:
            read_text(tmp_path / name, 1000)
        assert str(info.value).startswith(f"{name}: {what}")
    with pytest.raises(safe_files.Unsafe, match="a hard link"):
        safe_files.read_bytes(tmp_path / "real.csv", 1000)  # two names now: neither is read
    (tmp_path / "hard.csv").unlink()
    assert read_text(tmp_path / "real.csv", 1000) == "t,ias_hz\n"


def test_a_reason_quotes_a_checked_file_briefly_with_control_characters_escaped(tmp_path):
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "C1.csv").write_text("\x1b[31mred" + "x" * 200 + ",ias_hz\n0,1\n")
    reason = load_team(tmp_path / "t").rejected["c1"]
    quoted = reason.split("header is ", 1)[1].split(", expected")[0]
    assert quoted.startswith("'\\x1b[31mred") and "\x1b" not in reason
    assert len(quoted) <= 60 + 8 and quoted.endswith("...'")


@given(st.text(min_size=0, max_size=80))
def test_an_excerpt_is_short_and_printable(text):
    shown = excerpt(text)
    assert shown.isprintable() and len(shown) <= 60 + 5


@given(st.lists(st.sampled_from(["a", "b", "..", ".", "", "C1.csv"]), min_size=1, max_size=6))
def test_a_path_with_a_dotdot_component_is_refused_and_only_then(parts):
    path = "/".join(parts)
    problem = safe_files.path_problem(path)
    if path.startswith("/"):
        assert problem is not None and problem[0] == "an absolute path"
    elif ".." in parts:
        assert problem is not None and "(..)" in problem[0]
    elif not [p for p in parts if p not in ("", ".")]:
        assert problem is not None
    else:
        assert problem is None


def test_control_characters_of_a_team_s_files_never_reach_a_reason_or_name_raw(tmp_path):
    team = c1_team(tmp_path, "ansi")
    (team / "team.toml").write_text('name = "\\u001b[2Jcleared"\n')
    (team / "run.json").write_text(json.dumps({"status": "crashed", "reason": "boom \x1b[31mred\x07"}))
    entry = load_team(team)
    assert entry.name == "\\x1b[2Jcleared"
    assert entry.rejected["c1"] == "run crashed: boom \\x1b[31mred\\x07"


def test_a_code_folder_holding_a_link_or_being_one_is_never_run_and_is_scored_as_rejected(tmp_path):
    from harness import runner

    subs = tmp_path / "subs"
    for team in ("clean", "holds_link"):
        (subs / team).mkdir(parents=True)
        (subs / team / "solver.py").write_text("def solve_c1(video, out_dir):\n    pass\n")
    (subs / "holds_link" / "data").symlink_to("/etc")
    (subs / "is_link").symlink_to(subs / "clean")
    entries, results_only = runner.resolve_entries([str(subs)])
    assert [e.name for e in entries] == ["clean"]
    assert results_only == [subs / "holds_link", subs / "is_link"]
    assert load_team(subs / "holds_link").rejected[None].startswith("data: a symbolic link; submit the file itself")
    assert "is a symbolic link" in load_team(subs / "is_link").rejected[None]
