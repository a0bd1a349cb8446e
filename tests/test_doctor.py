"""`harness doctor`: what this machine gives the sandbox, exit 0 only when a contest can run as documented."""

from __future__ import annotations

from pathlib import Path

import pytest
from harness_cli import run_harness

from harness import cgroups, cli, sandbox
from cgroup_fake import fake_host

REPO = Path(__file__).resolve().parents[1]
needs_bwrap = pytest.mark.needs_sandbox  # tests/conftest.py: fails if bubblewrap cannot run


def doctor(path: str | None = None):
    env = {"PYTHONPATH": str(REPO)} | ({} if path is None else {"PATH": path})
    return run_harness("doctor", cwd="/", env=env, timeout=60)


@needs_bwrap
def test_doctor_on_this_machine():
    p = doctor()
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    assert all(len(line) <= 120 for line in lines), lines
    labels = [line.split()[0] for line in lines if not line.startswith(" ")]
    assert labels[:2] == ["bubblewrap", "user"] and "enforcement" in labels and "chromium" in labels
    assert f"{sandbox.bwrap_path()} " in lines[0] and "0.8 or later: ok" in lines[0]
    enforcement = next(line for line in lines if line.startswith("enforcement"))
    assert enforcement.split()[1].rstrip(":") in ("cgroup-v1", "cgroup-v2")
    assert lines[-1].startswith("ok: ")


def test_doctor_without_bubblewrap_names_it_and_the_fix(tmp_path):
    p = doctor(path=str(tmp_path))                     # an empty folder: no bwrap on PATH
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("harness doctor: error: ")
    assert "bubblewrap (bwrap) is not installed" in p.stderr and "apt-get install bubblewrap" in p.stderr
    assert p.stdout.splitlines()[0].split(None, 1) == ["bubblewrap", "not found on PATH"]


@needs_bwrap
def test_doctor_without_cgroup_limits_says_refused_and_how_to_fix(tmp_path, monkeypatch, capsys):
    host = fake_host(tmp_path, "/user.slice/user-1000.slice/session-1.scope")     # not writable, no systemd
    monkeypatch.setattr(cgroups.CgroupHost, "detect", classmethod(lambda cls: host))
    assert cli.main(["doctor"]) == 2
    out, err = capsys.readouterr()
    assert "enforcement      refused (rlimit (weak) with --allow-weak-limits): no writable cgroup" in out
    assert err.count("\n") == 1 and "not writable (Permission denied)" in err and "Delegate=yes" in err
