"""Which references to compute, from which file, with which lag: a contest's challenges, or one file.

What ``harness references`` does before it writes (``docs/references.md``), as
functions with explicit parameters: :func:`of_contest` (the contest form, one
reference per challenge that has one) and :func:`of_file` (one challenge, one
video or audio file). Both return :class:`References`, which
:func:`harness.references.outputs.write_outputs` writes.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from harness import challenges
from harness.contest import Contest, ChallengeSpec, load_contest
from harness.errors import HarnessError
from harness.references import DEFAULT_FOLDER

if TYPE_CHECKING:
    from harness.references import outputs  # imported where used: scipy, which `harness --help` need not load


@dataclass(frozen=True)
class ReferenceOptions:
    """How a reference is computed from a soundtrack (``docs/references.md``), whatever its lag.

    Attributes
    ----------
    marks : int, optional
        C1: marks on the zebra tape (default: the contest's ``zebra_marks``).
    marks_model : str
        C1: which tape-geometry errors are corrected (:data:`harness.references.MARKS_MODELS`).
    interp : str
        C1: angle interpolation between edges (:data:`harness.references.INTERPOLATIONS`).
    still_gap_s : float
        C1: an edge gap longer than this (s) is a still rotor.
    """

    marks: int | None = None
    marks_model: str = "auto"
    interp: str = "pchip"
    still_gap_s: float = 0.25


@dataclass(frozen=True)
class References:
    """References computed and not yet written: where they go, and one result per challenge.

    Attributes
    ----------
    out_dir : Path
        The folder they are meant for.
    results : tuple of harness.references.outputs.Computed
        In registry order; each holds its table, figure and ``meta.json`` record.
    """

    out_dir: Path
    results: tuple[outputs.Computed, ...]

    @property
    def meta(self) -> dict[str, dict]:
        """Challenge name -> its ``meta.json`` record (lag, frames, method...)."""
        return {r.name: r.meta for r in self.results}


def with_references() -> tuple[str, ...]:
    """The challenges whose reference is computed from a soundtrack."""
    return tuple(c.name for c in challenges.registry().values() if c.reference_column)


def lag_search_s(lag_search_ms: float) -> float:
    """The half-range of the automatic lag search, in s.

    Raises
    ------
    HarnessError
        ``lag_search_ms`` is not positive.
    """
    if not lag_search_ms > 0:
        raise HarnessError(f"--lag-search-ms must be positive, not {lag_search_ms:g}",
                           hint="give the search half-range in ms, e.g. --lag-search-ms 500")
    return lag_search_ms / 1e3


def check_options(options: ReferenceOptions, fps: float | None, where: str | os.PathLike | None) -> None:
    """Refuse options no soundtrack can be read with, in the ranges ``contest.toml`` allows (one line each, naming
    ``where``: the source or the contest they were given for).

    Raises
    ------
    HarnessError
        ``fps`` not a frame rate (``f_fr_hz``'s range), or ``still_gap_s`` not a positive number of seconds (a
        marks count is the C1 challenge's to check, against its ``zebra_marks``).
    """
    from harness.config import key_named
    from harness.contest import CHALLENGE_KEYS

    f_fr = key_named(CHALLENGE_KEYS, "f_fr_hz")
    if fps is not None and not f_fr.holds(fps):
        raise HarnessError(f"--fps must be a frame rate over {f_fr.lo:g} and up to {f_fr.hi:g} Hz, not {fps:g}",
                           path=where, hint="give the video's frame rate, e.g. --fps 30")
    if not (math.isfinite(options.still_gap_s) and options.still_gap_s > 0):
        raise HarnessError(f"--still-gap-s must be a positive number of seconds, not {options.still_gap_s:g}",
                           path=where, hint="give the edge gap that means a still rotor, e.g. --still-gap-s 0.25")


def of_file(challenge: str, source: str | os.PathLike | None, options: ReferenceOptions = ReferenceOptions(), *,
            audio_lag_ms: float | str | None = None, fps: float | None = None, candidates: Sequence = (),
            lag_search_ms: float = 500.0, out_dir: str | os.PathLike | None = None) -> References:
    """The reference of one challenge from one video (with its soundtrack) or audio file.

    Parameters
    ----------
    challenge : str
        A challenge of :func:`with_references` (``"c1"``, ``"c2"``).
    source : path-like
        The video with its soundtrack, or a WAV/FLAC file (then ``fps`` is needed).
    options : ReferenceOptions
    audio_lag_ms : float or "auto"
        The audio lag (the reference at video time t is read at audio time t + lag), or
        ``"auto"``: the lag minimising the E of ``candidates`` over +/- ``lag_search_ms``.
    fps : float, optional
        Frame rate (default: the video's).
    candidates : sequence of path-like
        Solver outputs for ``audio_lag_ms="auto"``.
    lag_search_ms : float
        Half-range of the automatic lag search.
    out_dir : path-like, optional
        Where the reference is meant to go (default :data:`harness.references.DEFAULT_FOLDER`).

    Returns
    -------
    References

    Raises
    ------
    HarnessError
        No source or no lag given, an unreadable soundtrack, an unusable automatic lag...
    """
    search_s = lag_search_s(lag_search_ms)
    check_options(options, fps, source)
    if not source:
        raise HarnessError(f"'references {challenge}' needs a video or audio file", hint="e.g. "
                           f"harness references {challenge} videos/{challenge.upper()}.mp4 --audio-lag-ms 127")
    if audio_lag_ms is None:
        raise HarnessError("no audio lag given", path=source,
                           hint="give --audio-lag-ms 127 (SURVISHNO), 0, or auto with --candidates")
    result = challenges.get(challenge).compute_reference(source, options, lag_ms=audio_lag_ms, fps=fps,
                                                         lag_search_s=search_s, candidates=list(candidates) or None)
    return References(Path(out_dir or DEFAULT_FOLDER), (result,))


def of_contest(contest: str | os.PathLike | Contest, options: ReferenceOptions = ReferenceOptions(), *,
               audio_lag_ms: float | str | None = None, fps: float | None = None, candidates: Sequence = (),
               lag_search_ms: float = 500.0, only: str | None = None,
               out_dir: str | os.PathLike | None = None) -> References:
    """The references of a contest's challenges, from its videos' soundtracks and ``contest.toml``.

    Parameters
    ----------
    contest : path-like or Contest
        The contest folder (or the contest read from it).
    options : ReferenceOptions
    audio_lag_ms : float or "auto", optional
        None: each challenge's configured ``audio_lag_s``. ``"auto"``: each challenge's lag is
        estimated from the ``candidates`` whose header names it (``t,ias_hz``: C1, ``t,f_hz``: C2);
        a challenge with none keeps its configured lag, with a note in its record.
    fps : float, optional
        Frame rate (default: each challenge's ``f_fr_hz``).
    candidates : sequence of path-like
        Solver outputs for ``"auto"``.
    lag_search_ms : float
        Half-range of the automatic lag search.
    only : str, optional
        Compute this challenge only.
    out_dir : path-like, optional
        Where the references are meant to go (default ``CONTEST/references``).

    Returns
    -------
    References

    Raises
    ------
    HarnessError
        A bad contest folder, ``"auto"`` without candidates, an unreadable soundtrack...
    """
    search_s = lag_search_s(lag_search_ms)
    if not isinstance(contest, Contest):
        contest = load_contest(contest)
    check_options(options, fps, contest.root)
    if audio_lag_ms == "auto" and not candidates:
        raise HarnessError("--audio-lag-ms auto needs solver outputs", path=contest.root,
                           hint="add --candidates SOLVER_OUTPUT.csv (t,ias_hz for C1, t,f_hz for C2)")
    results = []
    for name, spec in contest.challenges.items():
        if (only and name != only) or name not in with_references():
            continue
        lag, mine, record = _lag_of_challenge(audio_lag_ms, list(candidates), spec, name)
        results.append(challenges.get(name).compute_reference(
            spec.video, options, lag_ms=lag, fps=fps or spec.f_fr_hz, spec=spec,
            contest_toml=contest.root / "contest.toml", lag_search_s=search_s, candidates=mine or None,
            lag_record=record, configured_lag_s=spec.audio_lag_s))
    return References(Path(out_dir) if out_dir else contest.root / "references", tuple(results))


def _lag_of_challenge(lag_ms, candidates: list, spec: ChallengeSpec, name: str) -> tuple[object, list, dict]:
    """One challenge's lag (ms or 'auto'), its candidates and the record of a lag not estimated.

    For ``auto``, the candidates whose header names this challenge; none: the configured lag, with a note.
    """
    configured_ms = spec.audio_lag_s * 1e3
    if lag_ms is None:
        return configured_ms, [], {"source": "configured"}
    if lag_ms != "auto":
        return lag_ms, [], {"source": "given"}
    from harness.references import outputs

    mine = [c for c in candidates if outputs.candidate_challenge(c) == name]
    if mine:
        return "auto", mine, {}
    column = outputs.candidate_columns()[name]
    return configured_ms, [], {"source": "configured",
                               "note": f"configured; auto needs a t,{column} output among --candidates"}
