"""What `harness score` and `harness demo` print fits 120 columns; `--wide` prints every column."""

import re
import shlex

import pytest
from scoring_world import (LONG_NAME, LONG_REASON, c2_team, make_references, overlong_lines, run_harness,
                           wide_world)

from harness import leaderboard
from harness.basis import load_references
from harness.commands.demo import command_lines
from harness.evaluate import score_submissions

WIDTH = leaderboard.CONSOLE_WIDTH


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    return tmp_path_factory.mktemp("console")


def _score(world, out, *extra, capsys):
    subs = world / "submissions"
    if not subs.exists():
        wide_world(world)
    return run_harness("score", subs, "--contest", world / "contest", "--out", world / out, "--no-report", *extra,
                       cwd=world, capsys=capsys)


def _under(lines, row_start):
    """The row starting with ``row_start`` (after the rank) and the indented lines under it, joined."""
    at = next(k for k, line in enumerate(lines) if line.lstrip().startswith(row_start))
    under = []
    for line in lines[at + 1:]:
        if not line.startswith(" " * 8):
            break
        under.append(line.strip())
    return lines[at], " ".join(under)


def test_harness_score_prints_at_most_120_columns_with_reasons_under_their_rows(world, capsys):
    run = _score(world, "narrow", capsys=capsys)
    assert run.returncode == 1
    lines = run.stdout.splitlines()
    assert overlong_lines(run.stdout, world) == [] and overlong_lines(run.stderr, world) == []
    assert any(len(line) > 100 for line in lines)  # the width is used
    row, under = _under(lines, "-  crashy")
    assert row.split() == ["-", "crashy", "rejected"]
    assert " ".join(under.split()) == " ".join(f"rejected: run crashed: {LONG_REASON}".split())
    row, under = _under(lines, "-  short")
    assert under.startswith("rejected: C1.csv: against reference: does not cover the video")
    row, under = _under(lines, "2  partial")
    assert row.split()[-1] == "ok" and under.startswith("note: C2.csv not scored")
    assert _under(lines, "3  weakling")[0].endswith("ok, rlimit (weak)")
    shown = re.search(r"  (The Extraordinarily.*?)\.\.\.  ", run.stdout)
    assert shown and LONG_NAME.startswith(shown.group(1)) and LONG_NAME not in run.stdout
    assert run.stdout.count(leaderboard.WIDE_HINT) == 2
    assert "RMS rev/s" not in run.stdout and "E % ref" in run.stdout and "mean mode err % truth" in run.stdout


def test_wide_prints_every_column_and_writes_the_same_files(world, capsys):
    narrow = _score(world, "narrow2", capsys=capsys)
    wide = _score(world, "wide", "--wide", capsys=capsys)
    assert wide.returncode == narrow.returncode == 1
    for header in ("RMS rev/s (ref / truth)", "E at lag % (ref / truth)", "f_sh err % (ref / truth)",
                   "track E % (ref / truth)", "run", LONG_NAME):
        assert header in wide.stdout, header
    crashy = next(line for line in wide.stdout.splitlines() if " crashy " in line)
    assert crashy.rstrip().endswith(f"rejected: run crashed: {' '.join(LONG_REASON.split())}")
    assert leaderboard.WIDE_HINT not in wide.stdout
    for name in ("leaderboard.md", "leaderboard.csv", "scores.json", "table2.md"):
        assert (world / "wide" / name).read_bytes() == (world / "narrow2" / name).read_bytes(), name


def test_c2_drops_the_mode_columns_before_cutting_names_short(tmp_path):
    refs = load_references(make_references(tmp_path / "references"))
    for k in range(2):
        c2_team(tmp_path / "subs", f"team{k}")
        (tmp_path / "subs" / f"team{k}" / "team.toml").write_text(f'[team]\nname = "{k} {LONG_NAME[:50]}"\n')
    records = score_submissions([tmp_path / "subs"], refs)
    roomy = leaderboard.render_narrow(records, 120)
    assert "direct Hz" in roomy and f"1 {LONG_NAME[:50]}" in roomy
    tight = leaderboard.render_narrow(records, 70)  # the names would have fewer than MIN_NAME_CHARS with the modes
    assert max(map(len, tight.splitlines())) <= 70 and "direct Hz" not in tight
    assert "0 The Extraordinarily" in tight and f"0 {LONG_NAME[:50]}" not in tight


def test_narrow_grid_cuts_names_and_wraps_under_the_name_column():
    rows = [["1", "x" * 200, "ok"], ["-", "short", "rejected"]]
    text = leaderboard.narrow_grid(["rank", "team", "status"], rows, [[], ["rejected: " + "why " * 100]], 60)
    lines = text.splitlines()
    assert max(map(len, lines)) <= 60
    assert lines[2].split()[1] == "x" * (len(lines[2].split()[1]) - 3) + "..."
    indent = " " * (re.match(r"-+  ", lines[1]).end() + 2)  # a little in from the team column
    under = lines[4:]
    assert under[0].startswith(indent + "rejected: why") and len(under) > 1
    assert all(line.startswith(indent + "why") for line in under[1:])


def test_demo_echoes_a_long_command_on_continued_lines():
    argv = ["score", "/a/very/long/path/" + "deep/" * 15 + "submissions", "--contest", "/x/y/contest dir",
            "--runs", "/x/y/runs", "--out", "/x/y/" + "results/" * 8, "-j", "2"]
    text = command_lines(argv)
    lines = text.splitlines()
    assert len(lines) > 1 and max(map(len, lines)) <= WIDTH
    assert all(line.endswith(" \\") for line in lines[:-1])
    assert "--contest '/x/y/contest dir'" in text  # an option on the line of its value, quoted for the shell
    assert shlex.split(text.replace(" \\\n", " "))[1:] == ["harness", *argv]
