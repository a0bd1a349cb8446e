"""Writing TOML (``contest.toml``, ``team.toml``) with tomli-w, numpy values made plain first.

:func:`dumps` serialises a dict of tables; :func:`plain` turns numpy scalars
and arrays (and tuples) into the Python values TOML knows, so that
``tomllib.loads(dumps(x)) == plain(x)``. tomli-w writes no comments: the
optional ``header`` and per-table ``comments`` are written here, as ``#``
lines before the document and before each table.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import tomli_w


def plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python scalars and lists, tuples as lists, mappings as dicts.

    Raises
    ------
    TypeError
        A value TOML cannot hold (None, a complex number, an object).
    """
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _printable(line: str) -> str:
    """``line`` with the control characters a TOML comment may not hold (all but tab) as ``?``."""
    return "".join(c if c == "\t" or (c >= " " and c != "\x7f") else "?" for c in line)


def _comment_lines(lines: Sequence[str]) -> str:
    return "".join(f"# {_printable(line)}".rstrip() + "\n"
                   for text in lines for line in (str(text).splitlines() or [""]))


def dumps(data: Mapping[str, Any], *, header: Sequence[str] = (),
          comments: Mapping[str, Sequence[str]] | None = None) -> str:
    """The TOML text of ``data`` (tables in insertion order), with optional comment lines.

    Parameters
    ----------
    data : mapping
        Top-level keys; a mapping value is a table. Numpy values are accepted (:func:`plain`).
    header : sequence of str
        Lines written first, each as a ``#`` comment.
    comments : mapping of str to sequence of str, optional
        Per top-level table, lines written as ``#`` comments just before it.

    Returns
    -------
    str
        Valid TOML: ``tomllib.loads(dumps(data)) == plain(data)``.
    """
    doc = plain(data)
    comments = comments or {}
    scalars = {k: v for k, v in doc.items() if not isinstance(v, dict)}
    parts = [_comment_lines(header)] if header else []
    if scalars:
        parts.append(tomli_w.dumps(scalars))
    for key, table in doc.items():
        if isinstance(table, dict):
            parts.append(_comment_lines(comments.get(key, ())) + tomli_w.dumps({key: table}))
    return "\n".join(p.rstrip("\n") + "\n" for p in parts if p)
