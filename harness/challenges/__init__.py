"""The challenges of a contest, as plug-ins: one module per challenge, found by module name.

Each module of this package whose name does not start with ``_`` (``c1.py``,
``c2.py``), and each ``*.py`` module of the folders listed in the environment
variable ``HARNESS_CHALLENGE_PATH`` (``os.pathsep``-separated, for a challenge
kept outside the harness), defines ``CHALLENGE``, an instance of a
:class:`~harness.challenges._base.Challenge` subclass. Adding a challenge is
dropping such a module into the search path: runner, scorer, leaderboards,
Table 2 and report loop over :func:`registry`.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import os
import pkgutil
import sys
from pathlib import Path

from harness.challenges._base import Challenge, Column, Figure
from harness.errors import HarnessError

#: The environment variable naming extra folders of challenge modules.
SEARCH_PATH_ENV = "HARNESS_CHALLENGE_PATH"

__all__ = ["Challenge", "Column", "Figure", "SEARCH_PATH_ENV", "get", "names", "registry"]


def _module_challenge(module) -> Challenge:
    challenge = getattr(module, "CHALLENGE", None)
    if not isinstance(challenge, Challenge):
        raise HarnessError(f"challenge module {module.__name__} defines no CHALLENGE (a Challenge instance)",
                           path=getattr(module, "__file__", None), hint="see docs/architecture.md, Adding a challenge")
    return challenge


def _external_module(path: Path):
    name = f"harness_challenge_{path.stem}"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


@functools.lru_cache(maxsize=8)
def _registry(search_path: str) -> dict[str, Challenge]:
    found: list[Challenge] = []
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            found.append(_module_challenge(importlib.import_module(f"{__name__}.{info.name}")))
    for folder in filter(None, search_path.split(os.pathsep)):
        for path in sorted(Path(folder).glob("*.py")):
            if not path.name.startswith("_"):
                found.append(_module_challenge(_external_module(path)))
    out: dict[str, Challenge] = {}
    for challenge in sorted(found, key=lambda c: c.name):
        if challenge.name in out:
            raise HarnessError(f"two challenge modules are named {challenge.name!r}",
                               hint=f"rename one, or remove it from {SEARCH_PATH_ENV}")
        out[challenge.name] = challenge
    return out


def registry() -> dict[str, Challenge]:
    """Every challenge, by name, in name order (``c1``, ``c2``, then any others)."""
    return _registry(os.environ.get(SEARCH_PATH_ENV, ""))


def names() -> tuple[str, ...]:
    """The challenges' names, in registry order."""
    return tuple(registry())


def get(name: str) -> Challenge:
    """The challenge ``name``; :class:`~harness.errors.HarnessError` naming the known ones if there is none."""
    try:
        return registry()[name]
    except KeyError:
        raise HarnessError(f"no challenge {name!r} (known: {', '.join(names())})",
                           hint=f"name one of them, or add its module to {SEARCH_PATH_ENV}") from None
