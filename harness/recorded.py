"""A contest folder from recorded phone videos (``harness contest new``; format in ``docs/contest-format.md``).

From each challenge's video as the phone wrote it (mp4 or mov, H.264 or
HEVC, a display rotation, irregular frame timestamps, mono or stereo AAC),
:func:`new_contest` writes::

    contest.toml           what was measured (frame rate, timestamps) and given, each value's source in a comment
    videos/<stem>.<ext>     the original, copied byte for byte
    videos/<stem>_mute.<ext> its video packets, bit for bit, without the soundtrack: what contestants get
    references/             the references, computed as ``harness references`` computes them

Everything it refuses (a video it cannot read, one without a soundtrack when
references are asked for, an audio lag that leaves under
:data:`MIN_COVERAGE` of the frames inside the soundtrack, a folder that is
not empty) is refused before anything is written. A failure later (the
references find no TTL) leaves the folder as it was.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from harness import __version__, atomic
from harness import challenges as registry
from harness.errors import HarnessError
from harness.progress import silent
from harness.tomlwrite import dumps as toml_dumps

#: The least fraction of a video's frames whose centre, read on the audio clock (``t + lag``), must lie
#: inside the soundtrack: the frames outside have no reference.
MIN_COVERAGE = 0.9

#: What a declared key is when it is not given: its value and the comment saying where it comes from.
DEFAULTS: dict[str, tuple[object, str]] = {
    "zebra_marks": (36, "default: the 36 marks of the SURVISHNO 2019 tape (paper, Sec. 3.5)"),
}

#: The audio lag when none is given, ms, and its comment.
DEFAULT_LAG_MS = 0.0
_DEFAULT_LAG_NOTE = ("default: no lag given, 0 ms (the SURVISHNO 2019 files need 127 ms; or estimate it with "
                     "harness references DIR --audio-lag-ms auto --candidates ..., docs/real-contest.md)")


@dataclass(frozen=True)
class Recording:
    """One challenge's video, as measured before anything is written.

    Attributes
    ----------
    challenge : str
        The challenge it is for.
    source : Path
        The video as given.
    info : harness.io.VideoInfo
        What :func:`harness.io.probe` measured.
    times_s : ndarray
        Its frames' timestamps on the video clock (:func:`harness.io.frame_times_s`).
    coverage : float or None
        The fraction of frames inside the soundtrack at the contest's lag; None without a soundtrack.
    """

    challenge: str
    source: Path
    info: object
    times_s: np.ndarray
    coverage: float | None


@dataclass(frozen=True)
class NewContest:
    """What :func:`new_contest` wrote.

    Attributes
    ----------
    root : Path
        The contest folder.
    recordings : tuple of Recording
        Each challenge's video, in registry order.
    references : harness.references.compute.References or None
        The references written (None with ``references=False``).
    """

    root: Path
    recordings: tuple[Recording, ...]
    references: object | None


def frame_intervals_ms(times_s: np.ndarray) -> dict[str, float]:
    """Mean, RMS deviation, least and largest interval between consecutive frame times, in ms."""
    d = np.diff(np.asarray(times_s, dtype=float)) * 1e3
    if d.size == 0:
        return {"mean": float("nan"), "rms_deviation": 0.0, "min": float("nan"), "max": float("nan")}
    return {"mean": float(d.mean()), "rms_deviation": float(d.std()), "min": float(d.min()), "max": float(d.max())}


def coverage(times_s: np.ndarray, audio_lag_s: float, audio_span_s: tuple[float, float]) -> float:
    """The fraction of frames whose centre, read at audio time ``t + audio_lag_s``, lies in ``audio_span_s``.

    The frames :func:`harness.references.c1.usable_frames` keeps (``docs/conventions.md``, audio lag).
    """
    from harness.references.c1 import usable_frames

    t = np.asarray(times_s, dtype=float)
    return float(np.mean(usable_frames(t, audio_lag_s, audio_span_s))) if t.size else 0.0


def owned_paths(root: Path) -> list[Path]:
    """The entries of ``root`` that :func:`new_contest` writes and so replaces with ``force``."""
    stems = [c.video_stem for c in registry.registry().values() if c.video_stem]
    found = [root / "contest.toml", root / "references"]
    videos = root / "videos"
    if videos.is_dir():
        found += [p for p in videos.iterdir() if any(p.name.startswith(f"{s}.") or p.name.startswith(f"{s}_mute.")
                                                     for s in stems)]
    return [p for p in found if p.exists() or p.is_symlink()]


def _check_folder(root: Path, force: bool) -> None:
    if root.exists() and not root.is_dir():
        raise HarnessError("is a file, not a folder", path=root, hint="give the contest folder to write")
    if root.is_dir() and not force:
        entries = sorted(p.name for p in root.iterdir())
        if entries:
            shown = ", ".join(entries[:4]) + (", ..." if len(entries) > 4 else "")
            raise HarnessError(f"is not empty (it holds {shown})", path=root,
                               hint="give a new or empty folder, or --force to replace what `harness contest new` "
                                    "writes there (contest.toml, videos/C1*, videos/C2*, references/)")


def _measure(challenge: str, source: Path, audio_lag_s: float, with_references: bool) -> Recording:
    """Probe ``source`` and, when it has a soundtrack, the fraction of frames the lag leaves inside it."""
    from harness import io

    info = io.probe(source)
    times = io.frame_times_s(source)
    if not info.audio:
        if with_references:
            raise HarnessError("has no soundtrack, and the references are computed from it", path=source,
                               hint="give the phone's original video, recorded with the probe (C1) or the generator "
                                    "(C2) on its audio input, or --no-references")
        return Recording(challenge, source, info, times, None)
    track = io.read_audio(source)
    span = (track.t0_s, track.t0_s + (len(track.samples) - 1) / track.rate_hz)
    covered = coverage(times, audio_lag_s, span)
    if covered < MIN_COVERAGE:
        raise HarnessError(f"an audio lag of {audio_lag_s * 1e3:g} ms leaves {100 * covered:.0f} % of its "
                           f"{times.size} frames inside the soundtrack ({span[0]:.2f} s to {span[1]:.2f} s on the "
                           f"video clock); at least {100 * MIN_COVERAGE:.0f} % are needed", path=source,
                           hint="check --audio-lag-ms (ms, positive when the sound lags the video; SURVISHNO 2019: "
                                "127)")
    return Recording(challenge, source, info, times, covered)


def _check_sources(videos: Mapping[str, Path], root: Path) -> None:
    owned = {p.resolve() for p in owned_paths(root)} if root.is_dir() else set()
    for name, src in videos.items():
        if name not in registry.names():
            raise HarnessError(f"unknown challenge {name!r}", hint=f"choose among {', '.join(registry.names())}")
        if not src.is_file():
            raise HarnessError("no such file", path=src, hint="give the phone's video file")
        if src.resolve() in owned and src.resolve() != _original_path(root, name, src).resolve():
            raise HarnessError("is a file `harness contest new` replaces in this folder", path=src,
                               hint="move the original video out of the contest folder first")


def _original_path(root: Path, name: str, src: Path) -> Path:
    return root / "videos" / f"{registry.get(name).video_stem}{src.suffix.lower()}"


def _mute_path(root: Path, name: str, src: Path) -> Path:
    return root / "videos" / f"{registry.get(name).video_stem}_mute{src.suffix.lower()}"


def _table_comments(rec: Recording, lag: tuple[float, str], declared: Mapping[str, tuple[object, str]]) -> list[str]:
    """The comment lines above a challenge's table: where the video came from and each value's source."""
    info = rec.info
    iv = frame_intervals_ms(rec.times_s)
    audio = ", ".join(f"{a.codec} {a.rate_hz} Hz x{a.channels}" for a in info.audio) or "no soundtrack"
    shown = (f"stored {info.coded_width}x{info.coded_height}, display rotation {info.rotation_deg} deg, "
             f"shown {info.width}x{info.height}" if info.rotation_deg else f"{info.width}x{info.height}")
    lines = [f"[{rec.challenge}] from {rec.source.resolve()}",
             f"  {info.codec}, {shown}, {info.n_frames} frames, {info.duration_s:.3f} s, {audio}",
             "video: that file copied byte for byte; mute_video: its video packets copied bit for bit, "
             "no soundtrack (what contestants get)",
             f"f_fr_hz: measured, {info.fps} from the frames' timestamps (harness probe); frame intervals "
             f"{iv['mean']:.3f} ms mean, {iv['rms_deviation']:.3f} ms RMS deviation, {iv['min']:.3f} to "
             f"{iv['max']:.3f} ms",
             f"audio_lag_s: {lag[1]}" + ("" if rec.coverage is None else
                                         f"; {100 * rec.coverage:.1f} % of the frames inside the soundtrack")]
    for key in _declared_keys(rec.challenge):
        lines.append(f"{key}: {declared[key][1]}" if key in declared else f"{key}: not declared")
    return lines


def _declared_keys(challenge: str) -> tuple[str, ...]:
    """The keys of a challenge's ``contest.toml`` table that organisers declare besides the videos, the frame
    rate and the lag (C1: ``zebra_marks``): its :attr:`~harness.challenges.Challenge.config_keys`."""
    return tuple(key.name for key in registry.get(challenge).config_keys)


def contest_toml(recordings: tuple[Recording, ...], root: Path, *, name: str, audio_lag: tuple[float, str],
                 declared: Mapping[str, tuple[object, str]]) -> str:
    """The text of ``contest.toml`` for ``recordings``, with comment lines saying each value's source.

    Parameters
    ----------
    recordings : tuple of Recording
    root : Path
        The contest folder (the videos' paths are written relative to it).
    name : str
        The contest's name.
    audio_lag : (float, str)
        The lag in s and its source.
    declared : mapping
        Declared key -> (value, source) (``zebra_marks``, ``modes_hz``); a challenge gets those of its
        :attr:`~harness.challenges.Challenge.config_keys`.
    """
    doc: dict = {"contest": {"name": name, "synthetic": False, "harness_version": __version__}}
    comments = {}
    for rec in recordings:
        table = {"video": _original_path(root, rec.challenge, rec.source).relative_to(root).as_posix(),
                 "mute_video": _mute_path(root, rec.challenge, rec.source).relative_to(root).as_posix(),
                 "f_fr_hz": float(rec.info.fps_hz), "audio_lag_s": float(audio_lag[0])}
        for key in _declared_keys(rec.challenge):
            if key in declared:
                table[key] = declared[key][0]
        doc[rec.challenge] = table
        comments[rec.challenge] = _table_comments(rec, audio_lag, declared)
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    header = [f"Written by `harness contest new` (harness {__version__}) on {stamp}; format: docs/contest-format.md.",
              "Above each table: the video it was made from and where each value comes from."]
    return toml_dumps(doc, header=header, comments=comments)


@contextlib.contextmanager
def _replacing_owned(root: Path, keep: set[Path]) -> Iterator[None]:
    """Move aside what :func:`new_contest` wrote in ``root`` (but ``keep``); put it back if the block fails.

    On success the old entries are deleted; on failure (or an interruption) what the block wrote in their
    place is removed and they are restored. A ``root`` the block created is removed whole on failure.
    """
    created = not root.exists()
    root.mkdir(parents=True, exist_ok=True)
    aside = Path(tempfile.mkdtemp(prefix=".contest-new-old-", dir=root))
    moved: list[tuple[Path, Path]] = []
    try:
        for k, path in enumerate(p for p in owned_paths(root) if p.resolve() not in keep):
            moved.append((path, aside / f"{k}-{path.name}"))
            os.rename(path, moved[-1][1])
        yield
    except BaseException:
        for path in owned_paths(root):
            if path.resolve() not in keep:
                shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
        for path, old in moved:
            os.rename(old, path)
        shutil.rmtree(aside, ignore_errors=True)
        if created:
            shutil.rmtree(root, ignore_errors=True)
        raise
    shutil.rmtree(aside, ignore_errors=True)


def new_contest(out_dir: str | os.PathLike, videos: Mapping[str, str | os.PathLike], *,
                declared: Mapping[str, object] | None = None, audio_lag_ms: float | None = None,
                name: str | None = None, force: bool = False, references: bool = True,
                progress: Callable = silent) -> NewContest:
    """Write a contest folder from each challenge's recorded video (``harness contest new``).

    Parameters
    ----------
    out_dir : path-like
        The contest folder: new or empty, or (``force``) one whose entries this function wrote are replaced.
    videos : mapping of str to path-like
        Challenge name -> its video as the phone wrote it, with its soundtrack.
    declared : mapping, optional
        What the organisers know, by ``contest.toml`` key (``zebra_marks``, ``modes_hz``); a key a
        challenge declares and that is not given takes its :data:`DEFAULTS` value, if it has one.
    audio_lag_ms : float, optional
        The audio lag (``docs/conventions.md``); default :data:`DEFAULT_LAG_MS`.
    name : str, optional
        The contest's name (default: the folder's).
    force : bool
        Replace what an earlier call wrote in ``out_dir`` (``contest.toml``, the challenges' videos,
        ``references/``), keeping everything else.
    references : bool
        Compute the references (:func:`harness.api.compute_references`).
    progress : callable
        Unused for now beyond the signature every long call of the API has.

    Returns
    -------
    NewContest

    Raises
    ------
    HarnessError
        No video; a video that cannot be read; no soundtrack with ``references``; a lag leaving under
        :data:`MIN_COVERAGE` of the frames covered; ``out_dir`` not empty without ``force``; whatever
        the references refuse (then ``out_dir`` is left as it was).
    """
    from harness import api, io

    root = Path(out_dir).absolute()
    sources = {k: Path(v) for k, v in videos.items() if v is not None}
    if not sources:
        raise HarnessError("no video given", hint="give at least one, e.g. --c1 VIDEO")
    _check_folder(root, force)
    _check_sources(sources, root)
    lag = ((float(audio_lag_ms) / 1e3, "given") if audio_lag_ms is not None
           else (DEFAULT_LAG_MS / 1e3, _DEFAULT_LAG_NOTE))
    if not np.isfinite(lag[0]):
        raise HarnessError(f"the audio lag {audio_lag_ms} ms is not a number", hint="give it in ms, e.g. 127")
    given = {k: (v, "given") for k, v in (declared or {}).items() if v is not None}
    wanted = {k for name in sources for k in _declared_keys(name)}
    given.update({k: DEFAULTS[k] for k in wanted if k in DEFAULTS and k not in given})
    recordings = tuple(_measure(n, sources[n], lag[0], references) for n in registry.names() if n in sources)
    text = contest_toml(recordings, root, name=name or root.name, audio_lag=lag, declared=given)
    keep = {src.resolve() for src in sources.values()}
    with _replacing_owned(root, keep):
        for rec in progress(recordings, total=len(recordings), desc="videos"):
            original = _original_path(root, rec.challenge, rec.source)
            if rec.source.resolve() != original.resolve():
                with atomic.replacing(original, keep_suffix=True) as tmp:
                    shutil.copyfile(rec.source, tmp)
            io.write_mute_copy(original, _mute_path(root, rec.challenge, rec.source))
        atomic.write_text(root / "contest.toml", text)
        from harness.contest import load_contest

        load_contest(root)  # what was written reads back, as every other command reads it
        try:
            refs = api.compute_references(root) if references else None
        except HarnessError as exc:  # about a copy that is about to go: name the video the user gave
            copies = {os.fspath(_original_path(root, r.challenge, r.source)): r.source for r in recordings}
            if exc.path not in copies:
                raise
            raise HarnessError(exc.message, path=copies[exc.path], hint=exc.hint) from None
    return NewContest(root=root, recordings=recordings, references=refs)
