"""Atomic writes: a reader sees a whole file or the old one, never half of one.

Every output of the harness (references, scores, reports, run records) goes
through these helpers, so that an interrupted command leaves nothing
half-written behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

from harness.errors import HarnessError


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
