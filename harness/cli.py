"""The ``harness`` command: a thin dispatcher over :mod:`harness.commands`.

Each verb is one module of :mod:`harness.commands` that defines

- ``HELP``: a one-line description;
- ``add_arguments(parser)``: declares its arguments on an :class:`argparse.ArgumentParser`;
- ``run(args) -> int``: does the work and returns the exit code.

Modules are found by name, so adding a verb never means editing this file.
User errors are raised as :class:`harness.errors.HarnessError` and turned
here, once, into a one-line message on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from harness import __version__, commands
from harness.errors import EXIT_USER_ERROR, HarnessError


def _command_modules() -> dict[str, object]:
    found = {}
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        found[info.name.replace("_", "-")] = module
    return found


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every verb, built from :mod:`harness.commands`."""
    parser = argparse.ArgumentParser(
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``harness`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except HarnessError as exc:
        print(f"harness {args.command}: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"harness {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (`harness ... | head`): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:
        # the file system refused (a folder that is a file, no permission, disk full): name the file, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"harness {args.command}: error: {where}{exc.strerror or exc}; check the path, its permissions "
              f"and the free space", file=sys.stderr)
        return EXIT_USER_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
