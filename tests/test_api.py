"""The Python API (docs/api.md): cheap to import, every function exported and documented, the same results as the
commands, and the docs' session runs as written."""

import json
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import harness
from scoring_world import c1_team, c2_team, make_contest, make_references, run_harness

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "api.md"
HEAVY = ("numpy", "scipy", "matplotlib", "pandas", "av", "cv2")


def _python(code: str, cwd: Path | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=timeout)


def test_import_harness_loads_no_numpy_until_an_api_name_is_used():
    code = ("import sys, harness\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules), 'harness.api' in sys.modules)\n"
            "harness.score\n"
            "print('harness.api' in sys.modules, 'numpy' in sys.modules)\n"
            # the reference methods' SciPy (about a second of CPU) only for a command that computes references
            "print(sorted(m for m in ('scipy.signal', 'scipy.stats', 'harness.references.outputs') if m in sys.modules))\n")
    p = _python(code)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines() == ["[] False", "True True", "[]"]


@pytest.mark.parametrize("name", harness.API_FUNCTIONS)
def test_each_api_function_is_exported_with_a_numpy_docstring(name):
    assert name in harness.__all__ and name in dir(harness)
    function = getattr(harness, name)
    assert callable(function)
    doc = function.__doc__ or ""
    for section in ("Parameters", "Returns"):
        assert re.search(rf"^\s*{section}\n\s*-{{{len(section)}}}$", doc, re.M), f"{name}: no {section} section"


def test_each_api_type_is_exported_and_unknown_names_are_attribute_errors():
    for name in harness.API_TYPES:
        assert name in harness.__all__ and isinstance(getattr(harness, name), type)
    assert harness.HarnessError is __import__("harness.errors").errors.HarnessError
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        harness.nothing_here  # noqa: B018


def test_no_api_name_is_shadowed_by_a_module_of_the_package():
    modules = {m.name for m in pkgutil.iter_modules(harness.__path__)}
    assert not modules & set(harness.__all__)


def test_the_docs_table_has_one_row_per_api_function():
    rows = [line for line in DOC.read_text().splitlines() if line.startswith("| `harness.")]
    named = [re.match(r"\| `harness\.(\w+)\(", row) for row in rows]
    assert [m.group(1) for m in named if m] == list(harness.API_FUNCTIONS)


@pytest.fixture
def world(tmp_path):
    refs = make_references(tmp_path / "refs")
    contest = make_contest(tmp_path / "contest")
    subs = tmp_path / "submissions"
    c1_team(subs, "good_c1")
    c2_team(subs, "good_c2", track=True)
    (subs / "empty").mkdir()
    return tmp_path, refs, contest, subs


def test_score_writes_what_harness_score_writes(world, capsys):
    root, refs, contest, subs = world
    scored = harness.score([subs], contest=contest, references=refs, out_dir=root / "api", baselines=False,
                           with_report=False)
    cli = run_harness("score", subs, "--contest", contest, "--references", refs, "--out", root / "cli",
                      "--no-baselines", "--no-report", cwd=root, capsys=capsys)
    assert cli.returncode == 1 and scored.n_rejected == 1  # the empty folder
    assert sorted(scored.paths) == ["leaderboard.csv", "leaderboard.md", "scores.json", "table2.md"]
    for name in scored.paths:
        assert scored.paths[name].read_text() == (root / "cli" / name).read_text(), name
    assert all(isinstance(r, harness.TeamScore) for r in scored.records)
    assert [b.name for b in scored.bases] == ["reference", "truth"] and scored.contest.name == "tiny-test"
    assert scored.runs == () and scored.notes == ()
    assert harness.render_table2(scored) in cli.stdout


def test_score_without_references_notes_the_truth_only_and_writes_nothing(world, monkeypatch, capsys):
    root, _, contest, subs = world
    monkeypatch.chdir(root)
    heard = []
    scored = harness.score([subs], contest=contest, baselines=False, on_note=heard.append)
    assert scored.paths == {} and not (root / "results").exists()
    assert [n.kind for n in heard] == ["truth_only"] and scored.notes == tuple(heard)
    assert [b.name for b in scored.bases] == ["truth"]
    cli = run_harness("score", subs, "--contest", contest, "--no-baselines", "--no-report", cwd=root, capsys=capsys)
    assert f"harness score: {heard[0].text}\n" in cli.stderr


def test_a_user_error_is_a_harness_error_before_anything_is_written(world):
    root, refs, _, subs = world
    with pytest.raises(harness.HarnessError, match="inside the submissions folder"):
        harness.score([subs], references=refs, out_dir=subs / "results")
    with pytest.raises(harness.HarnessError, match="--scale 5 is outside"):
        harness.synthesize(root / "never", "tiny", scale=5)
    assert not (root / "never").exists() and not (subs / "results").exists()


def _session(doc: Path) -> str:
    """The fenced python blocks of ``doc``, in order, as one script."""
    return "\n".join(re.findall(r"^```python\n(.*?)^```$", doc.read_text(), re.M | re.S))


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_the_docs_session_runs_as_written(tmp_path):
    script = _session(DOC)
    assert "harness.synthesize" in script and "harness.build_report" in script
    p = _python(script, cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "c1_single_frame c1 ok" in p.stdout and "--scale 5 is outside" in p.stdout
    scores = json.loads((tmp_path / "results" / "scores.json").read_text())
    assert [(r["team"], r["status"]) for r in scores["records"]] == [("c1_single_frame", "ok")]
    assert (tmp_path / "report.html").stat().st_size > 10_000
    assert (tmp_path / "runs" / "baselines" / "c1_single_frame" / "c1" / "run.json").is_file()
