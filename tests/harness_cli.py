"""The harness command line as a user runs it, for every test and for tests/conftest.py's contests (no tests here).

A helper module rather than conftest.py itself: a test module cannot import a conftest reliably (pytest
imports each ``conftest.py`` as ``conftest``, one after the other).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace


def run_harness(*args, cwd: str | os.PathLike | None = None, env: dict[str, str] | None = None,
                check: bool = False, timeout: float = 600, capsys=None):
    """``harness ARGS`` in ``cwd``: ``python -m harness`` with this interpreter (the venv's), or in this process.

    Parameters
    ----------
    *args
        The command line after ``harness``; paths and numbers are turned into strings.
    cwd : path-like, optional
        Working folder (default: the test's own).
    env : dict, optional
        Variables set on top of this process' environment, for the subprocess.
    check : bool
        Fail the test, with the command's stderr, unless it exits 0.
    timeout : float
        Seconds before the subprocess is killed (and the test fails).
    capsys : pytest fixture, optional
        Run :func:`harness.cli.main` in this process instead (faster; no ``env``, no ``timeout``).

    Returns
    -------
    subprocess.CompletedProcess or SimpleNamespace
        With ``returncode``, ``stdout`` and ``stderr`` (text).
    """
    argv = [str(a) for a in args]
    if capsys is None:
        done = subprocess.run([sys.executable, "-m", "harness", *argv], cwd=cwd, capture_output=True, text=True,
                              env=None if env is None else {**os.environ, **env}, timeout=timeout)
    else:
        assert env is None, "env needs a subprocess: leave capsys out"
        from harness.cli import main

        capsys.readouterr()
        with contextlib.chdir(cwd or Path.cwd()):
            code = main(argv)
        out = capsys.readouterr()
        done = SimpleNamespace(returncode=code, stdout=out.out, stderr=out.err)
    if check:
        assert done.returncode == 0, f"harness {' '.join(argv)}: exit {done.returncode}\n{done.stderr[-3000:]}"
    return done
