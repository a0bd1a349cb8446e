"""Taking a team's upload in (``harness submissions add``): a zip, a tar or a folder, checked whole, then unpacked.

Every member is checked before anything is written, by the rules of
:mod:`harness.safe_files` (the scorer applies the same to a folder that came
another way): regular files and folders only (no symbolic or hard link, no
device, FIFO or socket), relative paths without ``..``, UTF-8 printable
names, no name twice, at most :data:`harness.safe_files.MAX_ENTRIES` entries
and :data:`harness.safe_files.MAX_TOTAL_BYTES` bytes, and an archive may not
unpack to more than :data:`harness.safe_files.MAX_EXPANSION_RATIO` times its
size. A tar's members are then extracted through :func:`tarfile.data_filter`.
The first refusal is one line naming the member and the rule.

The members are written into a hidden folder beside the team's, which then
takes the place of ``submissions/NAME/`` in one step; an earlier submission
is moved to ``submissions/.history/NAME/<UTC time>/``. An archive whose
members all sit in one folder (``team-a/C1.csv``: a zipped folder) is
unpacked from inside that folder, unless the folder is a challenge's
result folder (``c1/``).
"""

from __future__ import annotations

import lzma
import os
import shutil
import stat
import tarfile
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import BinaryIO

from harness import atomic, challenges
from harness.errors import HarnessError
from harness.safe_files import (Entry, Limits, Tally, Unsafe, check_folder, kind_problem, open_regular, path_problem,
                                shown_name)

#: The folder of ``submissions/`` that keeps each team's earlier uploads (hidden: never scored).
HISTORY = ".history"
#: Longest team name, characters.
MAX_TEAM_NAME = 100
#: Zip compression methods :mod:`zipfile` reads.
ZIP_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA)
SUBMISSION_DOC = "docs/submission-format.md"
#: What reading a broken archive raises, besides OSError (a bad gzip stream is one).
ARCHIVE_ERRORS = (EOFError, zipfile.BadZipFile, tarfile.TarError, lzma.LZMAError, zlib.error, ValueError)


@dataclass(frozen=True)
class Added:
    """What :func:`add_submission` did.

    Attributes
    ----------
    team : str
    path : Path
        The team's folder, ``submissions/NAME``.
    kind : {"zip", "tar", "folder"}
        What the upload was.
    files : int
        Files written (folders not counted).
    total_bytes : int
    previous : Path or None
        Where the earlier submission is kept (``submissions/.history/NAME/<UTC time>``), if there was one.
    """

    team: str
    path: Path
    kind: str
    files: int
    total_bytes: int
    previous: Path | None = None


def check_team_name(team: str) -> str:
    """``team`` if it can name a team's folder: one path component, printable, not starting with ``.`` or ``_``.

    Raises
    ------
    HarnessError
    """
    hint = "give a name such as team-a (letters, digits, - and _; not starting with . or _)"
    shown = shown_name(team)
    if not team or team != team.strip():
        raise HarnessError(f"team name {shown!r} is empty or has spaces at an end", hint=hint)
    if "/" in team or "\\" in team or team in (".", ".."):
        raise HarnessError(f"team name {shown!r} is not one folder name", hint=hint)
    if team.startswith((".", "_")):
        raise HarnessError(f"team name {shown!r} starts with {team[0]!r}: such folders are not scored", hint=hint)
    problem = path_problem(team)
    if problem:
        raise HarnessError(f"team name {shown!r}: {problem[0]}", hint=hint)
    if len(team) > MAX_TEAM_NAME:
        raise HarnessError(f"team name is {len(team)} characters, over {MAX_TEAM_NAME}", hint=hint)
    return team


# --- listing an upload: every member checked, nothing written ------------------------------------------------


class _Layout:
    """The paths seen so far: a name twice, or a file where a folder is needed, is refused."""

    def __init__(self):
        self.files: set[str] = set()
        self.dirs: set[str] = set()

    def add(self, entry: Entry) -> None:
        parts = entry.path.split("/")
        for i in range(1, len(parts)):
            parent = "/".join(parts[:i])
            if parent in self.files:
                raise Unsafe(entry.path, f"inside {parent}, which is a file", "store each name once")
            self.dirs.add(parent)
        if entry.path in self.files or (not entry.is_dir and entry.path in self.dirs):
            raise Unsafe(entry.path, "appears twice in the archive", "store each name once")
        (self.dirs if entry.is_dir else self.files).add(entry.path)


def _normal(path: str) -> str:
    return "/".join(p for p in path.split("/") if p not in ("", "."))


def _checked(name: str, is_dir: bool, size: int, mode: int, tally: Tally, layout: _Layout) -> Entry:
    """The :class:`Entry` of one archive member, or :class:`Unsafe` naming it."""
    problem = path_problem(name)
    if problem:
        raise Unsafe(shown_name(name), *problem)
    problem = kind_problem(mode) if stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR) else None
    if problem:
        raise Unsafe(name, *problem)
    entry = Entry(_normal(name), is_dir, 0 if is_dir else size, bool(mode & stat.S_IXUSR))
    tally.add(entry.path, entry.size)
    layout.add(entry)
    return entry


def _zip_name(info: zipfile.ZipInfo) -> str:
    """A zip member's name as its bytes say (UTF-8; undecodable bytes as surrogates, refused later)."""
    if info.flag_bits & 0x800:
        return info.orig_filename
    return os.fsdecode(info.orig_filename.encode("cp437"))  # zipfile decodes names without the UTF-8 flag as cp437


def _zip_members(zf: zipfile.ZipFile, limits: Limits, packed_bytes: int) -> Iterator[tuple[zipfile.ZipInfo, Entry]]:
    tally, layout = Tally(limits, packed_bytes), _Layout()
    for info in zf.infolist():
        name = _zip_name(info)
        mode = info.external_attr >> 16 if info.create_system == 3 else 0
        if info.flag_bits & 0x1:
            raise Unsafe(shown_name(name), "encrypted", "send the archive without a password")
        if info.compress_type not in ZIP_METHODS:
            raise Unsafe(shown_name(name), f"compressed by an unknown method ({info.compress_type})",
                         "store or deflate the files (any zip tool's default)")
        yield info, _checked(name, name.endswith("/"), info.file_size, mode, tally, layout)


#: ``st_mode`` file type of each tar member type (regular files: any other type :meth:`tarfile.TarInfo.isreg` accepts).
TAR_TYPES = {tarfile.SYMTYPE: stat.S_IFLNK, tarfile.CHRTYPE: stat.S_IFCHR, tarfile.BLKTYPE: stat.S_IFBLK,
             tarfile.FIFOTYPE: stat.S_IFIFO, tarfile.DIRTYPE: stat.S_IFDIR}


def _tar_members(tar: tarfile.TarFile, limits: Limits, packed_bytes: int) -> Iterator[tuple[tarfile.TarInfo, Entry]]:
    """Each member of ``tar`` with its checked entry, read lazily: an oversized member is refused at its header.

    These checks refuse all that :func:`tarfile.data_filter` would, and more
    (any link); the filter still extracts each member (:func:`_write`).
    """
    tally, layout = Tally(limits, packed_bytes), _Layout()
    for m in tar:
        kind = stat.S_IFREG if m.isreg() else TAR_TYPES.get(m.type)
        if m.islnk():
            raise Unsafe(shown_name(m.name), "a hard link", "store the file itself, once")
        if kind is None:
            raise Unsafe(shown_name(m.name), "not a regular file (an unknown member type)",
                         "store plain files and folders only")
        yield m, _checked(m.name, m.isdir(), m.size, kind | (m.mode & 0o7777), tally, layout)


# --- the upload's kinds --------------------------------------------------------------------------------------


def _kind(source: Path) -> str:
    if source.is_dir():
        return "folder"
    if not source.is_file():
        raise HarnessError("no such archive or folder", path=source, hint="give a .zip, .tar, .tar.gz, .tar.xz or a folder")
    if zipfile.is_zipfile(source):
        return "zip"
    try:
        if tarfile.is_tarfile(source):
            return "tar"
    except (OSError, EOFError, tarfile.TarError):
        pass
    raise HarnessError("not a zip or tar archive (nor a folder)", path=source,
                       hint="send a .zip, .tar, .tar.gz or .tar.xz, or unpack it first")


def _unreadable(source: Path, exc: BaseException) -> HarnessError:
    return HarnessError(f"cannot be read as an archive ({type(exc).__name__})", path=source,
                        hint="check the upload is whole, or ask the team to send it again")


def _refused(source: Path, exc: Unsafe) -> HarnessError:
    return HarnessError(f"member {exc.message}", path=source, hint=f"{exc.hint}; nothing was written ({SUBMISSION_DOC})")


def _prefix(entries: list[Entry]) -> str:
    """The one folder every member sits in (a zipped folder), to unpack from inside; "" when there is none."""
    tops = {e.path.split("/", 1)[0] for e in entries}
    if len(tops) != 1:
        return ""
    top = tops.pop()
    inside = any(e.path.startswith(f"{top}/") for e in entries)
    is_file = any(e.path == top and not e.is_dir for e in entries)
    return f"{top}/" if inside and not is_file and top not in challenges.names() else ""


def list_upload(source: str | os.PathLike, limits: Limits = Limits()) -> tuple[str, list[Entry]]:
    """Check a whole upload without writing anything: (its kind, its entries).

    Raises
    ------
    HarnessError
        One line: the upload, the member and the rule it breaks.
    """
    source = Path(source)
    kind = _kind(source)
    try:
        if kind == "folder":
            return kind, check_folder(source, limits)
        packed = source.stat().st_size
        if kind == "zip":
            with zipfile.ZipFile(source) as zf:
                return kind, [e for _, e in _zip_members(zf, limits, packed)]
        with tarfile.open(source, "r:*", encoding="utf-8", errors="surrogateescape") as tar:
            return kind, [e for _, e in _tar_members(tar, limits, packed)]
    except Unsafe as exc:
        raise _refused(source, exc) from None
    except UnicodeDecodeError:  # a zip member flagged UTF-8 whose name is not
        raise HarnessError("member names are not valid UTF-8", path=source,
                           hint="rename the files with UTF-8 characters (plain ASCII is best)") from None
    except (OSError, *ARCHIVE_ERRORS) as exc:
        if isinstance(exc, FileNotFoundError | PermissionError) and kind == "folder":
            raise
        raise _unreadable(source, exc) from None


# --- writing ---------------------------------------------------------------------------------------------------


def _copy(src: BinaryIO, dst_path: Path, size: int, name: str, executable: bool) -> int:
    """Copy exactly ``size`` bytes (the size that was checked) from ``src``; Unsafe if it holds more."""
    with open(dst_path, "xb") as dst:
        left = size
        while left > 0:
            chunk = src.read(min(left, 1 << 20))
            if not chunk:
                raise Unsafe(name, "shorter than it says", "send the archive again")
            dst.write(chunk)
            left -= len(chunk)
        if src.read(1):
            raise Unsafe(name, "longer than it says (a malformed archive)", "send the archive again")
    if executable:
        os.chmod(dst_path, 0o777 & ~atomic.current_umask())
    return size


def _write(source: Path, kind: str, limits: Limits, stage: Path, prefix: str) -> tuple[int, int]:
    """Write the upload's members into ``stage`` (checked again on the way); (files, bytes) written."""
    files = total = 0

    def target(entry: Entry) -> Path | None:
        rel = entry.path[len(prefix):] if prefix else entry.path
        return stage / rel if rel else None

    if kind == "folder":
        for entry in check_folder(source, limits):
            dst = target(entry)
            if entry.is_dir:
                dst.mkdir(parents=True, exist_ok=True)
                continue
            with os.fdopen(open_regular(source / entry.path), "rb") as src:
                total += _copy(src, dst, entry.size, entry.path, entry.executable)
            files += 1
    elif kind == "zip":
        with zipfile.ZipFile(source) as zf:
            for info, entry in _zip_members(zf, limits, source.stat().st_size):
                dst = target(entry)
                if dst is None or entry.is_dir:
                    if dst is not None:
                        dst.mkdir(parents=True, exist_ok=True)
                    continue
                dst.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(info) as src:
                    total += _copy(src, dst, entry.size, entry.path, entry.executable)
                files += 1
    else:
        with tarfile.open(source, "r:*", encoding="utf-8", errors="surrogateescape") as tar:
            for m, entry in _tar_members(tar, limits, source.stat().st_size):
                rel = entry.path[len(prefix):] if prefix else entry.path
                if not rel:
                    continue
                try:
                    tar.extract(m.replace(name=rel, deep=False), stage, filter="data")
                except tarfile.FilterError as exc:
                    raise Unsafe(entry.path, f"refused by tarfile's data filter ({type(exc).__name__})",
                                 "store plain files and folders only") from None
                files += not entry.is_dir
                total += entry.size
    return files, total


def _stamp(history: Path) -> Path:
    """A new ``history/<UTC time>`` path."""
    base = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    path, n = history / base, 1
    while os.path.lexists(path):
        path, n = history / f"{base}-{n}", n + 1
    return path


def add_submission(source: str | os.PathLike, team: str, *, into: str | os.PathLike = "submissions",
                   limits: Limits = Limits()) -> Added:
    """Check a team's upload whole, then make it ``into/team/``, keeping the earlier one in ``into/.history/team/``.

    Parameters
    ----------
    source : path-like
        A zip, a tar (plain, gzip, xz or bzip2), or a folder.
    team : str
        The team's name, its folder's name (:func:`check_team_name`).
    into : path-like
        The submissions folder (created if needed).
    limits : harness.safe_files.Limits
        How many entries and bytes, and what expansion ratio, the upload may have.

    Returns
    -------
    Added

    Raises
    ------
    HarnessError
        A bad team name, an upload that is not an archive or a folder, or one member breaking a rule
        (nothing is written then); ``into/team`` a file or a link.
    """
    source, into = Path(source), Path(into)
    team = check_team_name(team)
    kind, entries = list_upload(source, limits)
    final = into / team
    if os.path.lexists(final) and (final.is_symlink() or not final.is_dir()):
        raise HarnessError("is not a folder (a file or a link)", path=final, hint="remove it, then add the upload again")
    prefix = _prefix(entries) if kind != "folder" else ""
    into.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{team}.adding-", dir=into))
    try:
        try:
            files, total = _write(source, kind, limits, stage, prefix)
        except Unsafe as exc:  # the upload changed since it was checked, or its data is not what its headers say
            raise _refused(source, exc) from None
        except ARCHIVE_ERRORS as exc:  # a member's data is corrupt (its headers were whole)
            raise _unreadable(source, exc) from None
        os.chmod(stage, 0o777 & ~atomic.current_umask())
        previous = None
        if final.is_dir():
            previous = _stamp(into / HISTORY / team)
            atomic.swap_in(stage, final, previous)
        else:
            os.rename(stage, final)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return Added(team, final, kind, files, total, previous)
