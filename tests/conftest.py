"""What the tests share: what they need from the system, the synthetic contests, and the golden files.

What the system must provide: bubblewrap (tests marked ``needs_sandbox``) and chromium (``needs_browser``).
``make test`` installs both first (``tools/system-deps.sh test``), so a marked test whose tool is unavailable
FAILS, with the line that script prints: what is missing and the command that installs it. Setting
``HARNESS_SKIP_SANDBOX_TESTS=1`` or ``HARNESS_SKIP_BROWSER_TESTS=1`` skips those tests instead, and the terminal
summary says how many were skipped and by which variable.

Synthetic contests (``tiny_contest``, ``synthetic_contest(preset, ...)``) and the tiny demo (``tiny_demo``: what
``harness demo --preset tiny`` writes and prints) are made once per test run, in a folder of the run's temporary
folder that every pytest-xdist worker of the run shares (the first worker to ask makes it under a file lock, the
others wait and read it); a test must not change one: it copies it first (``shutil.copytree``).

Order: the test files run longest first, so that under ``-n 2 --dist loadfile --no-loadscope-reorder`` the last
files to start are short ones and both workers finish together. A file's length is its duration in the last run
that ran it with the same ``-m`` (pytest's cache, ``.pytest_cache``); else, as in a fresh checkout or on CI, its
duration in ``tests/durations.json`` (a table per ``-m``, which a run given ``--update-durations`` writes for its
own ``-m``); a file in neither: 3 s per ``slow`` test and 0.1 s per other (the marker's threshold). The order
changes no result, only when each file starts.

Golden files (``tests/golden/``, the ``golden`` fixture): ``pytest --update-golden`` rewrites them from what the
code writes now; without it, a difference fails the test with a diff.
"""

from __future__ import annotations

import collections
import contextlib
import difflib
import fcntl
import functools
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from harness_cli import run_harness

from harness import atomic, sandbox
from harness.synth.contest import synthesize

SYSTEM_DEPS = Path(__file__).resolve().parents[1] / "tools" / "system-deps.sh"
GOLDEN = Path(__file__).resolve().parent / "golden"
#: Each file's duration (s) per ``-m``, for the order of the files when pytest's cache has none.
DURATIONS = Path(__file__).resolve().parent / "durations.json"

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


@contextlib.contextmanager
def _locked(path: Path):
    """Hold an exclusive lock on the file ``path`` (made if need be) for the block: one process at a time."""
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)  # the harness needs Linux (bubblewrap): flock, no dependency
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def shared_folder(tmp_path_factory, name: str, make, leaf: str = "contest") -> Path:
    """``<run's temporary folder>/shared/<name>/<leaf>``, made by ``make(folder)`` once per test run.

    Under pytest-xdist every worker of a run has its own temporary folder in the run's one
    (``getbasetemp().parent``); the first worker to ask makes the folder while holding a lock, the others wait
    for it and then read it. A folder whose making failed (no ``.complete`` mark) is made again.
    """
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    root.mkdir(exist_ok=True)
    folder, complete = root / name, root / name / ".complete"
    with _locked(root / f"{name}.lock"):
        if not complete.is_file():
            shutil.rmtree(folder, ignore_errors=True)
            make(folder / leaf)
            complete.touch()
    return folder / leaf


def _make_tiny(folder: Path) -> None:
    run_harness("synth", folder, "--preset", "tiny", check=True)
    run_harness("references", folder, check=True)


@pytest.fixture(scope="session")
def tiny_contest(tmp_path_factory) -> Path:
    """The tiny synthetic contest (seed 0, both challenges) and its references, made as a user makes them:
    ``harness synth DIR --preset tiny``, then ``harness references DIR`` (into ``DIR/references``)."""
    return shared_folder(tmp_path_factory, "tiny-cli", _make_tiny)


def _make_tiny_demo(folder: Path) -> None:
    folder.parent.mkdir(parents=True, exist_ok=True)
    done = run_harness("demo", folder, "--preset", "tiny", cwd=folder.parent)
    for name, text in (("returncode", str(done.returncode)), ("stdout", done.stdout), ("stderr", done.stderr)):
        (folder.parent / f"demo.{name}").write_text(text, encoding="utf-8")


@pytest.fixture(scope="session")
def tiny_demo(tmp_path_factory) -> SimpleNamespace:
    """``harness demo DIR --preset tiny`` run once per test run, from another working folder (DIR's parent), as a
    user runs it: it synthesises the tiny contest, computes its references, runs the baselines and the demo teams in
    the sandbox, scores them and writes the report. ``dir`` (DIR), ``returncode``, ``stdout`` and ``stderr``; the
    tests that read it must not change DIR. Needs bubblewrap: for tests marked ``needs_sandbox``."""
    folder = shared_folder(tmp_path_factory, "tiny-demo", _make_tiny_demo, leaf="d")
    read = {name: (folder.parent / f"demo.{name}").read_text(encoding="utf-8")
            for name in ("returncode", "stdout", "stderr")}
    return SimpleNamespace(dir=folder, cwd=folder.parent, returncode=int(read["returncode"]), stdout=read["stdout"],
                           stderr=read["stderr"])


@pytest.fixture(scope="session")
def synthetic_contest(tmp_path_factory):
    """``synthetic_contest(preset, seed=0, **knobs)``: :func:`harness.synth.contest.synthesize`'s folder, made once
    per test run for each set of arguments (``challenges``, ``storage``, ``frame_jitter_s``, ``scale``...)."""
    made: dict[tuple, Path] = {}

    def get(preset: str, *, seed: int = 0, **knobs) -> Path:
        key = (preset, seed, *sorted(knobs.items()))
        if key not in made:
            knobs_named = (k + re.sub(r"[^\w.]+", "", str(v)) for k, v in sorted(knobs.items()))
            digest = hashlib.sha256(repr(key).encode()).hexdigest()[:12]  # names cut by re.sub stay apart
            name = "-".join([preset, f"seed{seed}", *knobs_named, digest])
            made[key] = shared_folder(tmp_path_factory, name,
                                      lambda folder: synthesize(folder, preset, seed=seed, **knobs))
        return made[key]

    return get


# ------------------------------------------------------------------------------------------ order of the files

_ran_s: collections.Counter[str] = collections.Counter()


def _markexpr(config) -> str:
    return config.getoption("markexpr") or "all"


def _durations_key(config) -> str:
    return f"harness/file_duration_s/{_markexpr(config)}"


def _committed_durations(config) -> dict[str, float]:
    """The durations of ``tests/durations.json`` for this run's ``-m`` (none: an empty table)."""
    try:
        return json.loads(DURATIONS.read_text(encoding="utf-8")).get(_markexpr(config), {})
    except (OSError, ValueError):
        return {}


def _file_of(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


@pytest.hookimpl(trylast=True)  # after -m and -k have left tests out
def pytest_collection_modifyitems(config, items: list[pytest.Item]) -> None:
    cache = getattr(config, "cache", None)
    measured = {**_committed_durations(config), **(cache.get(_durations_key(config), {}) if cache is not None else {})}
    estimate: collections.Counter[str] = collections.Counter()
    for item in items:
        estimate[_file_of(item.nodeid)] += 3.0 if item.get_closest_marker("slow") else 0.1
    length = {f: measured.get(f, e) for f, e in estimate.items()}
    items.sort(key=lambda item: -length[_file_of(item.nodeid)])  # stable: a file's tests keep their order


def pytest_runtest_logreport(report) -> None:
    if not os.environ.get("PYTEST_XDIST_WORKER"):  # the one process, or the controller of the workers
        _ran_s[_file_of(report.nodeid)] += report.duration


def pytest_sessionfinish(session) -> None:
    if not _ran_s or os.environ.get("PYTEST_XDIST_WORKER"):
        return
    ran = {f: round(s, 1) for f, s in _ran_s.items()}
    cache = getattr(session.config, "cache", None)
    if cache is not None:
        key = _durations_key(session.config)
        cache.set(key, {**cache.get(key, {}), **ran})
    if session.config.getoption("--update-durations"):
        try:
            tables = json.loads(DURATIONS.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            tables = {}
        merged = {**tables.get(_markexpr(session.config), {}), **ran}
        tables[_markexpr(session.config)] = dict(sorted(merged.items(), key=lambda kv: (-kv[1], kv[0])))
        atomic.write_text(DURATIONS, json.dumps(tables, indent=1) + "\n")


# ------------------------------------------------------------------------------------------ golden files


def pytest_addoption(parser) -> None:
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite tests/golden/ from what the code writes now, instead of comparing")
    parser.addoption("--update-durations", action="store_true",
                     help="write this run's duration of each test file into tests/durations.json (for its -m)")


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
