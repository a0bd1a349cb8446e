"""Atomic writes: a reader sees a whole file or the old one, never half of one.

Every output of the harness (references, scores, reports, run records) goes
through these helpers, so that an interrupted command leaves nothing
half-written behind. A set of files goes through :func:`staged_dir` (files
renamed in one by one, other files of the folder kept: contests, references)
or :func:`replaced_dir` (the whole folder swapped: ``harness score``'s results).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import threading
import time
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any

from harness.errors import HarnessError


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def current_umask() -> int:
    """The process' umask (``os.umask`` reads it only by setting it: it is set back at once)."""
    return _umask()


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, fsync, rename).

    Parameters
    ----------
    path : path-like
        Destination; its parent folder is created if needed.
    data : bytes
        Content.

    Returns
    -------
    Path
        The destination path.
    """
    with replacing(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


@contextlib.contextmanager
def replacing(path: str | os.PathLike, *, keep_suffix: bool = False) -> Iterator[Path]:
    """A temporary path next to ``path``, renamed onto it when the block succeeds, removed otherwise.

    For writers that need a file name rather than bytes (a muxer, a plotting
    library). The temporary file is hidden and ends in ``.tmp`` (so that no
    reader globbing ``*.csv`` picks it up), or, with ``keep_suffix``, in the
    destination's suffix (for a writer that guesses the format from the name).
    It is fsynced before the rename and gets the usual mode of a new file (the
    umask), not ``mkstemp``'s 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = (path.suffix or ".tmp") if keep_suffix else ".tmp"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        os.close(fd)
        yield Path(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically. See :func:`write_bytes`."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON (NaN is refused: it is not JSON) to ``path`` atomically."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


@contextlib.contextmanager
def staged_dir(final_dir: str | os.PathLike) -> Iterator[Path]:
    """Stage a set of output files, then move them into ``final_dir`` only if the block succeeds.

    Files written into the yielded staging folder (a hidden sibling of the
    outputs, on the same file system) are renamed into ``final_dir`` one by one
    when the ``with`` block ends without an exception. On an exception, or an
    interruption, the staging folder is removed and ``final_dir`` is left as it
    was. Each file is replaced atomically; files of ``final_dir`` not written
    in the block are kept.

    Parameters
    ----------
    final_dir : path-like
        The folder that receives the outputs; created if needed.

    Yields
    ------
    Path
        The staging folder.
    """
    final_dir = Path(final_dir)
    if final_dir.exists() and not final_dir.is_dir():
        raise HarnessError("is a file, not a folder", path=final_dir, hint="give a folder path (new or existing)")
    final_dir.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".staging-", dir=final_dir))
    try:
        yield stage
        for src in sorted(stage.rglob("*")):
            if src.is_file():
                dst = final_dir / src.relative_to(stage)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where that is not available."""
    import ctypes
    import errno

    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):  # the file system cannot: two renames instead
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def _remove_stale_stages(final_dir: Path) -> None:
    """Remove hidden sibling folders left by :func:`replaced_dir` in processes that no longer exist."""
    for old in final_dir.parent.glob(f".{final_dir.name}.staging-*-*"):
        pid = old.name.removeprefix(f".{final_dir.name}.staging-").split("-")[0]
        if pid.isdigit() and not Path(f"/proc/{pid}").exists() and old.is_dir() and not old.is_symlink():
            shutil.rmtree(old, ignore_errors=True)


#: The file :func:`replaced_dir` leaves in every folder it writes: its proof that the folder is its own to
#: replace. A non-empty folder without it is never replaced (its files might be the user's).
OWNED_MARKER = ".harness-owned"


def check_replaceable(final_dir: str | os.PathLike, owned: Collection[str]) -> None:
    """Refuse, before any work, a ``final_dir`` that :func:`replaced_dir` would refuse (see there).

    Replaceable: a path whose parents are folders (or do not exist yet), and
    that is new, an empty folder, or a folder this function's
    :func:`replaced_dir` wrote (it holds :data:`OWNED_MARKER`) holding only
    regular files named in ``owned``; never the current folder or one holding it.

    Raises
    ------
    HarnessError
    """
    final_dir = Path(final_dir)
    for parent in final_dir.absolute().parents:
        if parent.exists() and not parent.is_dir():
            raise HarnessError("is a file, not a folder", path=parent,
                               hint=f"give a path for {final_dir.name} whose parents are folders")
    if final_dir.exists() and not final_dir.is_dir():
        raise HarnessError("is a file, not a folder", path=final_dir,
                           hint="give a folder path (new, or one this command wrote)")
    if not final_dir.exists():
        return
    cwd = Path.cwd().resolve()
    if cwd == final_dir.resolve() or cwd.is_relative_to(final_dir.resolve()):
        raise HarnessError("is the current folder (or holds it): it is replaced as a whole", path=final_dir,
                           hint="give a folder of its own, e.g. results/")
    entries = [p for p in final_dir.iterdir() if p.name != OWNED_MARKER]
    if not entries:
        return
    foreign = sorted(p.name for p in entries if p.name not in owned or p.is_symlink() or not p.is_file())
    if foreign:
        raise HarnessError(f"holds files this command did not write ({', '.join(foreign[:5])}"
                           f"{', ...' if len(foreign) > 5 else ''}); the folder is replaced as a whole",
                           path=final_dir, hint="give a new or empty folder, or one this command wrote")
    if not (final_dir / OWNED_MARKER).is_file():
        raise HarnessError(f"was not written by this command (no {OWNED_MARKER}: {', '.join(sorted(e.name for e in entries)[:3])}"
                           f" may be yours); the folder is replaced as a whole", path=final_dir,
                           hint="give a new or empty folder, or remove those files yourself")


@contextlib.contextmanager
def replaced_dir(final_dir: str | os.PathLike, owned: Collection[str]) -> Iterator[Path]:
    """Stage a complete folder, then put it in the place of ``final_dir`` as one set.

    Unlike :func:`staged_dir` (which renames files into a folder one by one and
    keeps the others), the old folder is replaced as a whole: no file of an
    earlier set survives beside the new one, and a reader sees the old set or
    the new one, never a mix. The staging folder is a hidden sibling of
    ``final_dir`` (same file system); when the block succeeds it is exchanged
    with ``final_dir`` in one ``renameat2(RENAME_EXCHANGE)`` (or, where the
    file system cannot, two renames: the old folder is put back if the second
    fails) and the old set is removed after. On an exception or an
    interruption in the block, ``final_dir`` is left as it was.

    Parameters
    ----------
    final_dir : path-like
        The folder to replace (new, empty, or written by an earlier call: holding
        :data:`OWNED_MARKER` and only regular files named in ``owned``).
    owned : collection of str
        The names this set may hold: a ``final_dir`` holding anything else is
        refused (it would be deleted), as is the current folder.

    Yields
    ------
    Path
        The staging folder, empty.

    Raises
    ------
    HarnessError
        ``final_dir`` or a parent is a file; ``final_dir`` is the current folder, holds other files, or
        was not written by this function.
    """
    final_dir = Path(os.path.realpath(final_dir))  # a link to a folder: the folder is replaced, the link kept
    check_replaceable(final_dir, owned)
    final_dir.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_stages(final_dir)
    stage = Path(tempfile.mkdtemp(prefix=f".{final_dir.name}.staging-{os.getpid()}-", dir=final_dir.parent))
    try:
        yield stage
        write_text(stage / OWNED_MARKER, "written by harness; replaced as a whole by the next run that writes here\n")
        os.chmod(stage, 0o777 & ~_umask())  # mkdtemp's 0700 would become the results folder's mode
        check_replaceable(final_dir, owned)
        if not final_dir.exists():
            os.rename(stage, final_dir)
        elif not _exchange(stage, final_dir):
            old = Path(tempfile.mkdtemp(prefix=f".{final_dir.name}.staging-{os.getpid()}-", dir=final_dir.parent))
            try:
                os.rename(final_dir, old / "old")
                try:
                    os.rename(stage, final_dir)
                except BaseException:
                    os.rename(old / "old", final_dir)
                    raise
            finally:
                if final_dir.is_dir():  # never the old set while it is not back in place
                    shutil.rmtree(old, ignore_errors=True)
        with contextlib.suppress(OSError):  # the renames on disk, where the file system allows it
            fd = os.open(final_dir.parent, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
    finally:
        shutil.rmtree(stage, ignore_errors=True)  # after an exchange, the old set


def swap_in(new_dir: str | os.PathLike, final_dir: str | os.PathLike, keep: str | os.PathLike) -> None:
    """Put the folder ``new_dir`` in the place of the folder ``final_dir`` in one step; the old one goes to ``keep``.

    A reader of ``final_dir`` sees the old folder or the new one, never a mix
    (``renameat2(RENAME_EXCHANGE)``: never neither; where the file system
    cannot, two renames, with a moment between them, the old folder put back
    if the second fails). All three paths must be on one file system;
    ``keep``'s parents are created.
    """
    new_dir, final_dir, keep = Path(new_dir), Path(final_dir), Path(keep)
    keep.parent.mkdir(parents=True, exist_ok=True)
    if _exchange(new_dir, final_dir):
        os.rename(new_dir, keep)
        return
    os.rename(final_dir, keep)
    try:
        os.rename(new_dir, final_dir)
    except BaseException:
        os.rename(keep, final_dir)
        raise


@contextlib.contextmanager
def exclusive(final_dir: str | os.PathLike, *, cancel: threading.Event | None = None,
              poll_s: float = 0.05) -> Iterator[Path]:
    """Hold the lock of ``final_dir``: processes (or threads) that write one folder take turns.

    The lock is ``flock`` on a hidden sibling file, ``.<name>.lock``, which the holder removes when it
    lets go. A waiter that finds the file it locked removed or replaced meanwhile locks the new one: never two
    holders at once. A holder that dies lets go with its file descriptors (the kernel's doing), so a killed
    process never leaves the folder locked, at most an empty lock file that the next holder reuses. On a file
    system without ``flock`` the block runs unlocked, as it would without this lock. Not re-entrant: a thread
    that holds the lock of a folder must not ask for it again.

    Parameters
    ----------
    final_dir : path-like
        The folder (it need not exist; its parent is created).
    cancel : threading.Event, optional
        Set while waiting: raise KeyboardInterrupt instead of waiting on.
    poll_s : float
        How often a waiter tries again, in seconds.

    Yields
    ------
    Path
        The lock file.
    """
    import errno
    import fcntl

    final_dir = Path(final_dir)
    final_dir.parent.mkdir(parents=True, exist_ok=True)
    lock = final_dir.parent / f".{final_dir.name}.lock"
    while True:
        fd = os.open(lock, os.O_RDONLY | os.O_CREAT, 0o644)  # read-only: another user's lock file opens too
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if cancel is not None and cancel.is_set():
                        raise KeyboardInterrupt from None
                    time.sleep(poll_s)
                except OSError as exc:  # a file system without flock (some FUSE, CIFS, Lustre mounts)
                    if exc.errno not in (errno.ENOLCK, errno.ENOSYS, errno.EOPNOTSUPP, errno.EINVAL):
                        raise
                    with contextlib.suppress(OSError):
                        os.unlink(lock)
                    yield lock  # no turns to take there: as without the lock
                    return
            try:
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:  # the last holder removed it after we opened it: lock the next one
                same = False
            if same:
                try:
                    yield lock
                finally:
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(lock)
                return
        finally:
            os.close(fd)
