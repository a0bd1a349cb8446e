"""Running submissions and baseline solvers on a contest: entries, caching, run records, parallel runs.

Every code entry (a team folder with ``solver.py`` or ``solver.toml``, or a
module of ``solvers/``) is run per challenge through :func:`harness.sandbox.execute`.
Per run, ``RUNS_DIR/<kind>s/<name>/<challenge>/`` receives the result files,
``stdout.log``, ``stderr.log`` and ``run.json`` (a :class:`RunRecord`). The
folder appears whole or not at all: the run happens in a hidden staging
sibling that is renamed into place at the end. A run sees, read-only, its
challenge's mute video and those of the contest's other challenges, named in
``contest.json`` (:class:`harness.solver_api.ContestVideos`). A run is skipped
when the folder's ``run.json`` carries the same cache key (solver files, the
videos it sees, harness version, wrapper, limits, isolation). ``docs/sandbox.md``
documents the record.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path

from tabulate import tabulate

import harness
from harness import atomic, challenges, safe_files, sandbox, solver_api
from harness.cgroups import WEAK, CgroupHost
from harness.contest import Contest, load_contest
from harness.errors import HarnessError
from harness.sandbox import Limits, View
from harness.solver_api import CONTEST_JSON, ContestVideos
from harness.status import RunStatus
from harness.submissions import SOLVER_FILE, clip, config_problem, folder_problem, is_team_folder, read_solver_toml


_SKIP = {"__pycache__", ".git"}


@dataclass(frozen=True)
class Entry:
    """Something to run: a team's code submission or a baseline module of ``solvers/``.

    Attributes
    ----------
    name : str
        The team folder's name, or the baseline module's name.
    kind : {"submission", "baseline"}
    root : Path
        The team folder, or the ``solvers`` package folder.
    module : str or None
        Module form: ``solver.py`` (submission) or ``solvers.<name>`` (baseline).
    command : tuple of str or None
        Command form (``solver.toml``), run from the team folder.
    challenges : tuple of str
        The challenges it solves.
    title, method, paper_section : str
        Metadata (``NAME``, ``METHOD``, ``PAPER_SECTION`` of a module; ``name``, ``method`` of ``solver.toml``).
    """

    name: str
    kind: str
    root: Path
    module: str | None
    command: tuple[str, ...] | None
    challenges: tuple[str, ...]
    title: str = ""
    method: str = ""
    paper_section: str = ""

    @property
    def files(self) -> list[Path]:
        """The files (and symbolic links, never followed) whose content the cache key covers.

        A submission: every file of its folder but hidden ones. A baseline: its
        module, plus the shared code of ``solvers/`` (``_*.py`` and subpackages).
        """
        found = []
        for top, dirs, names in os.walk(self.root):
            dirs[:] = sorted(d for d in dirs if d not in _SKIP and not d.startswith("."))
            found += [Path(top, n) for n in names + [d for d in dirs if os.path.islink(os.path.join(top, d))]
                      if not n.startswith(".")]
        if self.kind == "submission":
            return sorted(found)
        own = self.root / (self.module.split(".", 1)[1] + ".py")
        shared = (p for p in found if p.suffix == ".py" and (p.name.startswith("_") or p.parent != self.root))
        return sorted({own, *shared})


@dataclass
class RunRecord:
    """One run of one entry on one challenge; written as ``run.json`` (fields in ``docs/sandbox.md``)."""

    team: str
    kind: str
    challenge: str
    status: RunStatus
    reason: str
    exit_code: int | None
    wall_s: float | None
    cpu_s: float | None
    peak_mem_bytes: int | None
    enforcement: str
    isolation: str
    out_dir: str
    enforcement_note: str = ""
    cached: bool = False
    results: list[str] = field(default_factory=list)
    solver: str = ""
    method: str = ""
    paper_section: str = ""
    stdout_bytes: int = 0
    stderr_bytes: int = 0
    leftover_processes: int = 0
    limits: dict = field(default_factory=dict)
    cache_key: str = ""
    harness_version: str = harness.__version__
    started_utc: str = ""

    @classmethod
    def from_dict(cls, data: dict) -> "RunRecord":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def to_dict(self) -> dict:
        return asdict(self)


# ------------------------------------------------------------------------------------------------- entries


def solvers_dir() -> Path:
    """The folder of the ``solvers`` package (the baselines)."""
    spec = importlib.util.find_spec("solvers")
    if spec is None or not spec.submodule_search_locations:
        raise HarnessError("the solvers package is not importable", hint="run from the repository or install it")
    return Path(list(spec.submodule_search_locations)[0]).resolve()


def solver_library_dir() -> Path:
    """The folder of :mod:`solvers.lib`, the solver library every run may import (read-only)."""
    return solvers_dir() / "lib"


def baseline_names() -> list[str]:
    """The baseline modules of ``solvers/`` (files not starting with ``_``)."""
    return sorted(p.stem for p in solvers_dir().glob("*.py") if not p.name.startswith("_"))


def baseline_entries() -> list[Entry]:
    """Every baseline of ``solvers/``, as entries."""
    return [baseline_entry(n) for n in baseline_names()]


def baseline_entry(name: str) -> Entry:
    """The entry of baseline ``name`` (a module of ``solvers/``)."""
    path = solvers_dir() / f"{name}.py"
    if name.startswith("_") or not path.is_file():
        raise HarnessError(f"no baseline solver {name!r}", path=solvers_dir(),
                           hint=f"known: {', '.join(baseline_names()) or 'none'}")
    info = solver_api.inspect_module(path)
    return Entry(name, "baseline", solvers_dir(), f"solvers.{name}", None, info.challenges, info.name, info.method,
                 info.paper_section)


def is_code(folder: Path) -> bool:
    """Whether a team folder holds code to run (``solver.py`` or ``solver.toml``)."""
    return (folder / "solver.py").is_file() or (folder / "solver.toml").is_file()


def submission_entry(folder: str | os.PathLike) -> Entry | None:
    """The entry of a team folder, or None if it holds no code (results only: scored as they are).

    Raises
    ------
    harness.submissions.Rejected
        Its ``solver.toml`` is broken (:func:`harness.submissions.read_solver_toml`).
    """
    folder = Path(folder).resolve()
    toml_path = folder / SOLVER_FILE
    if toml_path.is_file():
        meta = read_solver_toml(toml_path)
        return Entry(folder.name, "submission", folder, None, tuple(meta["command"]),
                     tuple(meta.get("challenges", challenges.names())), meta.get("name", folder.name),
                     meta.get("method", ""), "")
    if (folder / "solver.py").is_file():
        info = solver_api.inspect_module(folder / "solver.py")
        return Entry(folder.name, "submission", folder, "solver.py", None, info.challenges, info.name, info.method,
                     info.paper_section)
    return None


def resolve_entries(targets: list[str]) -> tuple[list[Entry], list[Path]]:
    """Entries named on a command line, and the result-only folders among them (nothing to run).

    A target is a team folder; a folder of team folders (e.g. ``submissions/``;
    names starting with ``_`` or ``.`` are skipped); the ``solvers/`` folder (every
    baseline); a module file of it; or a baseline's name. A team folder that is a
    link, or holds one (:func:`harness.submissions.folder_problem`), or whose
    ``team.toml`` or ``solver.toml`` is broken (:func:`harness.submissions.config_problem`),
    is never run: it is among the result-only folders, which the scorer rejects with
    the reason, and every other team is run.
    """
    entries: list[Entry] = []
    results_only: list[Path] = []
    for target in targets:
        path = Path(target)
        if path.is_dir() and path.resolve() == solvers_dir():
            entries += baseline_entries()
        elif path.is_file() and path.suffix == ".py" and path.resolve().parent == solvers_dir():
            entries.append(baseline_entry(path.stem))
        elif path.is_dir():
            teams = [path] if is_code(path) or is_team_folder(path) else sorted(
                p for p in path.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))
            for team in teams:
                unsafe = team.is_symlink() or folder_problem(team) or config_problem(team)
                entry = None if unsafe else submission_entry(team)
                if entry is None:
                    results_only.append(team)
                else:
                    entries.append(entry)
        elif "/" not in target and not target.endswith(".py"):
            entries.append(baseline_entry(target))
        else:
            raise HarnessError("no such submission folder or baseline solver", path=target)
    return entries, results_only


# ------------------------------------------------------------------------------------------------- hashing


_hash_cache: dict[tuple, str] = {}
_hash_lock = threading.Lock()


def file_hash(path: Path) -> str:
    """SHA-256 of a file, memoised on (path, size, mtime)."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    with _hash_lock:
        if key in _hash_cache:
            return _hash_cache[key]
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    with _hash_lock:
        _hash_cache[key] = h.hexdigest()
    return h.hexdigest()


def harness_source_hash() -> str:
    """SHA-256 over every source file of the ``harness`` package and of ``solvers/lib`` (path and content).

    Solvers import both (``harness.io``, ``harness.solver_api``, the solver
    library...), so a change to any of their modules may change their results
    even when the version string does not move: the cache key covers the code itself.
    """
    h = hashlib.sha256()
    for root in (Path(harness.__file__).resolve().parent, solver_library_dir()):
        for path in sorted(root.rglob("*.py")):
            if _SKIP.isdisjoint(path.relative_to(root).parts):
                h.update(f"{root.name}/{path.relative_to(root).as_posix()}\0{file_hash(path)}\0".encode())
    return h.hexdigest()


def contest_videos(contest: Contest, challenge: str) -> ContestVideos:
    """What a run of ``challenge`` sees of ``contest``: every challenge's mute video (host paths), frame rates.

    Only mute videos: never a soundtrack, a reference or the truth. Another challenge is left out when its
    mute video is missing, or is its video itself (``contest.toml`` declares no ``mute_video``: the file may
    hold the soundtrack its reference comes from); the run's own is checked by :func:`run_all`.
    """
    specs = {n: s for n, s in contest.challenges.items()
             if n == challenge or (s.mute_video.is_file() and s.mute_video.resolve() != s.video.resolve())}
    return ContestVideos(challenge, {n: s.mute_video.resolve() for n, s in specs.items()},
                         {n: s.f_fr_hz for n, s in specs.items()})


def _alone(challenge: str, video: Path) -> ContestVideos:
    """The contest of a run given one video (``harness solve``): that video, its frame rate not published."""
    return ContestVideos(challenge, {challenge: Path(video).resolve()}, {challenge: None})


def cache_key(entry: Entry, challenge: str, video: Path, limits: Limits, isolated: bool,
              contest: ContestVideos | None = None) -> str:
    """The content hash a run is cached under (``contest``: the other videos it sees, default none)."""
    others = [] if contest is None else [(n, file_hash(p), contest.f_fr_hz.get(n))
                                         for n, p in sorted(contest.videos.items()) if n != challenge]
    parts = {
        "harness": harness.__version__,
        "harness_source": harness_source_hash(),
        "wrapper": file_hash(Path(solver_api.__file__)),
        "entry": [entry.kind, entry.module, entry.command],
        "files": [(str(p.relative_to(entry.root)), f"link:{os.readlink(p)}" if p.is_symlink() else
                   file_hash(p) if p.is_file() else "special") for p in entry.files],
        "challenge": challenge,
        "video": file_hash(video),
        "contest": others,
        "limits": limits.as_dict(),
        "isolated": isolated,
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------- one run


def _input_names(challenge: str, contest: ContestVideos) -> dict[str, str]:
    """The file name of each challenge's video under ``/input``: its own, or ``<challenge>-<name>`` if taken."""
    names = {challenge: contest.videos[challenge].name}
    for name, path in sorted(contest.videos.items()):
        if name != challenge:
            taken = path.name in names.values() or path.name == CONTEST_JSON
            names[name] = f"{name}-{path.name}" if taken else path.name
    return names


def _plan(entry: Entry, challenge: str, video: Path, out: Path, limits: Limits, isolated: bool,
          contest: ContestVideos, contest_json: Path) -> tuple[list[str], View]:
    """The command and the view of one run; paths inside the sandbox, or host paths when not isolated.

    ``contest`` holds host paths; ``contest_json`` is written here, as the run will read it.
    """
    pkg = Path(harness.__file__).resolve().parent
    if isolated:
        video_in, out_in, code_in = f"/input/{video.name}", "/out", "/solver"
        inside = {n: f"/input/{f}" for n, f in _input_names(challenge, contest).items()}
        json_in = f"/input/{CONTEST_JSON}"
        ro = [(str(video.resolve()), video_in), (str(contest_json), json_in), (str(pkg), "/opt/harness/harness")]
        ro += [(str(p), inside[n]) for n, p in sorted(contest.videos.items()) if n != challenge]
        seen = ContestVideos(challenge, {n: Path(inside[n]) for n in contest.videos}, dict(contest.f_fr_hz))
        if entry.kind == "baseline":
            ro.append((str(entry.root), "/opt/harness/solvers"))
            code_in = "/opt/harness/solvers"
        else:
            ro += [(str(entry.root), code_in), (str(solver_library_dir()), "/opt/harness/solvers/lib")]
        pythonpath = "/opt/harness"
    else:
        video_in, out_in, code_in, ro = str(video.resolve()), str(out), str(entry.root), []
        json_in, seen = str(contest_json), contest
        pythonpath = os.pathsep.join(dict.fromkeys([str(pkg.parent), str(entry.root.parent)]))
    atomic.write_json(contest_json, seen.to_json())
    exe = sys.executable
    env = {"PATH": f"{os.path.dirname(exe)}:/usr/local/bin:/usr/bin:/bin", "HOME": "/tmp", "TMPDIR": "/tmp",
           "LANG": "C.UTF-8", "PYTHONPATH": pythonpath, "PYTHONDONTWRITEBYTECODE": "1", "MPLBACKEND": "Agg",
           "MPLCONFIGDIR": "/tmp/matplotlib"}
    from harness.io.threads import env_for

    env.update(env_for(limits.threads))  # the budget of the codecs', OpenCV's, BLAS' and the solver's thread pools
    if entry.command is not None:
        head = list(entry.command)
    else:
        module = f"{code_in}/solver.py" if entry.kind == "submission" else entry.module
        head = [exe, "-m", "harness.solver_api", module]
    argv = head + ["--challenge", challenge, "--video", video_in, "--out", out_in, "--contest-json", json_in]
    view = View(ro=tuple(ro), rw=((str(out), out_in),) if isolated else (), cwd=code_in, env=env)
    return argv, view


def _copy_results(src: Path, dst: Path, challenge: str, cap: int) -> tuple[list[str], str | None]:
    """Copy the result files from the solver's folder; only regular files, never followed links."""
    spec = challenges.get(challenge)
    copied = []
    for name in (spec.result_file, *spec.optional_files):
        try:
            data = safe_files.read_bytes(src / name, cap)
        except FileNotFoundError:
            continue
        except safe_files.TooLarge:
            return copied, (f"{name}: over the {cap / 2**20:.0f} MiB output limit; "
                            "write one row per video frame, with fewer digits")
        except safe_files.Unsafe as exc:
            return copied, f"{exc.message}; write the result itself as a plain file into the --out folder"
        except OSError as exc:
            return copied, f"{name}: cannot be read ({exc.strerror}); write it as a plain readable file"
        (dst / name).write_bytes(data)
        copied.append(name)
    return copied, None


#: Longest stderr line quoted in a crash's reason (its start and end are kept).
STDERR_TAIL_CHARS = 400


def _stderr_tail(path: Path) -> str:
    with contextlib.suppress(OSError):
        lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
        if lines:
            return clip(lines[-1], STDERR_TAIL_CHARS)
    return ""


def host_paths(text: str, mounts: list[tuple[str, str]]) -> str:
    """``text`` with the paths inside the sandbox (``/input/C1_mute.mp4``, ``/out/...``) as the host's.

    Parameters
    ----------
    text : str
        A reason built from what the solver printed.
    mounts : list of (host, inside)
        Each folder or file the run saw, as in :class:`harness.sandbox.View`.
    """
    hosts = {inside: host for host, inside in mounts}
    if not hosts:
        return text
    inside = "|".join(re.escape(i) for i in sorted(hosts, key=len, reverse=True))
    return re.sub(rf"(?<![\w./-])({inside})(?=[/\s:;,'\")\]]|$)", lambda m: hosts[m.group(1)], text)


def _status(outcome: sandbox.Outcome, stage: Path, challenge: str, cap: int) -> tuple[str, str, list[str]]:
    """Status, reason and kept result files of a finished run."""
    if outcome.verdict is not None:
        return outcome.verdict, outcome.reason, []
    if outcome.exit_code != 0:
        tail = _stderr_tail(stage / "stderr.log")
        return RunStatus.CRASHED, (f"exit code {outcome.exit_code}" + (f"; last stderr line: {tail}" if tail else "")
                                   + "; the whole error is in stderr.log beside run.json"), []
    copied, why = _copy_results(stage / "out", stage, challenge, cap)
    why = why or solver_api.check_results(stage, challenge)
    if why:
        for name in copied:
            (stage / name).unlink()
        return RunStatus.INVALID_OUTPUT, why, []
    return RunStatus.OK, "", copied


def _install(stage: Path, final: Path) -> None:
    """Put the complete staging folder in place of ``final`` (two renames; never a half folder)."""
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.old-{os.getpid()}-{time.monotonic_ns()}")
        os.rename(final, old)
    os.rename(stage, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _cached(final_dir: Path, key: str, allow_weak_limits: bool) -> RunRecord | None:
    """The record in ``final_dir`` if it is of a run with cache key ``key`` that may be reused, else None."""
    with contextlib.suppress(OSError, ValueError, TypeError):
        old = RunRecord.from_dict(json.loads((final_dir / "run.json").read_text()))
        weak_refused = old.enforcement == WEAK and not allow_weak_limits
        if old.cache_key == key and RunStatus(old.status).cached and not weak_refused:
            old.cached, old.out_dir = True, str(final_dir)
            return old
    return None


def run_one(entry: Entry, challenge: str, video: Path, final_dir: Path, limits: Limits, *, rerun: bool = False,
            no_sandbox: bool = False, cancel: threading.Event | None = None, allow_weak_limits: bool = False,
            cgroups: CgroupHost | None = None, contest: ContestVideos | None = None) -> RunRecord:
    """Run ``entry`` on ``challenge`` with ``video``; results, logs and ``run.json`` end in ``final_dir``.

    ``contest`` (host paths, :func:`contest_videos`): the contest's mute videos the run also sees
    (default: ``video`` alone).

    Returns the cached record instead when ``final_dir/run.json`` has the same
    cache key (unless ``rerun``), and, for a record of a run limited by rlimits
    only (:data:`harness.cgroups.WEAK`), ``allow_weak_limits``. Without a cgroup
    for the run, it is refused (``sandbox_unavailable``) unless
    ``allow_weak_limits``; ``cgroups`` says where cgroups are made (default: this
    machine's). Runs into one ``final_dir`` take turns (:func:`harness.atomic.exclusive`),
    across threads and processes. Raises KeyboardInterrupt if ``cancel`` is set
    meanwhile (waiting for the turn included), leaving ``final_dir`` as it was.
    """
    isolated = not no_sandbox
    video, final_dir = Path(video).resolve(), Path(final_dir).resolve()
    contest = _alone(challenge, video) if contest is None else contest
    contest = ContestVideos(challenge, {**contest.videos, challenge: video}, dict(contest.f_fr_hz))
    key = cache_key(entry, challenge, video, limits, isolated, contest)
    base = dict(team=entry.name, kind=entry.kind, challenge=challenge, out_dir=str(final_dir), solver=entry.title,
                method=entry.method, paper_section=entry.paper_section, limits=limits.as_dict(), cache_key=key,
                started_utc=datetime.now(timezone.utc).isoformat(timespec="seconds"))
    if not rerun and (old := _cached(final_dir, key, allow_weak_limits)) is not None:
        return old
    if isolated:
        ok, why = sandbox.bwrap_status()
        if not ok:
            return RunRecord(**base, status=RunStatus.SANDBOX_UNAVAILABLE, reason=f"{why}; {sandbox.INSTALL_HINT}",
                             exit_code=None, wall_s=None, cpu_s=None, peak_mem_bytes=None, enforcement="none",
                             isolation="bwrap")
    # Runs into one folder take turns (two sweep cells of one contest, two `harness run` at once): a run
    # never removes the staging folder of one still going, and the second finds the first's record cached.
    with atomic.exclusive(final_dir, cancel=cancel):
        return _run_locked(entry, challenge, video, final_dir, limits, key, base, rerun=rerun, isolated=isolated,
                           cancel=cancel, allow_weak_limits=allow_weak_limits, cgroups=cgroups, contest=contest)


def _run_locked(entry: Entry, challenge: str, video: Path, final_dir: Path, limits: Limits, key: str, base: dict,
                *, rerun: bool, isolated: bool, cancel: threading.Event | None, allow_weak_limits: bool,
                cgroups: CgroupHost | None, contest: ContestVideos) -> RunRecord:
    """:func:`run_one` once it holds the lock of ``final_dir``."""
    if not rerun and (old := _cached(final_dir, key, allow_weak_limits)) is not None:
        return old
    base = {**base, "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}  # after the wait
    for stale in final_dir.parent.glob(f".{final_dir.name}.partial-*"):
        shutil.rmtree(stale, ignore_errors=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{final_dir.name}.partial-", dir=final_dir.parent))
    try:
        (stage / "out").mkdir()
        argv, view = _plan(entry, challenge, video, stage / "out", limits, isolated, contest,
                           stage / f".{CONTEST_JSON}")
        outcome = sandbox.execute(argv, view, limits, stdout_path=stage / "stdout.log",
                                  stderr_path=stage / "stderr.log", watch_dir=stage / "out", sandbox=isolated,
                                  cancel=cancel, allow_weak=allow_weak_limits, cgroups=cgroups)
        status, reason, results = _status(outcome, stage, challenge, limits.output_bytes)
        if isolated:  # the solver saw /input/..., /out: say which files those are here
            reason = host_paths(reason, [*view.ro, (str(final_dir), view.rw[0][1])])
        if outcome.exit_code == solver_api.EXIT_NOT_SOLVED and status == RunStatus.CRASHED and entry.module:
            reason = f"the module has no solve_{challenge}: {reason}"
        record = RunRecord(**base, status=status, reason=reason, exit_code=outcome.exit_code, wall_s=outcome.wall_s,
                           cpu_s=outcome.cpu_s, peak_mem_bytes=outcome.peak_mem_bytes,
                           enforcement=outcome.enforcement, enforcement_note=outcome.enforcement_note,
                           isolation=outcome.isolation, results=results,
                           stdout_bytes=outcome.stdout_bytes, stderr_bytes=outcome.stderr_bytes,
                           leftover_processes=outcome.leftover_processes)
        shutil.rmtree(stage / "out", ignore_errors=True)
        (stage / f".{CONTEST_JSON}").unlink(missing_ok=True)
        if not status.cached:  # the machine failed, not the solver: keep any previous result
            return record
        atomic.write_json(stage / "run.json", record.to_dict())
        _install(stage, final_dir)
        return record
    finally:
        shutil.rmtree(stage, ignore_errors=True)


# ---------------------------------------------------------------------------------------------- many runs


def run_dir(runs_dir: Path, entry: Entry, challenge: str) -> Path:
    """Where the run of ``entry`` on ``challenge`` is kept: ``RUNS_DIR/<kind>s/<name>/<challenge>``."""
    return Path(runs_dir) / f"{entry.kind}s" / entry.name / challenge


def run_all(entries: list[Entry], contest: Contest | str | os.PathLike, runs_dir: str | os.PathLike, *,
            challenges: tuple[str, ...] | list[str] | None = None, jobs: int = 1, rerun: bool = False,
            no_sandbox: bool = False, progress=None, limits: Limits | None = None, allow_weak_limits: bool = False,
            cgroups: CgroupHost | None = None) -> list[RunRecord]:
    """Run every entry on every challenge it solves (among ``challenges``) of ``contest``.

    Parameters
    ----------
    entries : list of Entry
        From :func:`resolve_entries`, :func:`submission_entry` or :func:`baseline_entry`.
    contest : Contest or path
        The contest: its mute videos are the solvers' only input; its ``[limits]`` apply.
    runs_dir : path
        Where run folders go (see :func:`run_dir`).
    challenges : sequence of str, optional
        Restrict to these challenges (default: all of the contest).
    jobs : int
        Runs in parallel.
    rerun : bool
        Ignore the cache.
    no_sandbox : bool
        Run without bubblewrap (cgroup limits still apply): unsafe, for trusted code only.
    progress : callable, optional
        :func:`harness.progress.bar`-like wrapper of an iterable.
    limits : Limits, optional
        Overrides the contest's limits.
    allow_weak_limits : bool
        Where no cgroup can limit a run, run it with per-process rlimits only
        (``enforcement`` :data:`harness.cgroups.WEAK`) instead of refusing it (``sandbox_unavailable``).
    cgroups : CgroupHost, optional
        Where the runs' cgroups are made (default: this machine's, :meth:`harness.cgroups.CgroupHost.detect`).

    Returns
    -------
    list of RunRecord
        In the order of (entry, challenge). A ``sandbox_unavailable`` record is
        returned but not written (a previous result in its folder is kept).
    """
    if not isinstance(contest, Contest):
        contest = load_contest(contest)
    limits = limits or Limits.from_table(contest.limits, contest.root / "contest.toml")
    wanted = tuple(challenges or contest.challenges)
    for c in wanted:
        if c in contest.challenges and not contest.challenge(c).mute_video.is_file():
            raise HarnessError(f"the {c} video solvers are given is missing", path=contest.challenge(c).mute_video,
                               hint="fix mute_video in contest.toml, or regenerate the contest")
    tasks = [(e, c) for e in entries for c in e.challenges if c in wanted and c in contest.challenges]
    cancel = threading.Event()
    records: list[RunRecord | None] = [None] * len(tasks)
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(run_one, e, c, contest.challenge(c).mute_video, run_dir(runs_dir, e, c), limits,
                               rerun=rerun, no_sandbox=no_sandbox, cancel=cancel,
                               allow_weak_limits=allow_weak_limits, cgroups=cgroups,
                               contest=contest_videos(contest, c)): i
                   for i, (e, c) in enumerate(tasks)}
        done = as_completed(futures)
        if progress is not None:
            done = progress(done, total=len(futures), desc="runs", unit="run")
        try:
            for fut in done:
                records[futures[fut]] = fut.result()
        except BaseException:
            cancel.set()
            for fut in futures:
                fut.cancel()
            raise
    return records  # type: ignore[return-value]


def solve_to(entry: Entry, challenge: str, video: Path, out_dir: Path, limits: Limits, *,
             no_sandbox: bool = False, allow_weak_limits: bool = False,
             cgroups: CgroupHost | None = None, contest: ContestVideos | None = None) -> RunRecord:
    """Run one entry on one video and put its results, logs and ``run.json`` into ``out_dir``.

    ``allow_weak_limits``, ``cgroups`` and ``contest`` (the other videos the run sees; ``video`` is its
    own) are those of :func:`run_one`.
    Files are moved in one by one, ``run.json`` last (removed first), so a
    reader that requires ``run.json`` never sees a half result.
    """
    video, out_dir = Path(video).resolve(), Path(out_dir).resolve()
    if not video.is_file():
        raise HarnessError("no such video", path=video)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".solve-", dir=out_dir) as tmp:
        record = run_one(entry, challenge, video, Path(tmp) / "run", limits, rerun=True, no_sandbox=no_sandbox,
                         allow_weak_limits=allow_weak_limits, cgroups=cgroups, contest=contest)
        if not RunStatus(record.status).cached:
            return record
        with contextlib.suppress(FileNotFoundError):
            (out_dir / "run.json").unlink()
        spec = challenges.get(challenge)
        results = (spec.result_file, *spec.optional_files)
        for name in (*results, "stdout.log", "stderr.log"):
            src = Path(tmp) / "run" / name
            if src.exists():
                os.replace(src, out_dir / name)
            elif name in results:
                with contextlib.suppress(FileNotFoundError):
                    (out_dir / name).unlink()
        record.out_dir = str(out_dir)
        record.reason = record.reason.replace(str(Path(tmp) / "run"), str(out_dir))
        atomic.write_json(out_dir / "run.json", record.to_dict())
    return record


@contextlib.contextmanager
def sigterm_as_interrupt():
    """Within the block, SIGTERM (``kill``) interrupts like Ctrl-C, so runs are killed and staging removed."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _size(n: int | None) -> str:
    return "" if n is None else f"{n / 2**20:.0f} MiB"


#: Width of the reason column of :func:`format_records`: longer reasons are wrapped, never cut.
REASON_WIDTH = 70


def format_records(records: list[RunRecord]) -> str:
    """A table of run records for the terminal; the reason is wrapped whole (``run.json`` holds it too).

    No records, no table: an empty string.
    """
    if not records:  # tabulate's column widths need a row (0.9 raises on none)
        return ""
    rows = [[r.team + (" (baseline)" if r.kind == "baseline" else ""), r.challenge, r.status,
             "" if r.wall_s is None else f"{r.wall_s:.2f}", "" if r.cpu_s is None else f"{r.cpu_s:.2f}",
             _size(r.peak_mem_bytes), r.enforcement, "yes" if r.cached else "", " ".join(r.reason.split())]
            for r in records]
    headers = ["team", "challenge", "status", "wall s", "cpu s", "peak mem", "enforcement", "cached", "reason"]
    return tabulate(rows, headers=headers, maxcolwidths=[None] * 8 + [REASON_WIDTH])
