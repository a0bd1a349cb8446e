"""The ``harness`` command: a thin dispatcher over :mod:`harness.commands`.

Each verb is one module of :mod:`harness.commands` that defines

- ``HELP``: a one-line description;
- ``add_arguments(parser)``: declares its arguments on an :class:`argparse.ArgumentParser`;
- ``run(args) -> int``: does the work and returns the exit code.

Modules are found by name, so adding a verb never means editing this file.
User errors are raised as :class:`harness.errors.HarnessError` and turned
here, once, into a one-line message on stderr and exit code 2; any other
exception is a bug of the harness: one line says so and where its traceback
was written (:mod:`harness.crash`), exit code 3. Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from harness import __version__, commands, crash
from harness.atomic import OWNED_MARKER
from harness.errors import EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED, EXIT_USER_ERROR, HarnessError


def _command_modules() -> dict[str, object]:
    found = {}
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        found[info.name.replace("_", "-")] = module
    return found


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the harness (argparse's own
    print the usage first); its subcommands' parsers are of this class too."""

    def error(self, message: str):
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every verb, built from :mod:`harness.commands`."""
    parser = _Parser(
        prog="harness",
        description="Run and score smartphone-video measurement contests (SURVISHNO 2019 and synthetic twins).",
    )
    parser.add_argument("--version", action="version", version=f"harness {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, module in _command_modules().items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


#: The arguments naming a command's output folder, where its crash report goes (first found).
OUTPUT_ARGUMENTS = ("out", "out_dir", "dir")


def crash_folder(args: argparse.Namespace | None) -> Path | None:
    """Where the crash report of a command goes: its output folder, if it exists and is not replaced as a whole.

    A folder that :func:`harness.atomic.replaced_dir` writes (``harness score``'s
    results) is refused when it holds a file of another's, so the report goes
    to the system's temporary folder instead (None).
    """
    for name in OUTPUT_ARGUMENTS:
        value = getattr(args, name, None)
        if value is not None:
            folder = Path(value)
            return folder if folder.is_dir() and not (folder / OWNED_MARKER).exists() else None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``harness`` console script; returns the exit code (``harness.errors``: 0, 1, 2, 3, 130)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = None
    try:
        args = build_parser().parse_args(argv)
        return int(args._run(args) or 0)
    except HarnessError as exc:
        print(f"harness {_name(args)}: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"harness {_name(args)}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader of our output went away (`harness ... | head`): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:
        # the file system refused (a folder that is a file, no permission, disk full): name the file, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"harness {_name(args)}: error: {where}{exc.strerror or exc}; check the path, its permissions "
              f"and the free space", file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception as exc:  # a bug of the harness: one line, and the traceback in a file
        try:
            report = crash.write_report(exc, argv, crash_folder(args))
        except OSError:
            report = None
        print(crash.one_line(exc, _name(args), report), file=sys.stderr)
        if report is None:
            traceback.print_exception(exc, file=sys.stderr)
        return EXIT_INTERNAL_ERROR


def _name(args: argparse.Namespace | None) -> str:
    """The verb for the messages (``score``), or ``command`` before the arguments are read."""
    return getattr(args, "command", None) or "command"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
