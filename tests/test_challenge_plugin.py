"""A challenge is one module: a toy third one (``tests/challenges/led.py``) goes through the whole pipeline.

Dropped into ``HARNESS_CHALLENGE_PATH``, the LED challenge is synthesised, run in
the sandbox, scored against the truth, printed in the leaderboard and drawn in
the report; nothing of the harness names it. And outside ``harness/challenges/``
(and the solvers, which each solve one challenge) no code compares a name with
``"c1"`` or ``"c2"``.
"""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import pytest
from harness_cli import run_harness

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = Path(__file__).parent / "challenges"

SOLVER = '''
NAME = "Blink counter"
METHOD = "peak of the mean brightness's spectrum"


def solve_led(video, out_dir):
    import json

    import numpy as np

    from harness.io import iter_frames, probe

    x = np.array([img.mean() for _, _, img in iter_frames(video, gray=True)])
    n = 1 << 15
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size), n))
    blink_hz = np.argmax(spectrum) * probe(video).fps / n
    (out_dir / "LED.json").write_text(json.dumps({"blink_hz": float(blink_hz)}))
'''


def _harness(*args, cwd: Path):
    return run_harness(*args, cwd=cwd, env={"HARNESS_CHALLENGE_PATH": str(PLUGINS)})


@pytest.mark.slow
def test_a_third_challenge_dropped_into_the_search_path_runs_end_to_end(tmp_path):
    contest = tmp_path / "contest"
    run = _harness("synth", contest, "--preset", "tiny", "--challenge", "led", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert (contest / "videos" / "LED_mute.mp4").is_file() and (contest / "truth" / "LED_params.json").is_file()
    team = tmp_path / "subs" / "blinky"
    team.mkdir(parents=True)
    (team / "solver.py").write_text(textwrap.dedent(SOLVER))
    run = _harness("score", tmp_path / "subs", "--contest", contest, "--runs", tmp_path / "runs",
                   "--out", tmp_path / "results", cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    record = json.loads((tmp_path / "runs" / "submissions" / "blinky" / "led" / "run.json").read_text())
    assert record["status"] == "ok" and record["isolation"] == "bwrap"
    assert "LED (blinking light): blink frequency error" in run.stdout and "blinky" in run.stdout
    (rec,) = [r for r in json.loads((tmp_path / "results" / "scores.json").read_text())["records"]
              if r["challenge"] == "led"]
    assert rec["status"] == "ok" and rec["truth"]["abs_rel_err"] < 0.01
    assert "LED (blinking light)" in (tmp_path / "results" / "leaderboard.md").read_text()
    page = (tmp_path / "results" / "report.html").read_text()
    assert re.search(r'id="led-figure"[^>]*src="data:image/png;base64,', page) and 'id="led-leaderboard"' in page


def test_the_registry_knows_the_built_in_challenges_and_finds_a_dropped_one(monkeypatch):
    from harness import challenges

    assert challenges.names() == ("c1", "c2")
    monkeypatch.setenv(challenges.SEARCH_PATH_ENV, str(PLUGINS))
    assert challenges.names() == ("c1", "c2", "led")
    assert challenges.get("led").result_file == "LED.json"


#: A comparison of something with a challenge's name, as code that branches on it writes it.
BRANCH = re.compile(r"""[=!]=\s*["']c[12]["']|["']c[12]["']\s*[=!]=|\bin\s*\(\s*["']c1["']\s*,\s*["']c2["']""")


def test_no_code_outside_the_challenges_branches_on_a_challenge_name():
    found = []
    for path in sorted((ROOT / "harness").rglob("*.py")):
        if "challenges" in path.relative_to(ROOT / "harness").parts:
            continue
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if BRANCH.search(line):
                found.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not found, "\n".join(found)
    assert BRANCH.search('if challenge == "c2":') and BRANCH.search("x in ('c1', 'c2')")  # the pattern bites
