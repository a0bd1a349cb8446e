"""``tools/system-deps.sh``, what ``make demo`` and ``make test`` run first: on a system without bubblewrap where
nothing may install it, one line (what is missing, the command that installs it) and exit 2, before any venv or
contest is made; silent when everything is there."""

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "tools" / "system-deps.sh"
#: An install command between backticks that names bubblewrap, e.g. `apt-get update && apt-get install -y bubblewrap`.
INSTALL_BWRAP = re.compile(r"`[^`]*install[^`]*bubblewrap[^`]*`")
#: Variables of an enclosing make (`make test`) or of the caller that would change what the script or make does.
CALLER_VARS = ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "PYTHON", "VENV")


@pytest.fixture
def bare_path(tmp_path) -> Path:
    """A PATH folder holding sh, id, make and python3 only: no bwrap, no sudo, no apt-get, no dnf."""
    folder = tmp_path / "bin"
    folder.mkdir()
    for tool in ("sh", "id", "make"):
        if shutil.which(tool):
            (folder / tool).symlink_to(shutil.which(tool))
    (folder / "python3").symlink_to(Path(sys.executable).resolve())
    return folder


def _run(argv: list[str], cwd: Path, path: Path | str, **env: str) -> tuple[subprocess.CompletedProcess, float]:
    env = {k: v for k, v in os.environ.items() if k not in CALLER_VARS} | env | {"PATH": str(path)}
    start = time.monotonic()
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    return done, time.monotonic() - start


def test_without_bubblewrap_the_script_says_how_to_install_it(tmp_path, bare_path):
    done, elapsed = _run(["/bin/sh", str(SCRIPT), "demo"], tmp_path, bare_path)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "bubblewrap (bwrap) is not installed" in done.stderr, done.stderr
    assert INSTALL_BWRAP.search(done.stderr), done.stderr
    assert elapsed < 10


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed: `make demo` cannot be run")
@pytest.mark.parametrize("target", ["demo", "test"])
def test_make_stops_before_the_venv_and_the_contest(tmp_path, bare_path, target):
    checkout = tmp_path / "checkout"       # what make reads before its first recipe
    checkout.mkdir()
    shutil.copy(REPO / "Makefile", checkout)
    shutil.copy(REPO / "pyproject.toml", checkout)
    shutil.copytree(REPO / "tools", checkout / "tools")
    done, elapsed = _run([str(bare_path / "make"), target], checkout, bare_path)
    assert done.returncode == 2, done.stderr
    ours = [line for line in done.stderr.splitlines() if not line.startswith("make: ")]  # make adds `*** Error 2`
    assert len(ours) == 1 and ours[0].startswith("tools/system-deps.sh: bubblewrap (bwrap) is not installed"), ours
    assert INSTALL_BWRAP.search(ours[0])
    assert ("chromium is not installed" in ours[0]) == (target == "test")
    assert sorted(p.name for p in checkout.iterdir()) == ["Makefile", "pyproject.toml", "tools"]  # no demo/, .venv/
    assert elapsed < 10


def test_a_bubblewrap_older_than_0_8_is_refused(tmp_path, bare_path):
    old = bare_path / "bwrap"              # a stand-in that only answers --version, as bubblewrap 0.6 would
    old.write_text("#!/bin/sh\necho bubblewrap 0.6.1\n")
    old.chmod(0o755)
    done, _ = _run(["/bin/sh", str(SCRIPT), "demo"], tmp_path, bare_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "bubblewrap 0.6.1" in done.stderr and "older than 0.8" in done.stderr and "--disable-userns" in done.stderr
