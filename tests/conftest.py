"""What the tests share: what they need from the system, the synthetic contests, and the golden files.

What the system must provide: bubblewrap (tests marked ``needs_sandbox``) and chromium (``needs_browser``).
``make test`` installs both first (``tools/system-deps.sh test``), so a marked test whose tool is unavailable
FAILS, with the line that script prints: what is missing and the command that installs it. Setting
``HARNESS_SKIP_SANDBOX_TESTS=1`` or ``HARNESS_SKIP_BROWSER_TESTS=1`` skips those tests instead, and the terminal
summary says how many were skipped and by which variable.

Synthetic contests (``tiny_contest``, ``synthetic_contest(preset, ...)``) are made once per test run, in the
session's temporary folder; a test must not change one: it copies it first (``shutil.copytree``).

Golden files (``tests/golden/``, the ``golden`` fixture): ``pytest --update-golden`` rewrites them from what the
code writes now; without it, a difference fails the test with a diff.
"""

from __future__ import annotations

import collections
import difflib
import functools
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from harness_cli import run_harness

from harness import sandbox
from harness.synth.contest import synthesize

SYSTEM_DEPS = Path(__file__).resolve().parents[1] / "tools" / "system-deps.sh"
GOLDEN = Path(__file__).resolve().parent / "golden"

#: marker -> (what its tests are called in messages, the variable that skips them, the system-deps.sh target)
NEEDS = {
    "needs_sandbox": ("sandbox", "HARNESS_SKIP_SANDBOX_TESTS", "demo"),
    "needs_browser": ("browser", "HARNESS_SKIP_BROWSER_TESTS", "test"),
}

_skipped: collections.Counter[str] = collections.Counter()


def chromium_path() -> str | None:
    """The browser of the report tests (Debian's ``chromium``, elsewhere often ``chromium-browser``), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="session")
def chromium() -> str | None:
    """The browser's path, for the tests marked ``needs_browser`` (set up only when it is there)."""
    return chromium_path()


@functools.cache
def unavailable(marker: str) -> str | None:
    """None when what ``marker`` needs is here; else one line: what is missing and the command that installs it.

    The line is the one ``tools/system-deps.sh --check`` prints (it never installs anything); the harness' own
    reason when the script finds nothing wrong.
    """
    if marker == "needs_sandbox":
        ok, why = sandbox.bwrap_status()
        if ok:
            return None
    elif chromium_path():
        return None
    else:
        why = "chromium is not installed"
    check = subprocess.run(["/bin/sh", str(SYSTEM_DEPS), "--check", NEEDS[marker][2]], capture_output=True,
                           text=True, cwd=SYSTEM_DEPS.parents[1], env=dict(os.environ, VENV=sys.prefix), timeout=60)
    line = check.stderr.strip()
    return line if check.returncode and line and "\n" not in line else why


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    for marker, (what, opt_out, _) in NEEDS.items():
        if item.get_closest_marker(marker) is None:
            continue
        if os.environ.get(opt_out) == "1":
            _skipped[marker] += 1
            pytest.skip(f"{opt_out}=1")
        line = unavailable(marker)
        if line is not None:
            pytest.fail(f"{line}; or set {opt_out}=1 to skip the {what} tests", pytrace=False)


def pytest_terminal_summary(terminalreporter) -> None:
    for marker, n in _skipped.items():
        what, opt_out, _ = NEEDS[marker]
        terminalreporter.write_line(f"{n} {what} test{'s' * (n != 1)} skipped: {opt_out}=1")


# ------------------------------------------------------------------------------------------ synthetic contests


@pytest.fixture(scope="session")
def tiny_contest(tmp_path_factory) -> Path:
    """The tiny synthetic contest (seed 0, both challenges) and its references, made as a user makes them:
    ``harness synth DIR --preset tiny``, then ``harness references DIR`` (into ``DIR/references``)."""
    folder = tmp_path_factory.mktemp("tiny") / "contest"
    run_harness("synth", folder, "--preset", "tiny", check=True)
    run_harness("references", folder, check=True)
    return folder


@pytest.fixture(scope="session")
def synthetic_contest(tmp_path_factory):
    """``synthetic_contest(preset, seed=0, **knobs)``: :func:`harness.synth.contest.synthesize`'s folder, made once
    per test run for each set of arguments (``challenges``, ``storage``, ``frame_jitter_s``, ``scale``...)."""
    made: dict[tuple, Path] = {}

    def get(preset: str, *, seed: int = 0, **knobs) -> Path:
        key = (preset, seed, *sorted(knobs.items()))
        if key not in made:
            knobs_named = (k + re.sub(r"[^\w.]+", "", str(v)) for k, v in sorted(knobs.items()))
            name = "-".join([preset, f"seed{seed}", *knobs_named])
            made[key] = synthesize(tmp_path_factory.mktemp(name) / "contest", preset, seed=seed, **knobs)
        return made[key]

    return get


# ------------------------------------------------------------------------------------------ golden files


def pytest_addoption(parser) -> None:
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite tests/golden/ from what the code writes now, instead of comparing")


@pytest.fixture
def golden(request):
    """``golden(name, text)``: ``text`` must equal ``tests/golden/<name>`` (a diff fails the test), unless
    ``--update-golden``, which writes it there."""
    update = request.config.getoption("--update-golden")

    def check(name: str, text: str) -> None:
        path = GOLDEN / name
        if update:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            return
        if not path.is_file():
            pytest.fail(f"no golden file {path}; write it with `pytest --update-golden`", pytrace=False)
        want = path.read_text(encoding="utf-8")
        if text != want:
            diff = difflib.unified_diff(want.splitlines(keepends=True), text.splitlines(keepends=True),
                                        f"tests/golden/{name}", f"{name} as written now")
            pytest.fail(f"{name} differs from its golden file (`pytest --update-golden` rewrites it if the change "
                        f"is meant):\n{''.join(diff)}", pytrace=False)

    return check
