"""``tools/system-deps.sh``, what ``make demo`` and ``make test`` run first: on a system without bubblewrap where
nothing may install it, one line (what is missing, the command that installs it) and exit 2, before any venv or
contest is made; silent when everything is there."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "tools" / "system-deps.sh"
#: An install command between backticks that names bubblewrap, e.g. `apt-get update && apt-get install -y bubblewrap`.
INSTALL_BWRAP = re.compile(r"`[^`]*install[^`]*bubblewrap[^`]*`")
#: Variables of an enclosing make (`make test`) or of the caller that would change what the script, make or pytest do.
CALLER_VARS = ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "PYTHON", "VENV", "HARNESS_SKIP_SANDBOX_TESTS",
               "HARNESS_SKIP_BROWSER_TESTS")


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


def _run(argv: list[str], cwd: Path, path: Path | str, **env: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in CALLER_VARS} | env | {"PATH": str(path)}
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_without_bubblewrap_the_script_says_how_to_install_it(tmp_path, bare_path):
    done = _run(["/bin/sh", str(SCRIPT), "demo"], tmp_path, bare_path)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "bubblewrap (bwrap) is not installed" in done.stderr, done.stderr
    assert INSTALL_BWRAP.search(done.stderr), done.stderr


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed: `make demo` cannot be run")
@pytest.mark.parametrize("target", ["demo", "test"])
def test_make_stops_before_the_venv_and_the_contest(tmp_path, bare_path, target):
    checkout = tmp_path / "checkout"       # what make reads before its first recipe
    checkout.mkdir()
    shutil.copy(REPO / "Makefile", checkout)
    shutil.copy(REPO / "pyproject.toml", checkout)
    shutil.copytree(REPO / "tools", checkout / "tools")
    done = _run([str(bare_path / "make"), target], checkout, bare_path)
    assert done.returncode == 2, done.stderr
    ours = [line for line in done.stderr.splitlines() if not line.startswith("make: ")]  # make adds `*** Error 2`
    assert len(ours) == 1 and ours[0].startswith("tools/system-deps.sh: bubblewrap (bwrap) is not installed"), ours
    assert INSTALL_BWRAP.search(ours[0])
    assert ("chromium is not installed" in ours[0]) == (target == "test")
    assert sorted(p.name for p in checkout.iterdir()) == ["Makefile", "pyproject.toml", "tools"]  # no demo/, .venv/


def test_a_bubblewrap_older_than_0_8_is_refused(tmp_path, bare_path):
    old = bare_path / "bwrap"              # a stand-in that only answers --version, as bubblewrap 0.6 would
    old.write_text("#!/bin/sh\necho bubblewrap 0.6.1\n")
    old.chmod(0o755)
    done = _run(["/bin/sh", str(SCRIPT), "demo"], tmp_path, bare_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "bubblewrap 0.6.1" in done.stderr and "older than 0.8" in done.stderr and "--disable-userns" in done.stderr


@pytest.mark.needs_sandbox
def test_silent_when_everything_is_there(tmp_path):
    # --check: never installs, so the test cannot change the machine whatever it finds
    done = _run(["/bin/sh", str(SCRIPT), "--check", "demo"], tmp_path, os.environ["PATH"])
    assert (done.returncode, done.stdout, done.stderr) == (0, "", "")


@pytest.mark.slow
def test_sandbox_tests_fail_without_bubblewrap_unless_skipped_by_name(bare_path):
    """tests/conftest.py: a ``needs_sandbox`` test fails with the script's line; HARNESS_SKIP_SANDBOX_TESTS=1 skips."""
    pytest_argv = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q",
                   "tests/test_sandbox_unit.py::test_bwrap_command_hides_the_host"]
    failed = _run(pytest_argv, REPO, bare_path)
    assert failed.returncode == 1, failed.stdout
    assert re.search(r"tools/system-deps.sh: bubblewrap \(bwrap\) is not installed; install with `[^`]+`; "
                     r"or set HARNESS_SKIP_SANDBOX_TESTS=1 to skip the sandbox tests", failed.stdout), failed.stdout
    skipped = _run(pytest_argv, REPO, bare_path, HARNESS_SKIP_SANDBOX_TESTS="1")
    assert skipped.returncode == 0, skipped.stdout
    assert "1 sandbox test skipped: HARNESS_SKIP_SANDBOX_TESTS=1" in skipped.stdout
