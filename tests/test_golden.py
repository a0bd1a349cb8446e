"""Golden files: what ``harness score`` writes on the tiny contest, pinned byte for byte (tests/golden/).

A fixed, fast scenario: the tiny contest and its references (tests/conftest.py); the submission template,
run in the real sandbox on both challenges; result-only teams made from the truth (an exact C1 series with
exact estimates, the same series two frames late, C2 modes and a shutter rate); and a folder without results,
rejected. What varies from run to run or machine to machine is replaced by a placeholder, nothing else
(:func:`normalised`): a change of any other byte fails with a diff, and ``pytest --update-golden`` rewrites the
files when the change is meant.
"""

from __future__ import annotations

import itertools
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from harness_cli import run_harness

ROOT = Path(__file__).resolve().parents[1]

#: Fields of run.json (and of the runs in scores.json) that a run measures or the machine decides.
VOLATILE_FIELDS = ("wall_s", "cpu_s", "peak_mem_bytes", "enforcement", "enforcement_note", "cache_key",
                   "harness_version", "started_utc")
#: The leaderboards' run cell: wall time and peak memory ("0.3 s, 15 MiB").
RUN_CELL = re.compile(r"\d+(\.\d+)? s, \d+ MiB")


def normalised(text: str, folders: dict[str, Path]) -> str:
    """``text`` with each folder of ``folders`` (placeholder -> path) as its placeholder, each
    :data:`VOLATILE_FIELDS` value (but a ``limits`` table's) as ``"<volatile>"`` and each run cell as ``<run>``; in a
    Markdown table with run cells, the padding collapsed (it follows the widest cell, which a run cell changes)."""
    for placeholder, folder in folders.items():
        text = text.replace(str(folder), placeholder)
    fields = "|".join(VOLATILE_FIELDS)
    parts = re.split(r'("limits": \{[^{}]*\})', text)          # the contest's limits, kept as they are
    text = "".join(part if part.startswith('"limits"') else
                   re.sub(rf'("(?:{fields})": )("[^"]*"|[^,\n}}]+)', r'\1"<volatile>"', part) for part in parts)
    text = RUN_CELL.sub("<run>", text)
    out = []
    for is_table, block in itertools.groupby(text.splitlines(keepends=True), key=lambda line: line.startswith("|")):
        block = list(block)
        if is_table and any("<run>" in line for line in block):
            block = [re.sub(r" *\| *", " | ", re.sub(r"-{3,}", "---", line.rstrip("\n"))).strip() + "\n"
                     for line in block]
        out += block
    return "".join(out)


def write_teams(subs: Path, contest: Path) -> None:
    shutil.copytree(ROOT / "submissions" / "_template", subs / "template")
    frames = np.genfromtxt(contest / "truth" / "C1_frames.csv", delimiter=",", names=True)
    params = json.loads((contest / "truth" / "C1_params.json").read_text())
    for team, values in (("exact", frames["ias_hz"]), ("late", np.r_[frames["ias_hz"][:2], frames["ias_hz"][:-2]])):
        (subs / team).mkdir(parents=True)
        (subs / team / "C1.csv").write_text("t,ias_hz\n" + "".join(f"{t:.6f},{v:.6f}\n"
                                                                   for t, v in zip(frames["t"], values)))
    (subs / "exact" / "C1.json").write_text(json.dumps({k: params[k] for k in
                                                        ("f_sh_hz", "scan_direction", "n_blades", "n_holes")}))
    (subs / "modes").mkdir()
    (subs / "modes" / "C2.json").write_text('{"modes_hz": {"direct": 58.5, "shadow": 55.2}, "shutter_hz": 35000.0}')
    (subs / "notes_only").mkdir()
    (subs / "notes_only" / "notes.txt").write_text("no results, sorry\n")


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_what_harness_score_writes_on_the_tiny_contest(tiny_contest, tmp_path, golden):
    write_teams(tmp_path / "subs", tiny_contest)
    out = run_harness("score", "subs", "--contest", tiny_contest, "--references", tiny_contest / "references",
                      "--runs", "runs", "--out", "results", "--no-baselines", "--no-report", cwd=tmp_path)
    assert out.returncode == 1, out.stderr        # notes_only is rejected
    folders = {"<contest>": tiny_contest, "<tmp>": tmp_path}
    for name, path in (("scores.json", "results/scores.json"), ("leaderboard.md", "results/leaderboard.md"),
                       ("table2.md", "results/table2.md"), ("run.json", "runs/submissions/template/c1/run.json")):
        golden(name, normalised((tmp_path / path).read_text(encoding="utf-8"), folders))


def test_the_normaliser_replaces_only_what_varies():
    run = ('{\n  "wall_s": 0.2512,\n  "out_dir": "/tmp/x/runs/c1",\n  "enforcement_note": "",\n'
           '  "limits": {\n    "wall_s": 900.0\n  },\n  "cache_key": "26ab",\n  "exit_code": 0\n}\n')
    assert normalised(run, {"<tmp>": Path("/tmp/x")}) == (
        '{\n  "wall_s": "<volatile>",\n  "out_dir": "<tmp>/runs/c1",\n  "enforcement_note": "<volatile>",\n'
        '  "limits": {\n    "wall_s": 900.0\n  },\n  "cache_key": "<volatile>",\n  "exit_code": 0\n}\n')
    table = "| team   | run             |\n|--------|-----------------|\n| a      | 12.3 s, 150 MiB |\n"
    assert normalised(table, {}) == "| team | run |\n| --- | --- |\n| a | <run> |\n"
    other = "text\n| team   | E   |\n|--------|-----|\n| a      | 1.2 |\n"
    assert normalised(other, {}) == other       # no run cells: kept byte for byte
