import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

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


def test_exclusive_lets_one_holder_in_at_a_time_and_removes_its_lock(tmp_path):
    inside, most, order = [0], [0], []
    gate = threading.Lock()

    def hold(name):
        with atomic.exclusive(tmp_path / "runs" / "c1", poll_s=0.001):
            with gate:
                inside[0] += 1
                most[0] = max(most[0], inside[0])
            time.sleep(0.02)
            order.append(name)
            with gate:
                inside[0] -= 1

    threads = [threading.Thread(target=hold, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert most[0] == 1 and sorted(order) == list(range(8))
    assert list((tmp_path / "runs").iterdir()) == []


def test_exclusive_waits_for_a_holder_in_another_process_and_not_for_a_killed_one(tmp_path):
    final = tmp_path / "c1"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from harness import atomic
        with atomic.exclusive({str(final)!r}):
            print("held", flush=True)
            time.sleep(60)
        """)], stdout=subprocess.PIPE, text=True, cwd=Path(__file__).resolve().parents[1])
    try:
        assert holder.stdout.readline().strip() == "held"
        cancel = threading.Event()
        threading.Timer(0.3, cancel.set).start()
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            with atomic.exclusive(final, cancel=cancel):
                pytest.fail("the lock was taken while another process held it")
        assert time.monotonic() - t0 >= 0.25
        holder.kill()
        holder.wait()
        with atomic.exclusive(final) as lock:  # the kernel let go of a killed holder's lock
            assert lock.is_file()
        assert not lock.exists()
    finally:
        holder.kill()
        holder.wait()


def test_exclusive_runs_unlocked_on_a_file_system_without_flock(tmp_path, monkeypatch):
    import errno
    import fcntl

    def refuse(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", refuse)
    with atomic.exclusive(tmp_path / "c1"):
        (tmp_path / "ran").write_text("yes")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ran"]  # ran, and no lock file left
