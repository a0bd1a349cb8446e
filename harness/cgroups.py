"""The cgroup of one run: made the way the kernel delegates cgroups, or refused; its limits, counters and killing.

A run's memory and process limits must hold for its whole process tree, so
each run gets a cgroup of its own (``docs/sandbox.md``, "How enforcement is
chosen"), tried in this order:

1. **cgroup v2** under the harness' own cgroup (the ``0::`` line of
   ``/proc/self/cgroup``): the harness moves itself into a leaf of it and
   enables the memory and pids controllers for its children (:func:`_v2_base`);
2. **cgroup v1**: one cgroup per controller, under the harness' own;
3. a **systemd scope** per run, when a systemd manager can start one
   (:func:`systemd_scope_argv`).

When none can be made, the run is refused, unless per-process rlimits alone
are allowed (:data:`WEAK`). Every file access goes through a :class:`CgroupFs`
and every place through a :class:`CgroupHost`, so tests point both at a fake tree.
"""

from __future__ import annotations

import contextlib
import errno
import itertools
import os
import re
import shutil
import signal
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from harness.sandbox import Limits

#: ``enforcement`` of a run limited by per-process rlimits only, allowed by ``--allow-weak-limits``.
WEAK = "rlimit (weak)"

#: What to do when no cgroup can limit a run, said in the reason of a refused run.
CGROUP_HINT = ("run as root, or under `systemd-run --user --scope -p Delegate=yes`, or pass --allow-weak-limits "
               "(per-process rlimits only: a tree of processes can exceed them)")

#: The controllers a run's cgroup needs (``cpu.stat`` needs none in v2).
CONTROLLERS = ("memory", "pids")

#: The v1 controllers used: memory and pids are needed, cpuacct (CPU time) and freezer (killing) when mounted.
V1_CONTROLLERS = ("memory", "pids", "cpuacct", "freezer")


class CgroupFs:
    """The cgroup code's only door to the file system: read, write, make and remove.

    A cgroup's files are made by the kernel: :meth:`write` never creates one.
    Tests pass a fake that keeps the kernel's rules on a plain folder
    (``tests/cgroup_fake.py``).
    """

    def read(self, path: Path) -> str:
        """The text of a cgroup file."""
        return path.read_text()

    def write(self, path: Path, text: str) -> None:
        """Write ``text`` into an existing cgroup file (OSError as the kernel refuses: EBUSY, EACCES, ENOENT...)."""
        fd = os.open(path, os.O_WRONLY | os.O_TRUNC)
        try:
            os.write(fd, text.encode())
        finally:
            os.close(fd)

    def mkdir(self, path: Path) -> None:
        """Make a cgroup (the kernel fills it with its files)."""
        os.mkdir(path)

    def rmdir(self, path: Path) -> None:
        """Remove an empty cgroup."""
        os.rmdir(path)


def _mounts() -> dict[str, str]:
    """cgroup mount points: ``{"v2": path}`` and, for v1, ``{controller: path}``."""
    found = {}
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/mounts").read_text().splitlines():
            dev, mnt, fstype, opts = line.split()[:4]
            if fstype == "cgroup2":
                found.setdefault("v2", mnt)
            elif fstype == "cgroup":
                for opt in opts.split(","):
                    if opt in V1_CONTROLLERS:
                        found.setdefault(opt, mnt)
    return found


def _own_cgroups() -> dict[str, str]:
    """This process' cgroup path per v1 controller, and for v2 under the key ``""``."""
    found = {}
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/cgroup").read_text().splitlines():
            _, ctrls, path = line.split(":", 2)
            for ctrl in ctrls.split(",") if ctrls else [""]:
                found.setdefault(ctrl, path)
    return found


def systemd_manager(systemd_run: str | None, booted: bool, euid: int, env: dict) -> tuple[str | None, bool]:
    """``(systemd-run, user)``: whether a systemd manager can start a scope for this process, and which one.

    Parameters
    ----------
    systemd_run : str or None
        The ``systemd-run`` executable found on PATH.
    booted : bool
        Whether systemd is the init (``/run/systemd/system`` is a folder).
    euid : int
        Root asks the system manager; another user asks its own (``--user``), reached through its bus.
    env : dict
        The environment: ``DBUS_SESSION_BUS_ADDRESS`` or ``XDG_RUNTIME_DIR`` (``<dir>/bus``) locate the user bus.
    """
    if systemd_run is None or not booted:
        return None, False
    if euid == 0:
        return systemd_run, False
    runtime = env.get("XDG_RUNTIME_DIR") or f"/run/user/{euid}"
    if env.get("DBUS_SESSION_BUS_ADDRESS") or os.path.exists(os.path.join(runtime, "bus")):
        return systemd_run, True
    return None, False


@dataclass(frozen=True)
class CgroupHost:
    """The cgroups this process can use: mount points, its own cgroups, systemd, and the file-system door.

    :meth:`detect` reads them from ``/proc/self/mounts``, ``/proc/self/cgroup``
    and PATH; tests build one around a fake hierarchy.

    Attributes
    ----------
    v2 : Path or None
        The cgroup2 mount.
    v2_own : str
        This process' cgroup in it (the ``0::`` line of ``/proc/self/cgroup``).
    v1 : dict of str to Path
        Mount point of each v1 controller of :data:`V1_CONTROLLERS` that is mounted.
    v1_own : dict of str to str
        This process' cgroup per v1 controller.
    systemd_run : str or None
        ``systemd-run``, when a systemd manager can start a delegated scope for a run (:func:`systemd_manager`).
    systemd_user : bool
        Ask the user's manager (``--user``) rather than the system's.
    pid : int
        The harness process: under cgroup v2 it moves itself into a leaf of its own cgroup.
    fs : CgroupFs
    """

    v2: Path | None = None
    v2_own: str = "/"
    v1: dict = field(default_factory=dict)
    v1_own: dict = field(default_factory=dict)
    systemd_run: str | None = None
    systemd_user: bool = False
    pid: int = field(default_factory=os.getpid)
    fs: CgroupFs = field(default_factory=CgroupFs)

    @classmethod
    def detect(cls) -> "CgroupHost":
        """This machine's cgroups as this process sees them now."""
        mounts, own = _mounts(), _own_cgroups()
        exe, user = systemd_manager(shutil.which("systemd-run"), os.path.isdir("/run/systemd/system"),
                                    os.geteuid(), dict(os.environ))
        v1 = {c: Path(mounts[c]) for c in V1_CONTROLLERS if c in mounts}
        return cls(v2=Path(mounts["v2"]) if "v2" in mounts else None, v2_own=own.get("", "/"), v1=v1,
                   v1_own={c: own.get(c, "/") for c in v1}, systemd_run=exe, systemd_user=user)

    def v2_controllers(self) -> set[str]:
        """The controllers the cgroup2 hierarchy offers (its root's ``cgroup.controllers``)."""
        if self.v2 is None:
            return set()
        with contextlib.suppress(OSError):
            return set(self.fs.read(self.v2 / "cgroup.controllers").split())
        return set()


class _NoCgroup(Exception):
    """Why one way of making a run's cgroup is not available here."""


def _kv(fs: CgroupFs, path: Path) -> dict[str, int]:
    """A cgroup ``key value`` file as a dict."""
    out = {}
    with contextlib.suppress(OSError):
        for line in fs.read(path).splitlines():
            parts = line.split()
            if len(parts) == 2 and parts[1].lstrip("-").isdigit():
                out[parts[0]] = int(parts[1])
    return out


_counter = itertools.count()

#: The leaf of its own cgroup a harness process moves into under cgroup v2 (``harness-<pid>-main``).
_LEAF = re.compile(r"harness-(\d+)-main")


def _sweep_stale(parent: Path, fs: CgroupFs | None = None, min_age_s: float = 60.0) -> None:
    """Remove empty cgroups left by a harness process that died (``harness-<pid>-<n>``, ``harness-<pid>-main``).

    Only those older than ``min_age_s``: a young one may belong to a harness of
    another PID namespace that is about to join it. A busy one cannot be removed.
    """
    fs = fs or CgroupFs()
    with contextlib.suppress(OSError):
        for d in parent.glob("harness-*-*"):
            pid = d.name.split("-")[1]
            with contextlib.suppress(OSError):
                if pid.isdigit() and not Path(f"/proc/{pid}").exists() and time.time() - d.stat().st_mtime > min_age_s:
                    fs.rmdir(d)


_v2_lock = threading.Lock()


def _v2_base(host: CgroupHost) -> Path:
    """The v2 cgroup whose children the runs are: the harness' own, with memory and pids enabled for children.

    The no-internal-process rule forbids enabling controllers for the children
    of a cgroup that holds processes. So the harness moves itself (this process,
    with all its threads: a process moves whole; never another process) into a
    leaf of its own cgroup, ``harness-<pid>-main``, then enables ``+memory +pids``
    in its own cgroup's ``cgroup.subtree_control``; its runs are the leaf's
    siblings, so limits set on the harness' cgroup bind them too. A harness
    already in such a leaf (moved earlier, or started by a harness that was)
    uses the leaf's parent. The root's ``cgroup.subtree_control`` is never written.

    Raises
    ------
    _NoCgroup
        Why not, in words for the refusal's reason.
    """
    fs, mount = host.fs, host.v2
    where = f"cgroup v2 at {mount}"
    own = mount / host.v2_own.lstrip("/")
    in_leaf = own != mount and _LEAF.fullmatch(own.name) is not None
    base = own.parent if in_leaf else own
    shown = "/" + str(base.relative_to(mount)).removeprefix(".")
    with _v2_lock:
        try:
            offered = set(fs.read(base / "cgroup.controllers").split())
            enabled = set(fs.read(base / "cgroup.subtree_control").split())
        except OSError as exc:
            raise _NoCgroup(f"{where}: own cgroup {shown} cannot be read ({exc.strerror})") from None
        if not set(CONTROLLERS) <= offered:
            raise _NoCgroup(f"{where}: own cgroup {shown} is not given the memory and pids controllers")
        if set(CONTROLLERS) <= enabled:
            return base
        if base == mount:
            raise _NoCgroup(f"{where}: own cgroup is the root, whose subtree_control the harness never writes")
        leaf = base / f"harness-{host.pid}-main"
        moved = False
        try:
            if not in_leaf:
                with contextlib.suppress(FileExistsError):
                    fs.mkdir(leaf)
                fs.write(leaf / "cgroup.procs", str(host.pid))
                moved = True
            fs.write(base / "cgroup.subtree_control", " ".join(f"+{c}" for c in CONTROLLERS))
        except OSError as exc:
            if moved:  # back where it was, and the leaf removed: nothing changed
                with contextlib.suppress(OSError):
                    fs.write(base / "cgroup.procs", str(host.pid))
                with contextlib.suppress(OSError):
                    fs.rmdir(leaf)
            if exc.errno == errno.EBUSY:
                others = []
                with contextlib.suppress(OSError):
                    others = fs.read(base / "cgroup.procs").split()
                raise _NoCgroup(f"{where}: own cgroup {shown} holds other processes ({', '.join(others[:5])}), "
                                "so it cannot enable controllers for its children") from None
            raise _NoCgroup(f"{where}: own cgroup {shown} not writable ({exc.strerror})") from None
        return base


def systemd_scope_argv(host: CgroupHost, unit: str, limits: Limits) -> list[str]:
    """The ``systemd-run`` command line putting a run into a transient scope of its own, with its limits.

    The scope is the run's cgroup: systemd writes its ``memory.max``,
    ``memory.swap.max`` and ``pids.max`` (``MemoryMax``, ``MemorySwapMax``,
    ``TasksMax``) and enables the controllers above it; ``Delegate=yes`` hands
    the scope to the harness' user. ``--collect`` removes it once empty, even after a failure.
    """
    return [host.systemd_run, *(["--user"] if host.systemd_user else []), "--scope", "--quiet", "--collect",
            f"--unit={unit}", "-p", "Delegate=yes", "-p", f"MemoryMax={limits.memory_bytes}",
            "-p", "MemorySwapMax=0", "-p", f"TasksMax={limits.processes}", "--"]


#: A tiny trusted shell that joins the run's cgroups (the files given before ``--``), then becomes the command.
_JOIN = 'while [ "$1" != -- ]; do echo $$ > "$1" || exit 125; shift; done; shift; exec "$@"'

#: The same inside a systemd scope: says where the scope is (into the file ``$2``), and checks that
#: its limits hold (a manager not given the controllers ignores them) before becoming the command.
_IN_SCOPE = ('cg=; while IFS= read -r l; do case $l in 0::*) cg=${l#0::};; esac; done < /proc/self/cgroup; '
             'd="$1$cg"; echo "$d" > "$2"; m=max; p=max; read m < "$d/memory.max"; read p < "$d/pids.max"; '
             'if [ "$m" = max ] || [ "$p" = max ]; then echo "harness: systemd did not limit memory and pids in '
             '$d (its manager lacks those controllers); pass --allow-weak-limits, or run as root" >&2; exit 125; '
             'fi; shift 2; exec "$@"')


class Cgroup:
    """The cgroup(s) of one run: limits, accounting, killing, removal.

    Use :meth:`create`; ``enforcement`` is ``cgroup-v2``, ``cgroup-v1``,
    :data:`WEAK` (rlimits only, when allowed) or ``refused``; ``why`` says why
    no cgroup could be made (the object then does nothing).
    """

    def __init__(self, fs: CgroupFs | None = None):
        self.fs = fs or CgroupFs()
        self.dirs: dict[str, Path] = {}
        self.enforcement = "refused"
        self.why = ""
        self.scope: list[str] | None = None   # the systemd-run prefix, when the run gets a scope
        self._scope_file: Path | None = None  # where the command writes the scope's cgroup

    @classmethod
    def create(cls, limits: Limits, host: CgroupHost | None = None, *, allow_weak: bool = False) -> "Cgroup":
        """The cgroup of a new run: v2 under the harness' own cgroup, else v1, else a systemd scope.

        Parameters
        ----------
        limits : Limits
        host : CgroupHost, optional
            Default: :meth:`CgroupHost.detect`.
        allow_weak : bool
            When no cgroup can be made, fall back on per-process rlimits
            (:data:`WEAK`) instead of refusing the run (``refused``, ``why`` saying what is missing and what to do).
        """
        host = host or CgroupHost.detect()
        cg = cls(host.fs)
        name = f"harness-{host.pid}-{next(_counter)}"
        why = []
        for make in (cg._create_v2, cg._create_v1, cg._create_scope):
            try:
                make(host, name, limits)
                return cg
            except _NoCgroup as exc:
                why.append(str(exc))
            except OSError as exc:
                why.append(f"cgroup {make.__name__.removeprefix('_create_')}: {exc}")
            cg.destroy()
            cg.dirs, cg.scope = {}, None
        missing = "; ".join(why)
        if allow_weak:
            cg.enforcement, cg.why = WEAK, missing
        else:
            cg.enforcement = "refused"
            cg.why = f"no writable cgroup with memory and pids controllers ({missing}); {CGROUP_HINT}"
        return cg

    def _create_v2(self, host: CgroupHost, name: str, limits: Limits) -> None:
        if host.v2 is None:
            raise _NoCgroup("no cgroup v2")
        if not set(CONTROLLERS) <= host.v2_controllers():
            raise _NoCgroup(f"cgroup v2 at {host.v2}: no memory and pids controllers")
        base = _v2_base(host)
        _sweep_stale(base, self.fs)
        d = base / name
        self.fs.mkdir(d)
        self.dirs["v2"] = d
        self.fs.write(d / "memory.max", str(limits.memory_bytes))
        with contextlib.suppress(OSError):
            self.fs.write(d / "memory.swap.max", "0")
        self.fs.write(d / "pids.max", str(limits.processes))
        self.enforcement = "cgroup-v2"

    def _create_v1(self, host: CgroupHost, name: str, limits: Limits) -> None:
        if not set(CONTROLLERS) <= set(host.v1):
            raise _NoCgroup("no cgroup v1 memory and pids controllers")
        for ctrl, mount in host.v1.items():
            parent = mount / host.v1_own.get(ctrl, "/").lstrip("/")  # nested: the harness' own limits still hold
            _sweep_stale(parent, self.fs)
            d = parent / name
            self.fs.mkdir(d)
            self.dirs[ctrl] = d
        self.fs.write(self.dirs["memory"] / "memory.limit_in_bytes", str(limits.memory_bytes))
        with contextlib.suppress(OSError):  # no swap accounting: nothing to cap
            self.fs.write(self.dirs["memory"] / "memory.memsw.limit_in_bytes", str(limits.memory_bytes))
        self.fs.write(self.dirs["pids"] / "pids.max", str(limits.processes))
        self.enforcement = "cgroup-v1"

    def _create_scope(self, host: CgroupHost, name: str, limits: Limits) -> None:
        if host.systemd_run is None:
            raise _NoCgroup("no systemd")
        if not set(CONTROLLERS) <= host.v2_controllers():
            raise _NoCgroup("systemd: no cgroup v2 memory and pids controllers to give a scope")
        fd, path = tempfile.mkstemp(prefix=f"{name}-", suffix=".scope-path")
        os.close(fd)
        self._scope_file = Path(path)
        self.scope = [*systemd_scope_argv(host, f"{name}.scope", limits), "/bin/sh", "-c", _IN_SCOPE,
                      "harness-scope", str(host.v2), path]
        self.enforcement = "cgroup-v2"

    def command(self, argv: list[str]) -> list[str]:
        """``argv`` run inside the run's cgroup: joined by a tiny shell, or started in a systemd scope."""
        if self.scope is not None:
            return [*self.scope, *argv]
        return ["/bin/sh", "-c", _JOIN, "harness-join", *(str(d / "cgroup.procs") for d in self.dirs.values()),
                "--", *argv]

    def locate(self) -> bool:
        """Whether the run's cgroup is known: a systemd scope is known once its command has said where it is."""
        if self._scope_file is not None and "v2" not in self.dirs:
            with contextlib.suppress(OSError):
                text = self._scope_file.read_text().strip()
                if text:
                    self.dirs["v2"] = Path(text)
        return self.scope is None or "v2" in self.dirs

    def pids(self) -> set[int]:
        """The processes now in the run's cgroup."""
        found: set[int] = set()
        for d in self.dirs.values():
            with contextlib.suppress(OSError):
                found |= {int(x) for x in self.fs.read(d / "cgroup.procs").split()}
        return found

    def cpu_s(self) -> float | None:
        """CPU seconds used by every process of the run so far."""
        if "v2" in self.dirs:
            usec = _kv(self.fs, self.dirs["v2"] / "cpu.stat").get("usage_usec")
            return None if usec is None else usec / 1e6
        if "cpuacct" in self.dirs:
            with contextlib.suppress(OSError, ValueError):
                return int(self.fs.read(self.dirs["cpuacct"] / "cpuacct.usage")) / 1e9
        return None

    def peak_mem_bytes(self) -> int | None:
        """Peak memory of the run as a whole (resident memory, page cache and tmpfs)."""
        name = {"v2": "memory.peak", "memory": "memory.max_usage_in_bytes"}
        for ctrl, fname in name.items():
            if ctrl in self.dirs:
                with contextlib.suppress(OSError, ValueError):
                    return int(self.fs.read(self.dirs[ctrl] / fname))
        return None

    def oom_kills(self) -> int:
        """How many processes the kernel killed for exceeding the memory limit."""
        if "v2" in self.dirs:
            return _kv(self.fs, self.dirs["v2"] / "memory.events").get("oom_kill", 0)
        if "memory" in self.dirs:
            return _kv(self.fs, self.dirs["memory"] / "memory.oom_control").get("oom_kill", 0)
        return 0

    def fork_refusals(self) -> int:
        """How many forks the process limit refused."""
        d = self.dirs.get("v2") or self.dirs.get("pids")
        return 0 if d is None else _kv(self.fs, d / "pids.events").get("max", 0)

    def kill_all(self, timeout_s: float = 5.0) -> int:
        """SIGKILL every process of the run, frozen first so none forks meanwhile; the number left."""
        if not self.dirs:
            return 0
        deadline = time.monotonic() + timeout_s
        v2 = self.dirs.get("v2")
        if v2 is not None:
            with contextlib.suppress(OSError):  # absent before Linux 5.14, or not handed over with a scope
                self.fs.write(v2 / "cgroup.kill", "1")
        freezer = self.dirs.get("freezer")
        while True:
            pids = self.pids()
            if not pids or time.monotonic() > deadline:
                return len(pids)
            if freezer is not None:
                with contextlib.suppress(OSError):
                    self.fs.write(freezer / "freezer.state", "FROZEN")
            for pid in pids:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
            if freezer is not None:
                with contextlib.suppress(OSError):
                    self.fs.write(freezer / "freezer.state", "THAWED")
            time.sleep(0.005)

    def destroy(self, timeout_s: float = 5.0) -> None:
        """Remove the run's cgroups (systemd removes a scope itself); killed processes may keep one busy a moment."""
        if self._scope_file is not None:
            with contextlib.suppress(OSError):
                self._scope_file.unlink()
            return
        deadline = time.monotonic() + timeout_s
        for d in self.dirs.values():
            while True:
                try:
                    self.fs.rmdir(d)
                    break
                except FileNotFoundError:
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        break
                    time.sleep(0.01)


def probe_enforcement(limits: "Limits", host: CgroupHost | None = None) -> tuple[str, str]:
    """The enforcement a run would get here, and where its cgroup would be (or why none could be made).

    A run's cgroup is made and removed; under cgroup v2 this moves the calling
    process into its leaf, as a run would. A systemd scope is not started.
    """
    cg = Cgroup.create(limits, host)
    try:
        if cg.scope is not None:
            return cg.enforcement, f"a systemd scope per run ({' '.join(cg.scope[:2])} --scope)"
        d = cg.dirs.get("v2") or cg.dirs.get("memory")
        return cg.enforcement, cg.why if d is None else f"each run in a cgroup of its own under {d.parent}"
    finally:
        cg.destroy()
