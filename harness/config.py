"""The one typed reader of the harness' TOML files: ``contest.toml``, ``team.toml`` and ``solver.toml``.

A file's schema is a tree of :class:`Key`: each key has a kind (string,
integer, number, boolean, list of strings, command, table), a unit, a default
(or :data:`REQUIRED`) and a range. :func:`check` walks a parsed file against
its schema and returns it with every default filled in, or raises
:class:`ConfigError` for the first key that breaks it: a wrong type, a missing
key, a value out of range, or an unknown key (with the closest known key
suggested). The error is one line naming the file, the key as a dotted path
(``[c1].f_fr_hz``), what was found and what is expected.

The same schema writes the tables of ``docs/contest-format.md``
(:func:`markdown_table`), so that the documentation is the reader's own.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass
from typing import Any

from harness.errors import HarnessError


class _Required:
    """The default of a key that must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a key that must be given.
REQUIRED = _Required()

#: The kinds of value a key may hold: the name the tables give each, and what the errors say is expected.
KINDS = {
    "string": ("string", "a string"),
    "integer": ("integer", "an integer"),
    "number": ("number", "a number"),
    "boolean": ("boolean", "true or false"),
    "strings": ("list of strings", "a list of strings"),
    "command": ("string or list of strings", "a string or a non-empty list of strings"),
    "table": ("table", "a table"),
}


@dataclass(frozen=True)
class Key:
    """One key of a TOML file: what it holds, in which unit, its default and its range.

    Attributes
    ----------
    name : str
        The key as written in the file.
    kind : str
        One of :data:`KINDS`.
    doc : str
        What it is, in a few words (the table's last column).
    unit : str
        Unit of a number (``"Hz"``, ``"s"``, ``"MiB"``), or ``""``.
    default : object
        The value taken when the key is absent; :data:`REQUIRED` if it must be given; None: absent means unknown.
    lo, hi : float, optional
        Range of a number or an integer (inclusive, or exclusive for ``lo`` when ``lo_open``).
    lo_open : bool
        Whether ``lo`` itself is out of range (``> 0`` rather than ``>= 0``).
    choices : tuple of str
        The strings a string, or each string of a list, may be (empty: any).
    keys : tuple of Key
        A table's keys.
    default_doc : str
        The default as the table writes it, when it is not a plain value (``"the folder's name"``).
    """

    name: str
    kind: str
    doc: str
    unit: str = ""
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    keys: tuple["Key", ...] = ()
    default_doc: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown kind {self.kind!r} of key {self.name!r}")

    @property
    def required(self) -> bool:
        """Whether the key must be given."""
        return self.default is REQUIRED

    def holds(self, value: float) -> bool:
        """Whether a number is finite and within the key's range (:meth:`range_text`)."""
        below = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        finite = isinstance(value, int) or math.isfinite(value)  # an int of any size, without a float of it
        return finite and not below and not (self.hi is not None and value > self.hi)

    def range_text(self) -> str:
        """The range: ``"x > 0"``, ``"2 <= x <= 10000"``, ``"c1, c2"``, or ``""``."""
        if self.choices:
            return ", ".join(self.choices)
        low = "" if self.lo is None else f"{self.lo:g} {'<' if self.lo_open else '<='} "
        high = "" if self.hi is None else f" <= {self.hi:g}"
        if low and not high:
            return f"x {'>' if self.lo_open else '>='} {self.lo:g}"
        return f"{low}x{high}" if low or high else ""

    def expected(self) -> str:
        """What the key holds, in words: ``"a number (Hz), x > 0"``."""
        text = KINDS[self.kind][1] + (f" ({self.unit})" if self.unit else "")
        if self.choices:
            return f"{text} among {self.range_text()}"
        return f"{text}, {self.range_text()}" if self.range_text() else text


class ConfigError(HarnessError):
    """A key of a TOML file that breaks its schema: one line with the file, the key, what was found and expected.

    Attributes
    ----------
    key : str
        The dotted path of the key (``[c1].f_fr_hz``), or ``""`` for the file itself.
    """

    def __init__(self, message: str, path: str | None, key: str = "", hint: str | None = None):
        self.key = key
        super().__init__(f"{key}: {message}" if key else message, path=path, hint=hint)


def dotted(parts: tuple[str, ...], first_is_table: bool) -> str:
    """A key's path as the errors and the tables write it: ``[c1].f_fr_hz``, ``[c2].modes_hz.direct``, ``name``."""
    if not parts:
        return ""
    head = f"[{parts[0]}]" if first_is_table else parts[0]
    return ".".join((head, *parts[1:]))


def found(value: Any) -> str:
    """A value as found in the file, with its TOML type: ``"thirty" (a string)``."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        text = repr(value)
        return f"{text if len(text) <= 40 else text[:37] + '...'} (a list)"
    kind = {str: "a string", int: "an integer", float: "a number"}.get(type(value), f"a {type(value).__name__}")
    text = f'"{value}"' if isinstance(value, str) else str(value)
    return f"{text if len(text) <= 40 else text[:37] + '...'} ({kind})"


def parse_toml(text: str, path: str, hint: str | None = None) -> dict[str, Any]:
    """The TOML document ``text`` as a dict; :class:`ConfigError` naming ``path`` if it is not TOML."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML ({exc})", path=path, hint=hint) from None


def _check_value(key: Key, value: Any, where: str, path: str | None, hint: str | None) -> Any:
    """``value`` checked against ``key``, converted to the key's kind (an integer for a number becomes a float)."""
    def wrong(why: str = ""):
        return ConfigError(f"found {found(value)}{why}, expected {key.expected()}", path=path, key=where, hint=hint)

    plain = {"table": dict, "string": str, "boolean": bool}.get(key.kind)
    if plain is not None:
        if not isinstance(value, plain) or (key.choices and value not in key.choices):
            raise wrong()
        return value
    if key.kind in ("strings", "command"):
        if key.kind == "command" and isinstance(value, str) and value.strip():
            return value
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value) or \
                (key.kind == "command" and not value):
            raise wrong()
        if key.choices and not set(value) <= set(key.choices):
            bad = next(v for v in value if v not in key.choices)
            raise wrong(f" ({bad!r} is not one)")
        return list(value)
    # integer or number
    if isinstance(value, bool) or not isinstance(value, int if key.kind == "integer" else (int, float)) or \
            (isinstance(value, int) and not -2**63 <= value < 2**63):  # TOML's integers are 64-bit
        raise wrong()
    if not key.holds(value):
        raise wrong()
    return float(value) if key.kind == "number" else value


def key_named(keys: tuple[Key, ...], name: str) -> Key:
    """The key called ``name`` among ``keys`` (a schema's, e.g. :data:`harness.contest.CHALLENGE_KEYS`)."""
    return next(k for k in keys if k.name == name)


def _unknown(name: str, value: Any, keys: tuple[Key, ...], parts: tuple[str, ...], path: str | None,
             hint: str | None) -> ConfigError:
    """The error of an unknown key: the known ones, and the closest of them (``f_fr_hx`` -> ``f_fr_hz``)."""
    tables = not parts and bool(keys) and all(k.kind == "table" for k in keys)
    write = (lambda n: f"[{n}]") if tables else str
    close = difflib.get_close_matches(name, [k.name for k in keys], n=1, cutoff=0.6)
    guess = f" (did you mean {write(close[0])}?)" if close else ""
    known = ", ".join(write(k.name) for k in keys) or "none"
    return ConfigError(f"unknown {'table' if tables else 'key'}{guess}, expected one of {known}", path=path,
                       key=dotted((*parts, name), bool(parts) or tables or isinstance(value, dict)), hint=hint)


def check(data: dict[str, Any], keys: tuple[Key, ...], path: str | None, hint: str | None = None,
          within: tuple[str, ...] = ()) -> dict[str, Any]:
    """``data`` (a parsed TOML table) checked against ``keys``, defaults filled in.

    Parameters
    ----------
    data : dict
        The parsed file (``tomllib``), or one of its tables.
    keys : tuple of Key
        Its schema.
    path : str
        The file, as the error names it (a path, or a team file's name).
    hint : str, optional
        What to read (``"see docs/contest-format.md"``), ending each error.
    within : tuple of str
        The tables ``data`` is in (``("limits",)``), for the errors' key paths.

    Returns
    -------
    dict
        Every key of the schema that is given or has a default (keys whose default is None stay absent),
        each value of its kind (an integer given for a number becomes a float); tables checked in turn.

    Raises
    ------
    ConfigError
        For the first key, in the file's order, that is unknown or of the wrong type or range; else for the
        first required key missing.
    """
    by_name = {k.name: k for k in keys}

    def where(key: Key) -> str:
        return dotted((*within, key.name), bool(within) or key.kind == "table")

    out: dict[str, Any] = {}
    for name, value in data.items():
        key = by_name.get(name)
        if key is None:
            raise _unknown(name, value, keys, within, path, hint)
        value = _check_value(key, value, where(key), path, hint)
        out[name] = check(value, key.keys, path, hint, (*within, name)) if key.kind == "table" else value
    for key in keys:
        if key.name in out:
            continue
        if key.required:
            raise ConfigError(f"missing, expected {key.expected()}", path=path, key=where(key), hint=hint)
        if key.default is not None:
            out[key.name] = key.default
    return out


# ------------------------------------------------------------------------------------------------ tables


def _default_text(key: Key) -> str:
    if key.default_doc:
        return key.default_doc
    if key.required:
        return "required"
    if key.default is None:
        return ""
    if isinstance(key.default, bool):
        return str(key.default).lower()
    return f"`{key.default!r}`" if isinstance(key.default, str) else f"{key.default:g}" \
        if isinstance(key.default, (int, float)) else str(key.default)


def rows(keys: tuple[Key, ...], parts: tuple[str, ...] = (), tables_first: bool = False) -> list[list[str]]:
    """One row per key (and per key of each table, after the table's own row): path, type, unit, default, range, doc.

    ``tables_first``: the top level holds tables only (``contest.toml``), written ``[name]``.
    """
    out = []
    for key in keys:
        here = (*parts, key.name)
        first_is_table = len(here) > 1 or key.kind == "table"
        out.append([f"`{dotted(here, first_is_table)}`", KINDS[key.kind][0],
                    key.unit, _default_text(key), key.range_text(), key.doc])
        out += rows(key.keys, here)
    return out


def markdown_table(keys: tuple[Key, ...]) -> str:
    """The schema ``keys`` as a markdown table (``docs/contest-format.md``)."""
    lines = ["| key | type | unit | default | range | what |", "| --- | --- | --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows(keys)]
    return "\n".join(lines)
