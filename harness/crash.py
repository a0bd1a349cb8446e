"""The report of an internal error of the harness: the whole traceback in a file, one line on the terminal.

A bug of the harness is not the user's to read as a traceback: the command
line says in one line that it is an internal error, where it happened, and
where the report is (``harness-crash-<UTC time>.txt``, in the command's output
folder when there is one, else in the system's temporary folder), and exits
:data:`harness.errors.EXIT_INTERNAL_ERROR`.
"""

from __future__ import annotations

import contextlib
import os
import platform
import tempfile
import traceback
from datetime import datetime, timezone
from pathlib import Path

import harness

#: How a crash report's name starts.
PREFIX = "harness-crash-"


def report_name(now: datetime) -> str:
    """The crash report's file name at UTC time ``now``: ``harness-crash-20261222T013642Z.txt``."""
    return f"{PREFIX}{now.astimezone(timezone.utc):%Y%m%dT%H%M%SZ}.txt"


def report_text(exc: BaseException, argv: list[str]) -> str:
    """What the report holds: the command line, the versions, the traceback."""
    lines = [f"harness {harness.__version__} internal error",
             f"command: harness {' '.join(argv)}",
             f"python {platform.python_version()} on {platform.platform()}",
             f"working folder: {os.getcwd()}", "",
             *traceback.format_exception(exc)]
    return "\n".join(line.rstrip("\n") for line in lines) + "\n"


def where(exc: BaseException) -> str:
    """The innermost frame of ``exc``'s traceback: ``harness/scoring.py:123 in e_metric``."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return "unknown place"
    last = frames[-1]
    path = Path(last.filename)
    root = Path(harness.__file__).resolve().parent.parent
    shown = path.relative_to(root) if path.is_absolute() and path.resolve().is_relative_to(root) else path
    return f"{shown}:{last.lineno} in {last.name}"


def write_report(exc: BaseException, argv: list[str], folder: str | os.PathLike | None) -> Path:
    """Write the crash report of ``exc`` atomically into ``folder`` (else the temporary folder); its path.

    Raises
    ------
    OSError
        Neither folder can receive it.
    """
    from harness.atomic import write_text  # here: a crash while the harness imports must still be reported

    name = report_name(datetime.now(timezone.utc))
    text = report_text(exc, argv)
    if folder is not None:
        with contextlib.suppress(OSError):
            return write_text(Path(folder) / name, text)
    return write_text(Path(tempfile.gettempdir()) / name, text)


def one_line(exc: BaseException, command: str, report: Path | None) -> str:
    """The line the terminal shows: an internal error, where, and where the report is."""
    what = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
    tail = (f"the traceback is in {report}; please report it with that file" if report is not None else
            "the traceback could not be written (no writable folder): it follows")
    return f"harness {command}: internal error of the harness ({what}, at {where(exc)}); {tail}"
