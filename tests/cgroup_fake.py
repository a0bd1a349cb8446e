"""A fake cgroup2 hierarchy for the cgroup tests (no tests here): a plain folder, and a file-system door that
keeps the kernel's rules on it.

A regular file cannot refuse a write by itself, so the fake is the door the
cgroup code writes through (:class:`harness.cgroups.CgroupFs`): :class:`FakeCgroupFs`.
Layout: ``root`` is the cgroup2 mount; a cgroup is a folder holding
``cgroup.controllers`` (what its parent enables for it), ``cgroup.subtree_control``,
``cgroup.procs``, ``cpu.stat``, ``cgroup.kill`` and the files of each controller
its parent enables (``memory.max``, ``pids.max``...). The rules kept:

- no internal processes: writing ``+ctrl`` to ``cgroup.subtree_control`` of a
  cgroup whose ``cgroup.procs`` is not empty fails with EBUSY, and so does
  moving a process into a cgroup that enables controllers for its children;
- a controller can be enabled only if ``cgroup.controllers`` offers it (ENOENT);
- writing a pid into ``cgroup.procs`` moves it out of every other cgroup;
- delegation: in a cgroup of ``delegated`` only ``cgroup.procs``,
  ``cgroup.subtree_control`` and new children may be written (what systemd
  hands over with ``Delegate=yes``); cgroups made through the fake are wholly
  writable; anything else fails with EACCES, the root included;
- a file the kernel does not make cannot be written (ENOENT); a cgroup holding
  processes or children cannot be removed (EBUSY).

Every write is logged in ``writes`` (path, text), refused ones too, so a test can
say what was never attempted.
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

from harness import cgroups

#: Files a controller puts in each child cgroup, with their initial content.
CONTROLLER_FILES = {
    "memory": {"memory.max": "max\n", "memory.swap.max": "max\n", "memory.peak": "0\n",
               "memory.events": "low 0\nhigh 0\nmax 0\noom 0\noom_kill 0\n"},
    "pids": {"pids.max": "max\n", "pids.events": "max 0\n"},
}
CORE_FILES = {"cgroup.procs": "", "cgroup.subtree_control": "", "cpu.stat": "usage_usec 0\n", "cgroup.kill": ""}
DELEGATED_FILES = ("cgroup.procs", "cgroup.subtree_control", "cgroup.threads")


def _fail(code: int, path: Path):
    return OSError(code, os.strerror(code), str(path))


class FakeCgroupFs(cgroups.CgroupFs):
    """The kernel's cgroup2 rules over the folder ``root`` (see the module's docstring)."""

    def __init__(self, root: Path, delegated: tuple[Path, ...] = ()):
        self.root = root
        self.delegated = {Path(p) for p in delegated}
        self.made: set[Path] = set()
        self.writes: list[tuple[Path, str]] = []

    # -- building the tree (the test's side, no rules)
    def add(self, rel: str, controllers: str = "", enabled: str = "", procs: tuple[int, ...] = ()) -> Path:
        """A cgroup at ``root/rel`` offering ``controllers``, enabling ``enabled`` for children, holding ``procs``."""
        d = self.root / rel if rel else self.root
        d.mkdir(parents=True, exist_ok=True)
        for name, text in CORE_FILES.items():
            (d / name).write_text(text)
        (d / "cgroup.controllers").write_text(controllers + "\n")
        (d / "cgroup.subtree_control").write_text(enabled + "\n")
        (d / "cgroup.procs").write_text("".join(f"{p}\n" for p in procs))
        return d

    def procs(self, d: Path) -> list[str]:
        return (d / "cgroup.procs").read_text().split()

    # -- the door
    def _writable(self, path: Path) -> bool:
        cg = path.parent
        return cg in self.made or (cg in self.delegated and path.name in DELEGATED_FILES)

    def write(self, path: Path, text: str) -> None:
        path = Path(path)
        self.writes.append((path, text))
        if not path.is_file():
            raise _fail(errno.ENOENT, path)
        if not self._writable(path):
            raise _fail(errno.EACCES, path)
        cg = path.parent
        if path.name == "cgroup.subtree_control":
            wanted = [w.lstrip("+") for w in text.split() if w.startswith("+")]
            if not set(wanted) <= set((cg / "cgroup.controllers").read_text().split()):
                raise _fail(errno.ENOENT, path)
            if wanted and self.procs(cg):
                raise _fail(errno.EBUSY, path)
            enabled = sorted(set(path.read_text().split()) | set(wanted))
            path.write_text(" ".join(enabled) + "\n")
            for child in (c for c in cg.iterdir() if c.is_dir()):
                self._populate(child, enabled)
        elif path.name == "cgroup.procs":
            if (cg / "cgroup.subtree_control").read_text().split():
                raise _fail(errno.EBUSY, path)
            pid = text.strip()
            for other in self.root.rglob("cgroup.procs"):
                kept = [p for p in other.read_text().split() if p != pid]
                other.write_text("".join(f"{p}\n" for p in kept))
            path.write_text(path.read_text() + f"{pid}\n")
        else:
            path.write_text(text)

    def _populate(self, d: Path, enabled: list[str]) -> None:
        (d / "cgroup.controllers").write_text(" ".join(enabled) + "\n")
        for ctrl in enabled:
            for name, text in CONTROLLER_FILES.get(ctrl, {}).items():
                if not (d / name).exists():
                    (d / name).write_text(text)

    def mkdir(self, path: Path) -> None:
        path = Path(path)
        if path.exists():
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(path))
        if path.parent not in self.made and path.parent not in self.delegated:
            raise _fail(errno.EACCES, path)
        path.mkdir()
        for name, text in CORE_FILES.items():
            (path / name).write_text(text)
        self._populate(path, (path.parent / "cgroup.subtree_control").read_text().split())
        self.made.add(path)

    def rmdir(self, path: Path) -> None:
        path = Path(path)
        if not path.is_dir():
            raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), str(path))
        if self.procs(path) or any(c.is_dir() for c in path.iterdir()):
            raise _fail(errno.EBUSY, path)
        shutil.rmtree(path)
        self.made.discard(path)


def fake_host(root: Path, own: str, *, delegated: tuple[str, ...] = (), root_enabled: str = "",
              own_procs: tuple[int, ...] | None = None, systemd_run: str | None = None,
              systemd_user: bool = False) -> cgroups.CgroupHost:
    """A v2-only host whose harness process (this test's pid) is in the cgroup ``own`` of a fake tree at ``root``.

    The root offers ``cpu io memory pids`` and enables ``root_enabled``; every
    cgroup between the root and ``own`` offers memory and pids. ``own`` holds
    ``own_procs`` (default: the harness alone); ``delegated`` are the cgroups
    handed to the harness' user.
    """
    fs = FakeCgroupFs(root, tuple(root / d.lstrip("/") for d in delegated))
    procs = (os.getpid(),) if own_procs is None else own_procs
    parts = [p for p in own.split("/") if p]
    fs.add("", "cpu io memory pids", root_enabled, () if parts else procs)
    for i in range(1, len(parts) + 1):
        last = i == len(parts)
        fs.add("/".join(parts[:i]), "memory pids", "" if last else "memory pids", procs if last else ())
    return cgroups.CgroupHost(v2=root, v2_own=own, systemd_run=systemd_run, systemd_user=systemd_user,
                              fs=fs)
