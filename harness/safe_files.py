"""Files and folders someone else filled (a team's folder, its upload, a solver's ``--out``), read without following links.

One rule for all of them, whatever put them there (``harness submissions
add``, a copy by hand, a sandboxed run): a file is a **regular file with one
name**, not a symbolic link (it could point to any file the organiser can
read), not a hard link (its other name could be such a file), not a device,
a FIFO or a socket; a folder is a real folder, not a link to one; every name
is valid UTF-8 without control characters; a folder holds at most
:data:`MAX_ENTRIES` entries and :data:`MAX_TOTAL_BYTES` bytes.

A file is opened with ``O_NOFOLLOW`` after an ``lstat``, and the descriptor's
``fstat`` must be the same regular file, so no link is followed even if the
file changes between the two. A refusal (:class:`Unsafe`) says what was
found and what to send instead, never what a link points to or what the file
holds: the reasons end up in published leaderboards.
"""

from __future__ import annotations

import errno
import os
import stat
from dataclasses import dataclass
from pathlib import Path

#: Most entries (files and folders, at any depth) a team's folder or upload may hold.
MAX_ENTRIES = 10_000
#: Largest total size of a team's files, bytes.
MAX_TOTAL_BYTES = 512 * 2**20
#: Largest ratio of an archive's unpacked size to its own size (a zip bomb's is ~1000)...
MAX_EXPANSION_RATIO = 200
#: ...judged once the unpacked size is over this many bytes (small files compress by any ratio).
RATIO_FLOOR_BYTES = 16 * 2**20

LINK_HINT = "submit the file itself, not a link to it"
HARD_LINK_HINT = "submit a copy of the file, with one name only"
SPECIAL_HINT = "send plain files and folders only"


class Unsafe(Exception):
    """A file or folder that is not read: ``str(exc)`` is ``"NAME: what it is; what to send instead"``.

    Parameters
    ----------
    name : str
        The entry's name, relative to the folder checked (its own name, never its target).
    what : str
        What was found: ``"a symbolic link"``.
    hint : str
        What to send instead.
    """

    def __init__(self, name: str, what: str, hint: str):
        self.name, self.what, self.hint = name, what, hint
        self.message = f"{name}: {what}"
        super().__init__(f"{self.message}; {hint}")


class TooLarge(Unsafe):
    """A file over the size it may have (:func:`read_bytes`); ``size`` is its size in bytes."""

    def __init__(self, name: str, size: int, max_bytes: int):
        self.size, self.max_bytes = size, max_bytes
        super().__init__(name, f"{size / 2**20:.1f} MiB is over the {max_bytes / 2**20:.0f} MiB limit",
                         "send a smaller file")


@dataclass(frozen=True)
class Limits:
    """How much a team's folder or upload may hold.

    Attributes
    ----------
    max_entries : int
        Files and folders, at any depth.
    max_total_bytes : int
        Sum of the files' sizes.
    max_expansion_ratio : float
        Of an archive: unpacked bytes over the archive's bytes, judged past ``ratio_floor_bytes``.
    ratio_floor_bytes : int
    """

    max_entries: int = MAX_ENTRIES
    max_total_bytes: int = MAX_TOTAL_BYTES
    max_expansion_ratio: float = MAX_EXPANSION_RATIO
    ratio_floor_bytes: int = RATIO_FLOOR_BYTES


def kind_problem(mode: int, nlink: int = 1) -> tuple[str, str] | None:
    """(what it is, what to send instead) for an entry of this ``st_mode`` and link count; None for a
    regular file with one name or a folder (a folder's link count is that of its subfolders)."""
    if stat.S_ISDIR(mode):
        return None
    if stat.S_ISREG(mode):
        return None if nlink <= 1 else (f"a hard link (the file has {nlink} names)", HARD_LINK_HINT)
    if stat.S_ISLNK(mode):
        return "a symbolic link", LINK_HINT
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device file", SPECIAL_HINT
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)", SPECIAL_HINT
    if stat.S_ISSOCK(mode):
        return "a socket", SPECIAL_HINT
    return "not a regular file", SPECIAL_HINT


def shown_name(name: str) -> str:
    """A name as a reason may print it: undecodable bytes as ``\\xNN``, control characters escaped."""
    raw = os.fsencode(name) if isinstance(name, str) else bytes(name)
    return printable(raw.decode("utf-8", errors="backslashreplace"))


def printable(text: str) -> str:
    """``text`` with each control character (an escape sequence's ``ESC``...) written as its escape, ``\\x1b``."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


def name_problem(name: str) -> tuple[str, str] | None:
    """(what is wrong, what to do) with one file or folder name, or None: valid UTF-8, printable, not ``..``."""
    try:
        name.encode("utf-8")  # a name read with surrogateescape holds surrogates where its bytes were not UTF-8
    except UnicodeEncodeError:
        return "the name is not valid UTF-8", "rename it with UTF-8 characters (plain ASCII is best)"
    if not name.isprintable():
        return "the name holds control characters", "rename it with printable characters"
    if name in ("", ".", ".."):
        return f"the name {name!r} is not a file name", "give every file a name of its own inside the folder"
    return None


def path_problem(path: str) -> tuple[str, str] | None:
    """(what is wrong, what to do) with a member's relative path (``/``-separated), or None.

    Refused: an absolute path, a ``..`` component, and any component that
    :func:`name_problem` refuses; empty and ``.`` components are ignored.
    """
    if path.startswith("/") or (len(path) > 1 and path[1] == ":" and path[0].isalpha()):
        return "an absolute path", "store paths relative to the team folder"
    parts = [p for p in path.split("/") if p not in ("", ".")]
    if ".." in parts:
        return "a path going up out of the folder (..)", "store paths relative to the team folder, without .."
    if not parts:
        return "an empty name", "give every file a name of its own inside the folder"
    return next(filter(None, map(name_problem, parts)), None)


class Tally:
    """Counts entries and bytes against :class:`Limits`, refusing the first entry over them."""

    def __init__(self, limits: Limits = Limits(), packed_bytes: int | None = None):
        self.limits, self.packed_bytes = limits, packed_bytes
        self.entries = 0
        self.total_bytes = 0

    def add(self, name: str, size: int = 0) -> None:
        """Count one entry of ``size`` bytes; :class:`Unsafe` (naming it) when a limit is passed."""
        lim = self.limits
        self.entries += 1
        self.total_bytes += max(int(size), 0)
        if self.entries > lim.max_entries:
            raise Unsafe(name, f"more than {lim.max_entries} files and folders",
                         "send the result files (and code) only, or pack the rest into fewer files")
        if self.total_bytes > lim.max_total_bytes:
            raise Unsafe(name, f"more than {lim.max_total_bytes / 2**20:.0f} MiB in all (this file is "
                               f"{size / 2**20:.1f} MiB)", "send the result files (and code) only")
        packed = self.packed_bytes
        if packed is not None and self.total_bytes > lim.ratio_floor_bytes \
                and self.total_bytes > lim.max_expansion_ratio * max(packed, 1):
            raise Unsafe(name, f"unpacks to more than {lim.max_expansion_ratio:g} times the archive's size "
                               f"({self.total_bytes / 2**20:.0f} MiB from {packed / 2**20:.2f} MiB)",
                         "send an archive of ordinary files, not one built to expand")


@dataclass(frozen=True)
class Entry:
    """One checked entry of a folder or an archive: its relative ``/``-separated path, kind and size (bytes)."""

    path: str
    is_dir: bool
    size: int = 0
    executable: bool = False


def check_folder(folder: str | os.PathLike, limits: Limits = Limits()) -> list[Entry]:
    """Check everything under ``folder`` without following a link; :class:`Unsafe` for the first bad entry.

    Entries are visited in name order, hidden ones included; a refusal names
    the entry by its path relative to ``folder``. ``folder`` itself must be a
    folder, not a link to one.

    Returns
    -------
    list of Entry
        Every entry, parents before their contents.
    """
    folder = Path(folder)
    tally = Tally(limits)
    st = os.lstat(folder)
    problem = kind_problem(st.st_mode) or (None if stat.S_ISDIR(st.st_mode) else ("not a folder", SPECIAL_HINT))
    if problem:
        raise Unsafe(folder.name, *problem)
    found: list[Entry] = []
    stack = [""]
    while stack:
        rel = stack.pop()
        with os.scandir(folder / rel) as it:
            entries = sorted(it, key=lambda e: e.name)
        subdirs = []
        for e in entries:
            name = f"{rel}/{e.name}" if rel else e.name
            problem = name_problem(e.name)
            if problem:
                raise Unsafe(shown_name(name), *problem)
            st = e.stat(follow_symlinks=False)
            problem = kind_problem(st.st_mode, st.st_nlink)
            if problem:
                raise Unsafe(name, *problem)
            is_dir = stat.S_ISDIR(st.st_mode)
            tally.add(name, 0 if is_dir else st.st_size)
            found.append(Entry(name, is_dir, 0 if is_dir else st.st_size, bool(st.st_mode & stat.S_IXUSR)))
            if is_dir:
                subdirs.append(name)
        stack.extend(reversed(subdirs))
    return found


def open_regular(path: str | os.PathLike) -> int:
    """A read-only descriptor of ``path``, a regular file with one name; its last component never followed.

    Raises
    ------
    FileNotFoundError
        No such file.
    Unsafe
        A link, a hard link, a device, a FIFO, a socket, a folder, or a file that cannot be opened.
    """
    path = Path(path)
    st = os.lstat(path)
    problem = kind_problem(st.st_mode, st.st_nlink) or (("a folder", "send it as a plain file")
                                                        if stat.S_ISDIR(st.st_mode) else None)
    if problem:
        raise Unsafe(path.name, *problem)
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise Unsafe(path.name, "a symbolic link", LINK_HINT) from None
        raise Unsafe(path.name, f"cannot read ({exc.strerror})", "send it as a readable file") from None
    now = os.fstat(fd)
    if (now.st_dev, now.st_ino) != (st.st_dev, st.st_ino) or kind_problem(now.st_mode, now.st_nlink):
        os.close(fd)
        raise Unsafe(path.name, "changed while it was opened", "send it again, as a plain file")
    return fd


def read_bytes(path: str | os.PathLike, max_bytes: int) -> bytes:
    """The content of ``path`` (:func:`open_regular`), refusing a file over ``max_bytes`` before reading it.

    Raises
    ------
    FileNotFoundError, Unsafe, TooLarge
    """
    fd = open_regular(path)
    with os.fdopen(fd, "rb") as f:
        size = os.fstat(fd).st_size
        if size > max_bytes:
            raise TooLarge(Path(path).name, size, max_bytes)
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:  # it grew while being read
        raise TooLarge(Path(path).name, len(data), max_bytes)
    return data
