"""CPU seconds of each test (a pytest plugin): the figure of the test suite's cost that a loaded machine changes least.

    .venv/bin/python benchmarks/pytest_cpu.py run [pytest options and tests...]   # pytest -q -n 0, this plugin
    python benchmarks/pytest_cpu.py [.pytest_cache/cpu_s.txt]      # per file, then the total

``run`` hands this module to :func:`pytest.main` as a plugin object. Loading it with ``-p pytest_cpu`` would
need ``PYTHONPATH=benchmarks``, which every subprocess inherits and where ``benchmarks/solvers.py`` hides
the ``solvers`` package (a Dask worker of the sweep tests then cannot synthesise).

Each test's CPU time (user + system of this process, its threads and the subprocesses it waited for: the
harness commands, the sandboxed solvers), its fixtures included, and its wall time, are appended to
``.pytest_cache/cpu_s.txt`` (``HARNESS_CPU_OUT`` sets another file) as it ends, so that an interrupted run
still tells what it ran. Run it in one process (``-n 0``): under pytest-xdist each worker would append its own.
On 2 idle cores the suite's wall time is at best half its CPU time (with ``-n 2``, plus each worker's collection).
"""

from __future__ import annotations

import collections
import os
import resource
import sys
import time
from pathlib import Path

import pytest

DEFAULT_OUT = Path(".pytest_cache") / "cpu_s.txt"


def cpu_s() -> float:
    """User + system CPU seconds of this process and of its waited-for children so far."""
    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


def _out() -> Path:
    return Path(os.environ.get("HARNESS_CPU_OUT", DEFAULT_OUT))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    cpu0, wall0 = cpu_s(), time.perf_counter()
    yield
    out = _out()
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a", encoding="utf-8") as f:
        f.write(f"{cpu_s() - cpu0:.3f} {time.perf_counter() - wall0:.3f} {item.nodeid}\n")


def per_file(lines: list[str]) -> collections.Counter[str]:
    """CPU seconds per test file from the lines the plugin wrote."""
    files: collections.Counter[str] = collections.Counter()
    for line in lines:
        cpu, _wall, nodeid = line.split(None, 2)
        files[nodeid.split("::", 1)[0]] += float(cpu)
    return files


def main(argv: list[str]) -> int:
    if argv[:1] == ["run"]:
        here = Path(__file__).resolve().parent
        sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]  # benchmarks/solvers.py: not `solvers`
        return int(pytest.main(["-q", "-n", "0", *argv[1:]], plugins=[sys.modules[__name__]]))
    files = per_file(Path(argv[0] if argv else DEFAULT_OUT).read_text(encoding="utf-8").splitlines())
    for name, cpu in files.most_common():
        print(f"{cpu:8.1f}  {name}")
    print(f"{sum(files.values()):8.1f}  total CPU s, {len(files)} files")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
