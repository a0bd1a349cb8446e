"""Progress bars for long work, on stderr, silent when stderr is not a terminal.

Library functions take an optional ``progress`` callable rather than printing;
commands pass :func:`bar` (or nothing, for silence).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from tqdm import tqdm

T = TypeVar("T")


def bar(iterable: Iterable[T], total: int | None = None, desc: str = "", unit: str = "it") -> Iterator[T]:
    """Iterate over ``iterable`` with a progress bar on stderr (disabled when stderr is not a tty)."""
    from tqdm import tqdm  # here: the command line imports this module to build its parser

    return iter(tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr, disable=None, leave=False,
                     dynamic_ncols=True))


def silent(iterable: Iterable[T], total: int | None = None, desc: str = "", unit: str = "it") -> Iterator[T]:
    """The same signature as :func:`bar`, without a bar."""
    return iter(iterable)


def tally(total: int, desc: str = "", unit: str = "it", initial: int = 0) -> tqdm:
    """A progress bar advanced by hand (``.update(1)``, ``.set_postfix(failed=n)``), for work that finishes in
    any order (``harness sweep``'s cells); disabled, as :func:`bar`, when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=sys.stderr, disable=None, leave=False,
                dynamic_ncols=True)
