import pytest

from harness import atomic


def test_staged_dir_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic.staged_dir(out) as stage:
            (stage / "keep.txt").write_text("new")
            (stage / "a.csv").write_text("x")
            raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "old"


def test_staged_dir_moves_everything_on_success(tmp_path):
    with atomic.staged_dir(tmp_path / "o") as stage:
        (stage / "sub").mkdir()
        (stage / "sub" / "b.txt").write_text("b")
        (stage / "a.txt").write_text("a")
    assert sorted(p.relative_to(tmp_path / "o").as_posix() for p in (tmp_path / "o").rglob("*")) == [
        "a.txt", "sub", "sub/b.txt"]


def test_write_json_refuses_nan(tmp_path):
    with pytest.raises(ValueError):
        atomic.write_json(tmp_path / "x.json", {"e": float("nan")})
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_the_umask_mode_not_0600(tmp_path):
    import os
    old = os.umask(0o022)
    try:
        p = atomic.write_text(tmp_path / "r.html", "x")
    finally:
        os.umask(old)
    assert (p.stat().st_mode & 0o777) == 0o644
