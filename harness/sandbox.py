"""Running one untrusted command: bubblewrap isolation, cgroup limits, killing the tree, measuring.

Nothing here knows about contests or solvers: :func:`execute` runs an argv
inside a :class:`View` (what the command may see) under :class:`Limits`, and
returns an :class:`Outcome`. ``docs/sandbox.md`` explains the design; in short:

- **isolation**: ``bwrap`` with new user (uid 65534, no capabilities, no
  nested user namespaces), PID, IPC, UTS, cgroup and network namespaces (only
  the sandbox's own loopback), a read-only ``/usr`` and Python installation, a
  synthetic ``/etc`` of four files (and the host's ``/etc/alternatives`` links), a private size-capped ``/tmp`` and
  ``/dev/shm``, the bound read-only inputs and one writable output folder;
- **limits for the whole tree**: a cgroup per run (v2: a sibling of the leaf
  the harness moves itself into, under its own cgroup; else v1's memory, pids,
  cpuacct and freezer controllers, under the harness' own cgroups; else a
  delegated systemd scope), polled by the parent for CPU time, OOM kills and
  fork refusals; rlimits (file size, per-process CPU) as a backstop; wall
  time, log size and output size checked by the parent. At any limit every
  process of the run is killed. Without a cgroup a run is refused, unless
  rlimits alone are allowed (:data:`WEAK`).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from harness.cgroups import WEAK, Cgroup, CgroupHost
from harness.config import Key, check
from harness.errors import HarnessError
from harness.status import RunStatus

MB = 1 << 20

#: How to get bubblewrap, said wherever it is missing.
INSTALL_HINT = ("install bubblewrap (Debian/Ubuntu: `apt-get install bubblewrap`; Fedora: `dnf install bubblewrap`) "
                "and make sure user namespaces are enabled (`sysctl user.max_user_namespaces` > 0), "
                "or pass --no-sandbox to run the code unconfined (unsafe: only for code you trust)")

#: The sandbox's user: ``nobody``, mapped to the harness' own uid outside.
SANDBOX_UID = 65534

_POLL_S = 0.02


#: ``[limits]`` key of ``contest.toml`` -> (field of :class:`Limits`, scale from the key's unit to the field's).
_LIMIT_FIELDS = {"wall_s": ("wall_s", 1), "cpu_s": ("cpu_s", 1), "memory_mb": ("memory_bytes", MB),
                 "processes": ("processes", 1), "output_mb": ("output_bytes", MB), "log_mb": ("log_bytes", MB),
                 "tmp_mb": ("tmp_bytes", MB), "threads": ("threads", 1)}


@dataclass(frozen=True)
class Limits:
    """Resource limits of one run; the ``[limits]`` table of ``contest.toml`` overrides the defaults.

    Sizes are bytes here and MB (``2**20`` bytes, fractions allowed) in ``contest.toml``:
    ``wall_s``, ``cpu_s``, ``memory_mb``, ``processes``, ``output_mb``, ``log_mb``, ``tmp_mb``, ``threads``.
    """

    wall_s: float = 900.0
    cpu_s: float = 1800.0
    memory_bytes: int = 4096 * MB
    processes: int = 256
    output_bytes: int = 64 * MB
    log_bytes: int = 4 * MB
    tmp_bytes: int = 1024 * MB
    threads: int = 2

    @classmethod
    def from_table(cls, table: dict | None, path: str | os.PathLike | None = None) -> "Limits":
        """Limits from a ``[limits]`` table (:data:`LIMIT_KEYS`); missing keys keep their default.

        Raises
        ------
        harness.config.ConfigError
            An unknown key, or a value that is not a positive number (an integer for counts).
        """
        values = check(table or {}, LIMIT_KEYS, None if path is None else os.fspath(path),
                       hint="see docs/contest-format.md", within=("limits",))
        out = {}
        for key, value in values.items():
            name, scale = _LIMIT_FIELDS[key]
            out[name] = float(value * scale) if isinstance(getattr(cls, name), float) else max(1, int(value * scale))
        return cls(**out)

    def as_dict(self) -> dict:
        """The limits as a JSON-ready dict (bytes, seconds, counts)."""
        return asdict(self)


def _limit_key(key: str, kind: str, unit: str, doc: str) -> Key:
    name, scale = _LIMIT_FIELDS[key]
    default = getattr(Limits, name) / scale
    return Key(key, kind, doc, unit=unit, default=int(default) if kind == "integer" else default,
               lo=0 if kind == "number" else 1, lo_open=kind == "number")


#: The ``[limits]`` table of ``contest.toml``: each run's limits (MiB are ``2**20`` bytes; fractions allowed).
LIMIT_KEYS = (
    _limit_key("wall_s", "number", "s", "wall-clock time of a run"),
    _limit_key("cpu_s", "number", "s", "CPU time of the whole process tree"),
    _limit_key("memory_mb", "number", "MiB", "memory of the whole tree: resident, page cache, tmpfs"),
    _limit_key("processes", "integer", "", "processes and threads of the whole tree"),
    _limit_key("output_mb", "number", "MiB", "the output folder's total size (and any one file)"),
    _limit_key("log_mb", "number", "MiB", "stdout and stderr, each"),
    _limit_key("tmp_mb", "number", "MiB", "/tmp and /dev/shm, each"),
    _limit_key("threads", "integer", "", "HARNESS_THREADS, OMP_NUM_THREADS and friends (a hint, not a limit)"),
)


@dataclass(frozen=True)
class View:
    """What a sandboxed command sees of the host.

    Attributes
    ----------
    ro : tuple of (host path, sandbox path)
        Read-only binds (files or folders), besides the system ones of :func:`system_binds`.
    rw : tuple of (host path, sandbox path)
        Writable binds: the output folder.
    cwd : str
        Working directory inside.
    env : dict
        The whole environment inside (the host's is not passed).
    """

    ro: tuple[tuple[str, str], ...] = ()
    rw: tuple[tuple[str, str], ...] = ()
    cwd: str = "/"
    env: dict = field(default_factory=dict)


@dataclass
class Outcome:
    """What :func:`execute` observed.

    ``verdict`` is None when the command ended by itself (see ``exit_code``), else the
    :class:`~harness.status.RunStatus` that stopped it: ``timeout``, ``out_of_memory``,
    ``process_limit``, ``output_limit``, or ``sandbox_unavailable`` (the sandbox could not
    start the command, or no cgroup could limit it).
    ``exit_code`` is the exit status, ``128 + N`` for a death by signal N, None if unknown.
    ``enforcement`` is that of :class:`Cgroup` (``none`` when the run was refused);
    ``enforcement_note`` says why no cgroup could be used, under :data:`WEAK` enforcement.
    """

    verdict: RunStatus | None
    exit_code: int | None
    reason: str
    wall_s: float
    cpu_s: float | None
    peak_mem_bytes: int | None
    enforcement: str
    isolation: str
    stdout_bytes: int = 0
    stderr_bytes: int = 0
    leftover_processes: int = 0
    enforcement_note: str = ""


# --------------------------------------------------------------------------------------------- bubblewrap


def bwrap_path() -> str | None:
    """The ``bwrap`` executable, or None."""
    return shutil.which("bwrap")


#: The oldest bubblewrap with every option the sandbox uses (``--disable-userns``, ``--json-status-fd``, ``--size``).
BWRAP_MIN_VERSION = (0, 8)


def bwrap_version(exe: str) -> tuple[int, ...] | None:
    """The version of the bubblewrap ``exe`` (from ``bwrap --version``), or None if it does not say."""
    try:
        p = subprocess.run([exe, "--version"], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    m = re.search(r"(\d+)\.(\d+)(?:\.(\d+))?", p.stdout)
    return tuple(int(x) for x in m.groups() if x is not None) if m else None


_probe_lock = threading.Lock()
_probe: tuple[bool, str] | None = None


def bwrap_status() -> tuple[bool, str]:
    """Whether bubblewrap can run here (installed, at least :data:`BWRAP_MIN_VERSION`, user namespaces allowed),
    and why not (probed once per process)."""
    global _probe
    with _probe_lock:
        if _probe is None:
            exe = bwrap_path()
            version = None if exe is None else bwrap_version(exe)
            if exe is None:
                _probe = (False, "bubblewrap (bwrap) is not installed")
            elif version is None or version < BWRAP_MIN_VERSION:
                said = "of unknown version" if version is None else ".".join(map(str, version))
                _probe = (False, f"bubblewrap {said} ({exe}) is too old: the sandbox needs "
                                 f"{'.'.join(map(str, BWRAP_MIN_VERSION))} or later "
                                 "(--disable-userns, --json-status-fd, --size)")
            else:
                argv = [exe, *_bwrap_namespace_args(), "--ro-bind", "/usr", "/usr", *_merged_usr_links(),
                        "--proc", "/proc", "--dev", "/dev", "--", "/usr/bin/true"]
                try:
                    p = subprocess.run(argv, stdin=subprocess.DEVNULL, capture_output=True, timeout=20)
                    ok, err = p.returncode == 0, p.stderr.decode(errors="replace").strip()
                except (OSError, subprocess.TimeoutExpired) as exc:
                    ok, err = False, str(exc)
                _probe = (True, "") if ok else (False, f"bubblewrap cannot create its sandbox here ({err})")
        return _probe


def require_bwrap() -> None:
    """Raise a :class:`HarnessError` saying how to install bubblewrap if it cannot run."""
    ok, why = bwrap_status()
    if not ok:
        raise HarnessError(f"code submissions must run sandboxed and {why}", hint=INSTALL_HINT)


def _bwrap_namespace_args() -> list[str]:
    return ["--unshare-all", "--unshare-user", "--disable-userns", "--uid", str(SANDBOX_UID),
            "--gid", str(SANDBOX_UID), "--hostname", "sandbox", "--cap-drop", "ALL",
            "--die-with-parent", "--new-session", "--clearenv"]


def _merged_usr_links() -> list[str]:
    """``/bin``, ``/lib``... as on the host: symlinks into ``/usr`` (merged /usr) or read-only binds."""
    args = []
    for name in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        host = Path("/") / name
        if host.is_symlink():
            args += ["--symlink", os.readlink(host), f"/{name}"]
        elif host.is_dir():
            args += ["--ro-bind", str(host), f"/{name}"]
    return args


def python_dirs() -> list[str]:
    """The host folders of the running Python (venv and base installation), outside ``/usr``.

    Bound read-only at the same path, so the interpreter, the standard library
    and the installed packages work inside. Nothing else of their parents is seen.
    """
    found: list[str] = []
    for p in (sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
              os.path.dirname(os.path.dirname(os.path.realpath(sys.executable)))):
        p = os.path.realpath(p)
        if p == "/usr" or p.startswith("/usr/") or p == "/":
            continue
        if not any(p == q or p.startswith(q + "/") for q in found):
            found = [q for q in found if not q.startswith(p + "/")] + [p]
    for p in (sys.prefix, sys.base_prefix):  # a venv reached through a symlink keeps its own path too
        if p != os.path.realpath(p) and p not in found:
            found.append(p)
    return found


_ETC_FILES = {
    "passwd": f"nobody:x:{SANDBOX_UID}:{SANDBOX_UID}:nobody:/tmp:/usr/sbin/nologin\n",
    "group": f"nogroup:x:{SANDBOX_UID}:\n",
    "hosts": "127.0.0.1 localhost sandbox\n::1 localhost\n",
    "nsswitch.conf": "passwd: files\ngroup: files\nhosts: files\n",
}


_etc_lock = threading.Lock()
_etc: Path | None = None


def _etc_dir() -> Path:
    """A host folder holding the synthetic ``/etc`` files, written once per process, removed at exit.

    Folders left by harness processes that were killed (``harness-sandbox-etc-<pid>-*``) are removed.
    """
    global _etc
    with _etc_lock:
        if _etc is None or not _etc.is_dir():
            for old in Path(tempfile.gettempdir()).glob("harness-sandbox-etc-*-*"):
                pid = old.name.split("-")[3]
                with contextlib.suppress(OSError):
                    if pid.isdigit() and not Path(f"/proc/{pid}").exists() and old.stat().st_uid == os.getuid():
                        shutil.rmtree(old)
            _etc = Path(tempfile.mkdtemp(prefix=f"harness-sandbox-etc-{os.getpid()}-"))
            for name, text in _ETC_FILES.items():
                (_etc / name).write_text(text)
            atexit.register(shutil.rmtree, _etc, True)
        return _etc


def system_binds(tmp_bytes: int) -> list[str]:
    """bwrap arguments for the system part of the view (``/proc``, ``/dev``, ``/tmp``, ``/usr``, Python, ``/etc``).

    The private ``/tmp`` and ``/dev/shm`` (``tmp_bytes`` each) come first, so
    that a Python installation under the host's ``/tmp`` is bound over them.
    ``/etc`` holds four synthetic files (a ``nobody`` user and group, ``localhost``,
    files-only name service); ``/etc/ld.so.cache``, ``/etc/localtime``,
    ``/etc/fonts`` (fontconfig, for figures) and ``/etc/alternatives`` (Debian's
    symbolic links behind ``/usr/bin/awk``, ``editor``..., which would dangle
    without it; it holds links and a README only) are the only host files of
    ``/etc`` shown, read-only.
    """
    args = ["--proc", "/proc", "--dev", "/dev"]
    args += ["--size", str(tmp_bytes), "--tmpfs", "/tmp", "--size", str(tmp_bytes), "--tmpfs", "/dev/shm"]
    args += ["--ro-bind", "/usr", "/usr", *_merged_usr_links()]
    for d in python_dirs():
        args += ["--ro-bind", d, d]
    etc = _etc_dir()
    for name in _ETC_FILES:
        args += ["--ro-bind", str(etc / name), f"/etc/{name}"]
    for name in ("ld.so.cache", "localtime", "fonts", "alternatives"):
        args += ["--ro-bind-try", f"/etc/{name}", f"/etc/{name}"]
    return args


def bwrap_argv(argv: list[str], view: View, limits: Limits) -> list[str]:
    """The full bwrap command line running ``argv`` inside ``view``."""
    exe = bwrap_path()
    if exe is None:
        raise HarnessError("bubblewrap (bwrap) is not installed", hint=INSTALL_HINT)
    args = [exe, *_bwrap_namespace_args(), *system_binds(limits.tmp_bytes)]
    for src, dst in view.ro:
        args += ["--ro-bind", src, dst]
    for src, dst in view.rw:
        args += ["--bind", src, dst]
    args += ["--remount-ro", "/", "--remount-ro", "/dev"]  # the mount-point skeleton itself is not writable
    for k, v in view.env.items():
        args += ["--setenv", k, v]
    return args + ["--chdir", view.cwd, "--", *argv]


# ------------------------------------------------------------------------------------------------ execution


class _Drain(threading.Thread):
    """Copies a pipe into a log file up to ``cap`` bytes; past it, sets ``over`` and closes the pipe."""

    def __init__(self, fd: int, path: Path, cap: int):
        super().__init__(daemon=True)
        self.fd, self.path, self.cap = fd, path, cap
        self.total = 0
        self.over = threading.Event()

    def run(self) -> None:
        with open(self.path, "wb") as log:
            while True:
                try:
                    chunk = os.read(self.fd, 1 << 16)
                except OSError:
                    break
                if not chunk:
                    break
                log.write(chunk[:max(0, self.cap - self.total)])
                self.total += len(chunk)
                if self.total > self.cap:
                    self.over.set()  # stop reading: the writer blocks, then gets EPIPE, and the run is killed
                    break
        os.close(self.fd)


def tree_size(root: Path, max_entries: int = 10000) -> tuple[int, int]:
    """(apparent bytes, entries) of a folder tree, symlinks not followed; stops counting past ``max_entries``."""
    total, count, stack = 0, 0, [root]
    while stack and count <= max_entries:
        with contextlib.suppress(OSError), os.scandir(stack.pop()) as it:
            for e in it:
                count += 1
                with contextlib.suppress(OSError):
                    st = e.stat(follow_symlinks=False)
                    total += max(st.st_size, st.st_blocks * 512)
                    if e.is_dir(follow_symlinks=False):
                        stack.append(Path(e.path))
    return total, count


#: Most entries (files and folders) an output folder may hold.
MAX_OUTPUT_ENTRIES = 10000


def _output_verdict(watch_dir: Path, limits: Limits) -> tuple[RunStatus | None, str]:
    """``(OUTPUT_LIMIT, reason)`` if the output folder reached its size or entry limit, else ``(None, "")``.

    Reaching the limit counts: the file-size rlimit stops a file exactly there.
    """
    size, entries = tree_size(watch_dir, MAX_OUTPUT_ENTRIES)
    if size >= limits.output_bytes or entries > MAX_OUTPUT_ENTRIES:
        return RunStatus.OUTPUT_LIMIT, f"the output folder reached {limits.output_bytes} bytes or {MAX_OUTPUT_ENTRIES} entries"
    return None, ""


def _rlimit_args(limits: Limits, enforcement: str) -> list[str]:
    """``prlimit`` options: per-file size and per-process CPU always, memory and processes without cgroups."""
    args = [f"--fsize={limits.output_bytes}", f"--cpu={int(limits.cpu_s) + 1}", "--core=0"]
    if enforcement == WEAK:
        args.append(f"--as={limits.memory_bytes}")
        if os.geteuid() != 0:
            args.append(f"--nproc={limits.processes}")
    return args


def _limit_verdict(cg: Cgroup, drains: list[_Drain], limits: Limits, watch_dir: Path | None
                   ) -> tuple[RunStatus | None, str]:
    """The limit the run has reached (verdict, reason), or ``(None, "")``; the output folder is checked if given."""
    cg.locate()
    cpu = cg.cpu_s()
    if cpu is not None and cpu > limits.cpu_s:
        return RunStatus.TIMEOUT, f"CPU time limit of {limits.cpu_s:g} s reached"
    if cg.oom_kills():
        return RunStatus.OUT_OF_MEMORY, f"memory limit of {limits.memory_bytes} bytes reached"
    if cg.fork_refusals():
        return RunStatus.PROCESS_LIMIT, f"process limit of {limits.processes} reached"
    if any(d.over.is_set() for d in drains):
        return RunStatus.OUTPUT_LIMIT, f"stdout or stderr exceeded the log limit of {limits.log_bytes} bytes"
    return _output_verdict(watch_dir, limits) if watch_dir is not None else (None, "")


def _death_verdict(code: int | None, limits: Limits) -> tuple[RunStatus, str] | None:
    """A verdict from how the command died by itself (SIGXCPU, SIGXFSZ), or None."""
    if code == 128 + signal.SIGXCPU:
        return RunStatus.TIMEOUT, f"CPU time limit of {limits.cpu_s:g} s reached"
    if code == 128 + signal.SIGXFSZ:
        return RunStatus.OUTPUT_LIMIT, f"a file exceeded the output limit of {limits.output_bytes} bytes"
    return None


def poll_interval_s(polls: int) -> float:
    """The wait before poll number ``polls`` of a run: 1 ms growing by half each time, up to ``_POLL_S``.

    Quick at first, so a short run is seen to end soon after it exits; the
    growth is capped before it is computed, so a run of any length polls every ``_POLL_S``.
    """
    return min(_POLL_S, 0.001 * 1.5 ** min(polls, 16))


def execute(argv: list[str], view: View, limits: Limits, *, stdout_path: Path,
            stderr_path: Path, watch_dir: Path | None = None, sandbox: bool = True,
            cancel: threading.Event | None = None, allow_weak: bool = False,
            cgroups: CgroupHost | None = None) -> Outcome:
    """Run ``argv`` under ``limits``, sandboxed in ``view`` unless ``sandbox`` is False.

    Parameters
    ----------
    argv : list of str
        The command, with paths as seen inside (host paths when ``sandbox`` is False).
    view : View
        Binds, working directory and environment.
    limits : Limits
    stdout_path, stderr_path : Path
        Log files, capped at ``limits.log_bytes`` each.
    watch_dir : Path, optional
        The host folder whose total size is held to ``limits.output_bytes``.
    sandbox : bool
        False runs the command directly on the host (still with cgroup limits): unsafe.
    cancel : threading.Event, optional
        When set, the run is killed and :class:`KeyboardInterrupt` raised.
    allow_weak : bool
        Without a cgroup, run with per-process rlimits only (:data:`WEAK`); else
        the run is refused (verdict ``sandbox_unavailable``, the reason saying what is missing and what to do).
    cgroups : CgroupHost, optional
        Where the run's cgroup is made (default: :meth:`CgroupHost.detect`).

    Returns
    -------
    Outcome
        Every process of the run has ended when this returns (``leftover_processes`` says otherwise).
    """
    cg = Cgroup.create(limits, cgroups, allow_weak=allow_weak)
    if cg.enforcement == "refused":
        return Outcome(RunStatus.SANDBOX_UNAVAILABLE, None, cg.why, 0.0, None, None, "none", "bwrap" if sandbox else "none")
    try:
        return _execute(argv, view, limits, cg, stdout_path, stderr_path, watch_dir, sandbox, cancel)
    finally:
        cg.kill_all()
        cg.destroy()


def _execute(argv, view, limits, cg, stdout_path, stderr_path, watch_dir, sandbox, cancel):
    isolation = "bwrap" if sandbox else "none"
    status_r = status_w = None
    if sandbox:
        status_r, status_w = os.pipe()
        inner = bwrap_argv(argv, view, limits)
        inner[1:1] = ["--json-status-fd", str(status_w)]
        cwd, env = "/", {"PATH": "/usr/bin:/bin"}
    else:
        inner, cwd, env = list(argv), view.cwd, dict(view.env)
    # A tiny trusted shell joins the cgroup, then becomes prlimit, then bwrap: no preexec_fn in threads.
    prlimit = shutil.which("prlimit", path="/usr/bin:/bin:/usr/sbin:/sbin")  # util-linux: Essential on Debian
    rlimits = [prlimit, *_rlimit_args(limits, cg.enforcement), "--"] if prlimit else []
    cmd = cg.command([*rlimits, *inner])
    out_r, out_w = os.pipe()
    err_r, err_w = os.pipe()
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out_w, stderr=err_w, cwd=cwd, env=env,
                                start_new_session=True, pass_fds=() if status_w is None else (status_w,))
    except OSError as exc:
        for fd in (out_r, out_w, err_r, err_w, status_r, status_w):
            if fd is not None:
                os.close(fd)
        return Outcome(RunStatus.SANDBOX_UNAVAILABLE, None, f"cannot start the command: {exc}", 0.0, None, None,
                       cg.enforcement, isolation)
    for fd in (out_w, err_w, status_w):
        if fd is not None:
            os.close(fd)
    drains = [_Drain(out_r, stdout_path, limits.log_bytes), _Drain(err_r, stderr_path, limits.log_bytes)]
    for d in drains:
        d.start()
    verdict, reason = None, ""
    cancelled = False
    rusage = None
    code = None
    next_size_check = 0.0
    polls = 0
    try:
        while True:
            pid, wstatus, rusage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                code = os.waitstatus_to_exitcode(wstatus)
                code = 128 - code if code < 0 else code
                proc.returncode = code
                break
            now = time.monotonic()
            if cancel is not None and cancel.is_set():
                cancelled = True
                break
            if now - t0 > limits.wall_s:
                verdict, reason = RunStatus.TIMEOUT, f"wall time limit of {limits.wall_s:g} s reached"
            else:
                check_output = now >= next_size_check
                next_size_check = now + 0.1 if check_output else next_size_check
                verdict, reason = _limit_verdict(cg, drains, limits, watch_dir if check_output else None)
            if verdict:
                break
            time.sleep(poll_interval_s(polls))
            polls += 1
    finally:
        # The whole tree dies: the cgroup, the session, and bwrap's PID namespace with its pid 1.
        cg.kill_all()
        with contextlib.suppress(OSError):
            os.killpg(proc.pid, signal.SIGKILL)
        if code is None:
            _, wstatus, rusage = os.wait4(proc.pid, 0)
            code = os.waitstatus_to_exitcode(wstatus)
            code = 128 - code if code < 0 else code
            proc.returncode = code
        wall = time.monotonic() - t0
        leftover = cg.kill_all()
        for d in drains:
            d.join(timeout=5)
    if cancelled:
        if status_r is not None:
            os.close(status_r)
        raise KeyboardInterrupt
    started = True  # bwrap reports the command's exit code only if it could start it
    if status_r is not None:
        with os.fdopen(status_r, "rb") as f:
            status_text = f.read().decode(errors="replace")
        started = '"exit-code"' in status_text
        for line in status_text.splitlines():
            with contextlib.suppress(ValueError):
                msg = json.loads(line)
                if "exit-code" in msg and code is not None:
                    code = int(msg["exit-code"])
    cg.locate()
    cpu = cg.cpu_s()
    if cpu is None and rusage is not None:
        cpu = rusage.ru_utime + rusage.ru_stime
    peak = cg.peak_mem_bytes()
    if peak is None and rusage is not None:
        peak = rusage.ru_maxrss * 1024
    if verdict is None:
        if not started or (status_r is None and code == 125) or not cg.locate():  # 125: the joining shell failed
            tail = stderr_path.read_text(errors="replace")[-500:].strip() if stderr_path.exists() else ""
            verdict, reason = RunStatus.SANDBOX_UNAVAILABLE, f"the sandbox could not start the command: {tail or f'exit {code}'}"
        else:
            verdict, reason = _limit_verdict(cg, drains, limits, watch_dir)
            if verdict is None:
                verdict, reason = _death_verdict(code, limits) or (None, "")
    return Outcome(verdict, code, reason, round(wall, 4), None if cpu is None else round(cpu, 4), peak,
                   cg.enforcement, isolation, drains[0].total, drains[1].total, leftover, cg.why)
