"""The results folder of ``harness score`` is replaced as one set: no stale file, and an interruption keeps the old set."""

import json

import pytest
from scoring_world import c1_team, frame_times, ias_profile, make_references

from harness import atomic
from harness.basis import load_references
from harness.errors import HarnessError
from harness.evaluate import score_submissions
from harness.results import OUTPUT_NAMES, check_out_dir, write_results


def _records(root, teams):
    refs = load_references(make_references(root / "references", noise=0.0))
    t = frame_times(300)
    subs = root / f"subs-{'-'.join(teams)}"
    for k, team in enumerate(teams):
        c1_team(subs, team, ias_profile(t) * (1 + 0.01 * (k + 1)))
    return score_submissions([subs], refs), [refs]


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_stale_report_does_not_survive_no_report(tmp_path):
    out = tmp_path / "res"
    write_results(*_records(tmp_path, ["old-team"]), out)
    assert "old-team" in (out / "report.html").read_text()
    write_results(*_records(tmp_path, ["new-team"]), out, with_report=False)
    assert _names(out) == sorted(set(OUTPUT_NAMES) - {"report.html"} | {atomic.OWNED_MARKER})
    assert [r["team"] for r in json.loads((out / "scores.json").read_text())["records"]] == ["new-team"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".res.")]  # no staging folder left


@pytest.mark.parametrize("where", ["in the block", "at the swap", "at the second rename"])
def test_an_interruption_leaves_the_old_set_complete(tmp_path, monkeypatch, where):
    out = tmp_path / "res"
    write_results(*_records(tmp_path, ["old-team"]), out)
    before = {n: (out / n).read_bytes() for n in _names(out)}
    records, bases = _records(tmp_path, ["new-team"])
    if where == "in the block":
        def write_json(path, obj):  # leaderboards already staged, scores.json interrupted
            raise KeyboardInterrupt
        monkeypatch.setattr(atomic, "write_json", write_json)
    elif where == "at the swap":
        def exchange(a, b):
            raise KeyboardInterrupt
        monkeypatch.setattr(atomic, "_exchange", exchange)
    else:
        import os
        real = os.rename
        calls = []

        def rename(a, b):
            calls.append((a, b))
            if len(calls) == 2:  # the old folder moved aside, the new one not yet in place
                raise KeyboardInterrupt
            return real(a, b)
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
        monkeypatch.setattr(atomic.os, "rename", rename)
    with pytest.raises(KeyboardInterrupt):
        write_results(records, bases, out)
    monkeypatch.undo()
    assert {n: (out / n).read_bytes() for n in _names(out)} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".res.")]


def test_no_file_by_file_moves_into_the_results_folder(tmp_path, monkeypatch):
    """An interruption after one file moved into the folder must not mix sets: there are no such moves."""
    import os
    out = tmp_path / "res"
    write_results(*_records(tmp_path, ["old-team"]), out)
    before = {n: (out / n).read_bytes() for n in _names(out)}
    real, moved = os.replace, []

    def replace(src, dst):
        if os.path.dirname(os.path.abspath(dst)) == str(out):
            moved.append(dst)
            if len(moved) == 2:
                raise KeyboardInterrupt
        return real(src, dst)
    monkeypatch.setattr(os, "replace", replace)
    try:
        write_results(*_records(tmp_path, ["new-team"]), out)
    except KeyboardInterrupt:
        monkeypatch.undo()
        assert {n: (out / n).read_bytes() for n in _names(out)} == before
    assert moved == []


def test_fallback_without_exchange_replaces_the_set(tmp_path, monkeypatch):
    out = tmp_path / "res"
    write_results(*_records(tmp_path, ["old-team"]), out)
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    write_results(*_records(tmp_path, ["new-team"]), out, with_report=False)
    assert "report.html" not in _names(out)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".res.")]


def test_a_folder_with_other_files_is_refused_untouched(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(HarnessError, match="notes.txt"):
        write_results(*_records(tmp_path, ["a"]), out)
    assert _names(out) == ["notes.txt"]


def test_early_check_and_a_link_to_a_results_folder(tmp_path):
    from harness.results import check_out_dir

    (tmp_path / "file").write_text("x")
    with pytest.raises(HarnessError, match="is a file"):
        check_out_dir(tmp_path / "file")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    with pytest.raises(HarnessError, match="notes.txt"):
        check_out_dir(tmp_path / "mine")
    check_out_dir(tmp_path / "new")
    write_results(*_records(tmp_path, ["a"]), tmp_path / "real")
    (tmp_path / "link").symlink_to(tmp_path / "real")
    write_results(*_records(tmp_path, ["b"]), tmp_path / "link", with_report=False)
    assert (tmp_path / "link").is_symlink() and "report.html" not in _names(tmp_path / "real")


def test_replaced_dir_keeps_the_umask_mode(tmp_path):
    import os
    old = os.umask(0o022)
    try:
        with atomic.replaced_dir(tmp_path / "o", ("a",)) as stage:
            (stage / "a").write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "o").stat().st_mode & 0o777 == 0o755
    assert _names(tmp_path / "o") == [atomic.OWNED_MARKER, "a"]


@pytest.mark.parametrize("make", ["a folder named like an output", "a user's own file named like an output",
                                  "a link named like an output"])
def test_a_folder_this_command_did_not_write_is_never_replaced(tmp_path, make):
    """The names alone do not make a folder the harness's: without its marker, nothing is deleted."""
    records = _records(tmp_path, ["new-team"])
    out = tmp_path / "mine"
    out.mkdir()
    if make == "a folder named like an output":
        (out / "report.html").mkdir()
        (out / "report.html" / "thesis.tex").write_text("precious\n")
    elif make == "a user's own file named like an output":
        (out / "leaderboard.md").write_text("my own notes\n")
    else:
        (tmp_path / "elsewhere.txt").write_text("precious\n")
        (out / "scores.json").symlink_to(tmp_path / "elsewhere.txt")

    def tree():
        return {str(p.relative_to(out)): (p.read_text() if p.is_file() else None) for p in out.rglob("*")}

    before = tree()
    with pytest.raises(HarnessError, match="replaced as a whole"):
        write_results(*records, out)
    assert tree() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".mine.")]  # no staging folder left


def test_an_out_path_under_a_file_is_refused_before_any_work(tmp_path):
    (tmp_path / "afile").write_text("x\n")
    with pytest.raises(HarnessError, match="is a file, not a folder"):
        check_out_dir(tmp_path / "afile" / "sub")
