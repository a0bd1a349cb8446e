"""A pytest plugin for ``make test-floors``: fail the session if a module of the project was never imported.

Loaded with ``-p modules_seen`` (``tools/`` on ``PYTHONPATH``). At the end of
the session every module of the ``harness`` and ``solvers`` packages
(:func:`pkgutil.walk_packages`) must be in ``sys.modules`` of the test
process: a test subset run against the dependency floors then cannot leave a
module, and so the dependency calls it makes, unloaded. Modules imported only
by the subprocesses a test starts do not count; ``__main__`` modules (run by
``python -m``, in subprocesses) are not asked for.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

PACKAGES = ("harness", "solvers")


def project_modules() -> list[str]:
    """Every module of :data:`PACKAGES`, packages included, by dotted name."""
    names = []
    for package in PACKAGES:
        root = importlib.import_module(package)
        names.append(package)
        names += [m.name for m in pkgutil.walk_packages(root.__path__, prefix=f"{package}.")]
    return names


def pytest_sessionfinish(session, exitstatus) -> None:
    seen = set(sys.modules)  # before the listing: walk_packages imports the packages it descends into
    names = project_modules()
    # a package's __main__ is what `python -m` runs: the tests run it in subprocesses, never import it
    missing = [name for name in names if name not in seen and not name.endswith(".__main__")]
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if missing:
        if reporter is not None:
            reporter.write_line(f"modules_seen: {len(missing)} modules never imported by these tests: "
                                + ", ".join(missing), red=True)
        session.exitstatus = 1
    elif reporter is not None:
        reporter.write_line(f"modules_seen: every one of the {len(names)} modules of "
                            f"{', '.join(PACKAGES)} was imported")
