"""The cells of a sweep, and one cell's work: synthesise, run every entrant sandboxed, score (``docs/sweep.md``).

:func:`run_cell` is what a Dask worker runs: a pure function of the cell (challenge, parameters, knobs,
seed) and of the entrants (baselines by name, team folders as bytes), returning a JSON-able record. It needs
no shared file system: the worker regenerates the contest from the parameters and the seed into its own
cache (content-addressed, :func:`contest_key`), so running a cell twice, as Dask does when a worker is lost,
gives the same record.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io as _io
import json
import os
import shutil
import socket
import tarfile
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.sweep.spec import Spec, base_params, points

#: What a cell's record says of a cell whose entrants all ran (whatever each run's status).
CELL_OK, CELL_FAILED = "ok", "failed"
#: An entrant's row in a cell that could not be made: nothing ran.
NOT_RUN = "not_run"
#: The file of a cached contest folder that says it is whole (written last, before the folder is renamed in).
COMPLETE = ".complete"


@dataclass(frozen=True)
class Cell:
    """One grid point of one challenge, at one seed.

    Attributes
    ----------
    cell_id : str
        ``<challenge>-<12 hex digits>``: a hash of what defines the cell (challenge, base parameters, knobs, seed).
    challenge : str
    point : dict
        Axis label -> value (the row's axis columns).
    knobs : dict
        Knob -> value, set on the base parameters.
    seed : int
    params : dict
        The base parameters (the synthesis dataclass as a dict, JSON-able).
    preset : str
        The preset name written into the contest.
    """

    cell_id: str
    challenge: str
    point: dict[str, Any]
    knobs: dict[str, Any]
    seed: int
    params: dict[str, Any] = field(repr=False)
    preset: str = "tiny"


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def cells_of(spec: Spec) -> list[Cell]:
    """Every cell of ``spec``: per challenge, each grid point (:func:`harness.sweep.spec.points`) at each seed."""
    cells = []
    for challenge in spec.challenges:
        params = dataclasses.asdict(base_params(spec, challenge))
        for point in points(spec, challenge):
            for seed in spec.seeds:
                knobs = {a.knob: v for a, v in point.items()}
                ident = _digest({"challenge": challenge, "params": params, "knobs": knobs, "seed": seed})
                cells.append(Cell(f"{challenge}-{ident[:12]}", challenge, {a.label: v for a, v in point.items()},
                                  knobs, seed, params, spec.preset))
    return cells


# ------------------------------------------------------------------------------------------ entrants


@dataclass(frozen=True)
class Entrant:
    """An entrant as it travels to a worker: a baseline's name, or a team folder's name and its files (a tar)."""

    name: str
    tar: bytes | None = None

    @property
    def kind(self) -> str:
        return "baseline" if self.tar is None else "submission"


def entrant_of(target: str) -> Entrant:
    """A baseline name as it is; a team folder packed into bytes (hidden files and ``__pycache__`` left out)."""
    from harness import runner

    if target in runner.baseline_names():
        return Entrant(target)
    folder = Path(target)
    buf = _io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        tar.add(folder, arcname=folder.name,
                filter=lambda ti: None if Path(ti.name).name.startswith(".") or "__pycache__" in ti.name else ti)
    return Entrant(folder.name, buf.getvalue())


def _unpacked(entrant: Entrant, into: Path):
    """The runner's entry of ``entrant`` (a team folder unpacked into ``into``)."""
    from harness import runner

    if entrant.tar is None:
        return runner.baseline_entry(entrant.name)
    with tarfile.open(fileobj=_io.BytesIO(entrant.tar), mode="r:gz") as tar:
        tar.extractall(into, filter="data")
    return runner.submission_entry(into / entrant.name)


# ------------------------------------------------------------------------------------------ one cell


def default_cache_dir() -> Path:
    """A worker's cache when the sweep names none: ``$HARNESS_SWEEP_CACHE``, else ``<tmp>/harness-sweep-cache``."""
    return Path(os.environ.get("HARNESS_SWEEP_CACHE") or Path(tempfile.gettempdir(), "harness-sweep-cache"))


def cell_params(cell: Cell):
    """The cell's synthesis parameters: the base with its knobs set (raises what the parameters refuse)."""
    from harness.synth import contest as synth

    return synth.with_knobs(synth.params_from_dict(cell.challenge, cell.params), cell.knobs)


def contest_key(challenge: str, params, seed: int, encoder_threads: int) -> str:
    """The content address of a synthesised contest: its parameters, seed, the encoder's thread count (the
    video's bytes depend on it, the truth does not) and the harness' source."""
    from harness import runner

    return _digest({"challenge": challenge, "params": dataclasses.asdict(params), "seed": seed,
                    "encoder_threads": int(encoder_threads), "harness_source": runner.harness_source_hash()})


def ensure_contest(cell: Cell, cache_dir: Path) -> tuple[Path, bool]:
    """The cell's contest folder, with its references, in ``cache_dir``: made unless already whole there.

    The folder is written under a hidden name and renamed into place when whole (:data:`COMPLETE` inside),
    so a worker killed meanwhile leaves no half contest that another would reuse. The video is encoded with
    the thread count of the process' budget (:mod:`harness.io.threads`), which is part of the key. Workers
    that need one contest at once take turns (:func:`harness.atomic.exclusive`): the later ones reuse it.

    Returns
    -------
    (Path, bool)
        The folder, and whether it was made now (False: reused from the cache).
    """
    from harness import api, atomic
    from harness.io import DEFAULT_X264_THREADS
    from harness.io.threads import encoder_threads
    from harness.synth import contest as synth

    params = cell_params(cell)
    key = contest_key(cell.challenge, params, cell.seed, encoder_threads(None, DEFAULT_X264_THREADS))
    folder = Path(cache_dir) / "contests" / key
    if (folder / COMPLETE).is_file():
        return folder, False
    with atomic.exclusive(folder):  # cells of one contest at once on one cache: it is made once
        if (folder / COMPLETE).is_file():
            return folder, False
        stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.partial-", dir=folder.parent))
        try:
            synth.synthesize_params(stage, {cell.challenge: params}, preset=cell.preset, seed=cell.seed)
            try:
                api.compute_references(stage)
            except Exception as exc:  # noqa: BLE001 -- the truth is still there to score against
                (stage / "references_error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
            (stage / COMPLETE).write_text(json.dumps({"cell_id": cell.cell_id, "seed": cell.seed}) + "\n")
            try:
                os.rename(stage, folder)
            except OSError:  # another host made it meanwhile (a lock need not reach across hosts): the same
                if not (folder / COMPLETE).is_file():
                    raise
            return folder, True
        finally:
            shutil.rmtree(stage, ignore_errors=True)


def inproc_decode_fps(video: Path, threads: int) -> tuple[float, int]:
    """Frames per second of decoding ``video`` in this process and nothing else (PyAV with ``threads``
    codec threads, as ``benchmarks/decode.py``'s ``pyav decode only``; the runs' decoders get the same
    number, their ``threads`` limit), and its frame count. No start-up counts: the loop alone."""
    import av

    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        stream.codec_context.thread_count = int(threads)
        t0 = time.perf_counter()
        n = sum(1 for _ in container.decode(stream))
    return n / max(time.perf_counter() - t0, 1e-9), n


def run_decode_only(contest, challenge: str, cache_folder: Path, limits, *, n_frames: int, no_sandbox: bool,
                    allow_weak_limits: bool) -> dict[str, Any]:
    """Run the decode-only entrant (:mod:`harness.sweep.decode_only`) on the cell's mute video as every
    entrant is run (:func:`harness.runner.run_one`: the sandbox, the limits, the threads), cached in
    ``cache_folder/decode-only/<challenge>`` like the entrants' runs.

    Returns
    -------
    dict
        ``fps`` (``n_frames`` / the run's wall time, or None), ``reason`` (why there is none), ``wall_s``,
        ``cpu_s``, ``cached_run``.
    """
    from harness import runner
    from harness.sweep import decode_only

    folder = Path(cache_folder) / decode_only.NAME / challenge
    rec = runner.run_one(decode_only.entry(), challenge, contest.challenge(challenge).mute_video, folder, limits,
                         no_sandbox=no_sandbox, allow_weak_limits=allow_weak_limits)
    stdout = (folder / "stdout.log").read_text(errors="replace") if (folder / "stdout.log").is_file() else ""
    fps, why = decode_only.rate_of(rec.exit_code, rec.wall_s, stdout, n_frames)
    return {"fps": fps, "reason": why or (rec.reason if fps is None else ""), "wall_s": rec.wall_s,
            "cpu_s": rec.cpu_s, "cached_run": rec.cached}


def ratio(fps: float | None, decode_fps: float | None) -> float | None:
    """``fps / decode_fps``, None when either is missing."""
    return None if fps is None or not decode_fps else fps / decode_fps


def _sha256_of(paths: list[Path]) -> str:
    from harness import runner

    return _digest([(p.name, runner.file_hash(p)) for p in sorted(paths)])


def _row(entrant: Entrant, status: str, reason: str = "", **extra) -> dict[str, Any]:
    return {"entrant": entrant.name, "entrant_kind": entrant.kind, "status": status, "reason": reason,
            "metrics": {}, "submitted": {}, **extra}


def run_entrant(entry, entrant: Entrant, contest, challenge: str, bases: list, runs_dir: Path, limits, *,
                n_frames: int, decode_fps: float | None, decode_fps_inproc: float, no_sandbox: bool,
                allow_weak_limits: bool) -> dict[str, Any]:
    """Run one entrant on the cell's mute video (:func:`harness.runner.run_one`: the sandbox, its own cgroup)
    and score it against every basis: its row of the cell's record.

    ``fps_ratio`` is its frames/s over the decode-only entrant's (``decode_fps``, a sandboxed run too);
    ``fps_ratio_inproc`` over the in-process decode's (``decode_fps_inproc``, no start-up)."""
    from harness import evaluate, runner
    from harness.submissions import load_team

    folder = runner.run_dir(runs_dir, entry, challenge)
    rec = runner.run_one(entry, challenge, contest.challenge(challenge).mute_video, folder, limits,
                         no_sandbox=no_sandbox, allow_weak_limits=allow_weak_limits)
    fps = n_frames / rec.wall_s if rec.wall_s else None
    row = _row(entrant, str(rec.status), rec.reason, wall_s=rec.wall_s, cpu_s=rec.cpu_s,
               peak_mem_bytes=rec.peak_mem_bytes, enforcement=rec.enforcement, cached_run=rec.cached, fps=fps,
               decode_fps=decode_fps, decode_fps_inproc=decode_fps_inproc, fps_ratio=ratio(fps, decode_fps),
               fps_ratio_inproc=ratio(fps, decode_fps_inproc))
    if rec.status != "ok":
        return row
    scored = [s for s in evaluate.score_entry(load_team(folder.parent), bases) if s.challenge in (challenge, None)]
    if not scored or not scored[0].ok:
        row.update(status="rejected", reason=scored[0].reason if scored else "no result")
        return row
    row.update(metrics={b: dict(m) for b, m in scored[0].against.items()}, submitted=dict(scored[0].submitted))
    return row


def run_cell(cell: Cell, entrants: list[Entrant], cache_dir: str | None = None, *, threads: int | None = None,
             no_sandbox: bool = False, allow_weak_limits: bool = False) -> dict[str, Any]:
    """One cell's record: synthesise (or reuse) its contest, run and score every entrant that solves its challenge.

    Never raises for what the cell or an entrant does: a synthesis that raises makes a record with status
    :data:`CELL_FAILED` and the reason, each entrant's row :data:`NOT_RUN`; a crashing entrant is its row's
    status and reason (the runner's).

    Parameters
    ----------
    cell : Cell
    entrants : list of Entrant
    cache_dir : str, optional
        The worker's cache of contests (default :func:`default_cache_dir`).
    threads : int, optional
        The cell's thread budget (:func:`harness.io.threads.limited`): the encoder's, OpenCV's and the
        decoders' threads in the synthesis, and the runs' ``threads`` limit; None: as the process and the
        contest have them.
    no_sandbox, allow_weak_limits : bool
        As ``harness run``'s.

    Returns
    -------
    dict
        ``cell_id``, ``challenge``, ``point``, ``seed``, ``status``, ``reason``, ``host``, ``pid``, ``threads``,
        timings (``synth_s``, ``cell_s``; ``worker_cpu_s``: the worker's own CPU time, synthesis and scoring),
        ``n_frames``, ``decode_fps`` (the decode-only entrant's, None if it failed), ``decode_fps_inproc``,
        ``decode_only`` (that run's ``reason``, ``wall_s``, ``cpu_s``, ``cached_run``), the hashes of the
        truth and of the mute video, and ``rows`` (one per
        entrant: status, reason, metrics per basis, what it submitted, wall and CPU time, fps, peak memory).
    """
    from harness.io.threads import limited

    with limited(threads):
        return _run_cell(cell, entrants, cache_dir, threads, no_sandbox, allow_weak_limits)


def _run_cell(cell: Cell, entrants: list[Entrant], cache_dir: str | None, threads: int | None, no_sandbox: bool,
              allow_weak_limits: bool) -> dict[str, Any]:
    from harness import runner
    from harness.basis import load_references, load_truth
    from harness.contest import load_contest
    from harness.sandbox import Limits

    t0, cpu0 = time.perf_counter(), time.process_time()
    record: dict[str, Any] = {"cell_id": cell.cell_id, "challenge": cell.challenge, "point": cell.point,
                              "seed": cell.seed, "status": CELL_OK, "reason": "", "host": socket.gethostname(),
                              "pid": os.getpid(), "threads": threads, "rows": []}
    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    try:
        folder, made = ensure_contest(cell, cache)
    except Exception as exc:  # noqa: BLE001 -- a cell that cannot be made is a record, not the end of the sweep
        record.update(status=CELL_FAILED, reason=f"synthesis failed: {type(exc).__name__}: {exc}"[:500],
                      rows=[_row(e, NOT_RUN, "the cell could not be synthesised") for e in entrants],
                      cell_s=time.perf_counter() - t0)
        return record
    record.update(synthesised=made, synth_s=time.perf_counter() - t0, contest_dir=str(folder))
    contest = load_contest(folder)
    truth_dir = contest.truth_dir
    mute = contest.challenge(cell.challenge).mute_video
    record["truth_sha256"] = _sha256_of([p for p in truth_dir.iterdir() if p.is_file()])
    record["video_sha256"] = runner.file_hash(mute)
    bases = [load_truth(truth_dir)]
    if (folder / "references").is_dir():
        bases.append(load_references(folder / "references", contest))
    else:
        record["reference_error"] = (folder / "references_error.txt").read_text().strip()
    limits = Limits.from_table(contest.limits, folder / "contest.toml")
    if threads is not None:
        limits = dataclasses.replace(limits, threads=int(threads))
    decode_fps_inproc, n_frames = inproc_decode_fps(mute, limits.threads)
    decode = run_decode_only(contest, cell.challenge, folder, limits, n_frames=n_frames, no_sandbox=no_sandbox,
                             allow_weak_limits=allow_weak_limits)
    decode_fps = decode.pop("fps")
    record.update(decode_fps=decode_fps, decode_fps_inproc=decode_fps_inproc, n_frames=n_frames, decode_only=decode)
    with tempfile.TemporaryDirectory(prefix="harness-sweep-teams-") as teams:
        for entrant in entrants:
            try:
                entry = _unpacked(entrant, Path(teams))
            except Exception as exc:  # noqa: BLE001 -- one team's unreadable folder never stops the others
                record["rows"].append(_row(entrant, "crashed", f"cannot unpack the team folder: {exc}"))
                continue
            if entry is None or cell.challenge not in entry.challenges:
                continue
            record["rows"].append(run_entrant(entry, entrant, contest, cell.challenge, bases, folder / "runs", limits,
                                              n_frames=n_frames, decode_fps=decode_fps,
                                              decode_fps_inproc=decode_fps_inproc, no_sandbox=no_sandbox,
                                              allow_weak_limits=allow_weak_limits))
    record.update(cell_s=time.perf_counter() - t0, worker_cpu_s=time.process_time() - cpu0)
    return record
