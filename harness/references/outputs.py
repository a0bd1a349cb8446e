"""From a file to the reference files: audio loading, user errors, CSV/JSON/PNG outputs.

The numerical work is in :mod:`~harness.references.c1` and
:mod:`~harness.references.shaker`; this module turns files into arrays,
failures into :class:`~harness.errors.HarnessError` (one line: what, which
file, what to try) and results into files written into a staging folder.
"""

from __future__ import annotations

import csv
import hashlib
import io as _stdio
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness import __version__
from harness.errors import HarnessError
from harness.references import c1 as _c1
from harness.references import edges as _edges
from harness.references import lag as _lag
from harness.references import shaker as _shaker
from harness.references import tape as _tape

AUDIO_SUFFIXES = (".wav", ".flac", ".ogg", ".aiff", ".aif")


@dataclass
class Audio:
    """A soundtrack: samples (n, channels) float32, rate, time of sample 0 on the video clock."""

    samples: np.ndarray
    rate_hz: int
    t0_s: float
    path: str


def _is_audio_file(path: Path) -> bool:
    return path.suffix.lower() in AUDIO_SUFFIXES


def _load_audio(path: str | os.PathLike) -> Audio:
    """Read a soundtrack (a video's, or a WAV/FLAC file's) with :func:`harness.io.read_audio`."""
    from harness.io import read_audio

    path = Path(path)
    if not path.is_file():
        raise HarnessError("no such file", path=path, hint="check the path (contest.toml's video, or the argument)")
    try:
        track = read_audio(path)
    except HarnessError:
        raise
    except Exception as exc:  # a reader's own failure, as one line for the user
        raise HarnessError(f"cannot read the soundtrack ({type(exc).__name__}: {exc})", path=path,
                           hint="use the video with its soundtrack, or a WAV file with --fps") from None
    samples = np.asarray(track.samples, dtype=np.float32)
    if samples.size == 0:
        raise HarnessError("no soundtrack in this file", path=path,
                           hint="use the organisers' video with its soundtrack (not the mute one)")
    bad = np.flatnonzero(~np.isfinite(samples.reshape(len(samples), -1)).all(axis=1))
    if bad.size:  # a decoder gives finite samples: this is a float WAV/FLAC written with NaN or infinity
        raise HarnessError(f"the soundtrack holds {bad.size} non-finite samples (NaN or infinity; the first at "
                           f"{bad[0] / track.rate_hz:.6f} s)", path=path,
                           hint="write the recording again, or replace those samples")
    return Audio(samples.reshape(len(samples), -1), int(track.rate_hz), float(track.t0_s), str(path))


def _frame_times(path: Path, audio: Audio, fps: float | None, lag_s: float) -> tuple[np.ndarray, float]:
    """Frame times (video clock) and frame rate: from the video, or from ``--fps`` for an audio file."""
    if _is_audio_file(path):
        if not fps:
            raise HarnessError("an audio file has no frame times", path=path, hint="give the frame rate with --fps 30")
        end = audio.t0_s + (len(audio.samples) - 1) / audio.rate_hz - lag_s
        n = int(np.floor(end * fps + 1e-9)) + 1 if end >= 0 else 0
        return np.arange(max(n, 0)) / float(fps), float(fps)
    from harness import io as hio  # present whenever a video's audio could be read

    t = np.asarray(hio.frame_times_s(path), dtype=float)
    rate = float(fps) if fps else float(hio.probe(path).fps_hz)
    return t, rate


def sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _check_lag(lag_s: float, audio: Audio, path: Path) -> None:
    dur = (len(audio.samples) - 1) / audio.rate_hz
    if not np.isfinite(lag_s) or abs(lag_s) >= dur:
        raise HarnessError(f"the audio lag {lag_s * 1e3:.0f} ms is beyond the recording ({dur:.2f} s)", path=path,
                           hint="give the lag in milliseconds, e.g. --audio-lag-ms 127")


def candidate_columns() -> dict[str, str]:
    """The value column of each challenge's solver output (``ias_hz``, ``f_hz``): a candidate's header says which
    challenge it is for (:attr:`harness.challenges.Challenge.reference_column`)."""
    from harness import challenges

    return {c.name: c.reference_column for c in challenges.registry().values() if c.reference_column}


def _candidate_header(path: Path) -> list[str]:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            first = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise HarnessError(f"cannot read this solver output ({type(exc).__name__}: {exc})", path=path,
                           hint="pass the CSV a solver wrote (header t,ias_hz for C1, t,f_hz for C2)") from None
    return [h.strip() for h in first]


def candidate_challenge(path: str | os.PathLike) -> str:
    """``"c1"`` or ``"c2"``: the challenge a solver output is for, from its header (``ias_hz`` or ``f_hz``)."""
    path = Path(path)
    head = _candidate_header(path)
    found = [c for c, col in candidate_columns().items() if col in head and "t" in head]
    if len(found) != 1:
        raise HarnessError(f"a solver output's header names t and either ias_hz (C1) or f_hz (C2), this one has "
                           f"columns {','.join(head) or '(none)'}", path=path,
                           hint="pass the CSVs solvers wrote (t,ias_hz for C1, t,f_hz for C2)")
    return found[0]


def read_candidate(path: str | os.PathLike, column: str) -> tuple[np.ndarray, np.ndarray]:
    """A solver output CSV whose header holds ``t`` and ``column``: its times (s) and values."""
    path = Path(path)
    head = _candidate_header(path)
    if "t" not in head or column not in head:
        other = [c for c, col in candidate_columns().items() if col != column and col in head]
        hint = (f"this is a {other[0].upper()} output: pass a t,{column} one" if other
                else f"pass a solver output with a header t,{column}")
        raise HarnessError(f"no columns t and {column} in this solver output (its columns: "
                           f"{','.join(head) or '(none)'})", path=path, hint=hint)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))[1:]
        body = np.array([[float(x) for x in r] for r in rows if r], dtype=float).reshape(-1, len(head))
    except (OSError, ValueError) as exc:
        raise HarnessError(f"not a table of numbers under its header t,{column} ({exc})", path=path,
                           hint="pass the CSV a solver wrote for this challenge") from None
    return body[:, head.index("t")], body[:, head.index(column)]


# ---------------------------------------------------------------------------------------------------------- C1
@dataclass
class Computed:
    """One challenge's reference, ready to write: its table (CSV text), its figure, and any JSON files beside."""

    name: str
    table: str
    meta: dict
    figure: object   # callable(path) writing the PNG
    table_name: str
    figure_name: str
    extras: dict = field(default_factory=dict)  # file name -> JSON-ready object


def _lag_or_auto(lag_ms, candidates, column, reference, path, *, search_s: float = 0.5,
                 record: dict | None = None, magnitude: bool = False) -> tuple[float, dict]:
    """The lag (s) and its record: given (``record``, default ``{"source": "given"}``) or estimated from solver outputs.

    ``magnitude``: compare the outputs' absolute values (a C1 output is signed and scored on its magnitude).

    An estimate that is not usable (:attr:`harness.references.lag.LagEstimate.usable`) is a HarnessError.
    """
    if lag_ms != "auto":
        return float(lag_ms) / 1e3, dict(record or {"source": "given"})
    if not candidates:
        raise HarnessError("--audio-lag-ms auto needs solver outputs", path=path,
                           hint="add --candidates SOLVER_OUTPUT.csv (one or more)")
    outputs = [read_candidate(c, column) for c in candidates]
    if magnitude:
        outputs = [(t, np.abs(v)) for t, v in outputs]
    est = _lag.estimate_lag(reference, outputs, search_s=search_s)
    files = [Path(c).name for c in candidates]
    hint = ("give more or other solver outputs (--candidates), a {} search (--lag-search-ms {:.0f}), "
            "or the lag itself (--audio-lag-ms 127)")
    if est.at_search_edge:
        edge = [f for f, p in zip(files, est.per_candidate) if p["at_search_edge"]]
        raise HarnessError(f"the automatic lag is not used: the E minimum of {', '.join(edge)} is on the search "
                           f"edge (+/-{search_s * 1e3:.0f} ms), the lag may lie beyond it", path=path,
                           hint=hint.format("wider", 2 * search_s * 1e3))
    if not est.usable:
        got = (f"{est.lag_s * 1e3:.0f} ms +/- {est.sigma_s * 1e3:.0f} ms" if np.isfinite(est.sigma_s)
               else "undetermined (no frame of " + ", ".join(files) + " has the reference at every lag)")
        raise HarnessError(f"the automatic lag is not used: it is {got}, an uncertainty over "
                           f"{_lag.MAX_SIGMA_S * 1e3:.0f} ms", path=path,
                           hint=hint.format("narrower", search_s * 1e3 / 2))
    return est.lag_s, {"source": "auto", "sigma_s": est.sigma_s, "floor_s": est.floor_s, "search_s": search_s,
                       "at_search_edge": est.at_search_edge,
                       "per_candidate": [{**{k: v if not isinstance(v, float) or np.isfinite(v) else None
                                             for k, v in p.items()}, "file": str(c)}
                                         for p, c in zip(est.per_candidate, candidates)]}


def _finite(v: float) -> float | None:
    """``v``, or None where it is not finite (a noiseless track's SNR): JSON has no infinity."""
    return float(v) if np.isfinite(v) else None


def compute_c1(source: str | os.PathLike, *, n_marks: int, audio_lag_ms: float | str, fps: float | None = None,
               marks_model: str = "auto", interp: str = "pchip", still_gap_s: float = 0.25,
               candidates: list | None = None, configured_lag_s: float | None = None, lag_search_s: float = 0.5,
               lag_record: dict | None = None) -> Computed:
    """The C1 reference of a video (with its soundtrack) or a TTL audio file, as files to write."""
    path = Path(source)
    audio = _load_audio(path)
    if audio.samples.size == 0:
        raise HarnessError("the soundtrack is empty", path=path, hint="use the C1 video with its soundtrack")
    if n_marks is None or n_marks < 2:
        raise HarnessError(f"a zebra tape needs at least 2 marks, not {n_marks}", path=path,
                           hint="give the tape's marks with --marks 36 (or zebra_marks in contest.toml)")
    f_fr = float(fps) if fps else None
    if f_fr is None and _is_audio_file(path):
        raise HarnessError("an audio file has no frame times", path=path, hint="give the frame rate with --fps 30")
    if f_fr is None:
        from harness import io as hio
        f_fr = float(hio.probe(path).fps_hz)
    try:
        et = _edges.detect_edges(audio.samples, audio.rate_hz, t0_s=audio.t0_s, frame_period_s=1.0 / f_fr)
    except _edges.NoEdges as exc:
        raise HarnessError(f"no TTL edges in the soundtrack: {exc}", path=path,
                           hint="use the C1 video with its soundtrack (not the mute one) or the probe's WAV") from None
    span = (audio.t0_s, audio.t0_s + (len(audio.samples) - 1) / audio.rate_hz)
    try:
        law, geo, runs = _c1.angle_law(et, n_marks, marks_model=marks_model, interp=interp, still_gap_s=still_gap_s,
                                       audio_span_s=span)
    except _tape.TapeMismatch as exc:
        raise HarnessError(str(exc), path=path,
                           hint=f"check the marks count (--marks, now {n_marks}) and that the rotor turns "
                                "at least two revolutions in one go") from None
    from harness.references import ias as _ias

    def reference(t, lag):
        ok = _c1.usable_frames(t, lag, span)
        out = np.full(np.shape(t), np.nan)
        out[ok] = _ias.frame_ias_hz(law, np.asarray(t)[ok], f_fr, lag)
        return out

    # a C1 output is signed (docs/conventions.md) and scored on its magnitude: compared so here too
    lag_s, lag_info = _lag_or_auto(audio_lag_ms, candidates, "ias_hz", reference, path,
                                   search_s=lag_search_s, record=lag_record, magnitude=True)
    _check_lag(lag_s, audio, path)
    t_frames, f_fr = _frame_times(path, audio, f_fr, lag_s)
    keep = _c1.usable_frames(t_frames, lag_s, span)
    if not keep.any():
        raise HarnessError(f"the audio lag {lag_s * 1e3:.0f} ms puts every frame outside the recording", path=path,
                           hint="check --audio-lag-ms (SURVISHNO: 127)")
    t = t_frames[keep]
    ias_hz = _ias.frame_ias_hz(law, t, f_fr, lag_s)
    if configured_lag_s is not None:
        lag_info["configured_lag_s"] = configured_lag_s
        lag_info["difference_s"] = lag_s - configured_lag_s
    buf = _stdio.StringIO()
    buf.write("t,ias_hz\n")
    for a, b in zip(t, ias_hz):
        buf.write(f"{a:.6f},{b:.9g}\n")
    widths = geo.mark_widths_rev("psi")
    meta = {
        "source": str(path), "source_sha256": sha256(path),
        "audio": {"rate_hz": audio.rate_hz, "t0_s": audio.t0_s, "channel": et.channel,
                  "channels": int(audio.samples.shape[1]), "span_s": list(span), "snr_db": _finite(et.snr_db),
                  "floor_snr_db": _finite(et.floor_snr_db)},
        "audio_lag_s": lag_s, "lag": lag_info, "f_fr_hz": f_fr, "marks": n_marks,
        "frames": {"written": int(t.size), "total": int(t_frames.size), "t_first_s": float(t[0]),
                   "t_last_s": float(t[-1])},
        "edges": {"count": int(et.t_s.size), "step_fs": et.step, "noise_fs": et.noise,
                  "window_samples": et.window_samples},
        "runs": runs,
        "geometry": {"model": geo.model, "model_used": geo.extra.get("model_used", geo.model),
                     "ripple_chi2": geo.extra.get("ripple_chi2"), "ripple_threshold": geo.extra.get("ripple_threshold"),
                     "odd_mark_stripe": geo.odd_stripe, "odd_ratio": geo.odd_ratio,
                     "spurious_edges_removed": int(geo.extra.get("spurious_edges_removed", 0)),
                     "duty": geo.duty, "first_harmonic_rev": geo.ripple_rev, "fit_residual_rev": geo.residual_rev,
                     "mark_widths_rev": widths.tolist(),
                     "mark_widths_full_rev": geo.mark_widths_rev("psi_full").tolist()},
        "method": {"edges": "step detector matched to the edge rate + hysteresis, sub-sample area timing", "marks_model": marks_model,
                   "interpolation": interp, "still_gap_s": still_gap_s,
                   "ias": "|u(t + lag + T/2) - u(t + lag - T/2)| / T, rev/s"},
    }

    def figure(png):
        from harness.references import figures
        figures.c1_figure(png, t, ias_hz, widths, geo.mark_widths_rev("psi_full"), n_marks, lag_s)

    return Computed("c1", buf.getvalue(), meta, figure, "C1_ias.csv", "C1_ias.png")


# ---------------------------------------------------------------------------------------------------------- C2
def compute_c2(source: str | os.PathLike, *, audio_lag_ms: float | str, fps: float | None = None,
               modes_hz: dict | None = None, candidates: list | None = None,
               configured_lag_s: float | None = None, lag_search_s: float = 0.5,
               lag_record: dict | None = None) -> Computed:
    """The C2 reference of a video (with its soundtrack) or a generator audio file, as files to write."""
    path = Path(source)
    audio = _load_audio(path)
    if _is_audio_file(path) and not fps:
        raise HarnessError("an audio file has no frame times", path=path, hint="give the frame rate with --fps 30")
    f_fr = float(fps) if fps else None
    if f_fr is None:
        from harness import io as hio
        f_fr = float(hio.probe(path).fps_hz)

    if audio.samples.size == 0:
        raise HarnessError("the soundtrack is empty", path=path, hint="use the C2 video with its soundtrack")
    try:
        tone = _shaker.find_tone(audio.samples, audio.rate_hz, f_fr, t0_s=audio.t0_s)
    except _shaker.NoTone as exc:
        raise HarnessError(f"no function-generator sine in the soundtrack: {exc}", path=path,
                           hint="use the C2 video with its soundtrack (not the mute one; a zebra tape's TTL "
                                "is for 'harness references c1')") from None
    span = tone.audio_span_s

    lag_s, lag_info = _lag_or_auto(audio_lag_ms, candidates, "f_hz", tone.frame_f_hz, path,
                                   search_s=lag_search_s, record=lag_record)
    _check_lag(lag_s, audio, path)
    t_frames, f_fr = _frame_times(path, audio, f_fr, lag_s)
    res = tone.reference(t_frames, lag_s)
    if res.t_s.size == 0:
        raise HarnessError(f"the audio lag {lag_s * 1e3:.0f} ms puts every frame outside the recording", path=path,
                           hint="check --audio-lag-ms (SURVISHNO: 127)")
    if configured_lag_s is not None:
        lag_info["configured_lag_s"] = configured_lag_s
        lag_info["difference_s"] = lag_s - configured_lag_s
    buf = _stdio.StringIO()
    buf.write("t,f_hz\n")
    for a, b in zip(res.t_s, res.f_hz):
        buf.write(f"{a:.6f},{b:.9g}\n")
    meta = {
        "source": str(path), "source_sha256": sha256(path),
        "audio": {"rate_hz": audio.rate_hz, "t0_s": audio.t0_s, "channel": res.channel,
                  "channels": int(audio.samples.shape[1]), "span_s": list(span), "snr_db": _finite(tone.snr_db),
                  "floor_snr_db": _finite(tone.floor_snr_db)},
        "audio_lag_s": lag_s, "lag": lag_info, "f_fr_hz": f_fr,
        "frames": {"written": int(res.t_s.size), "total": int(t_frames.size), "t_first_s": float(res.t_s[0]),
                   "t_last_s": float(res.t_s[-1])},
        "method": {"band_hz": list(res.band_hz), "zero_crossings": res.n_crossings,
                   "phase": "least-squares cubic spline through half-cycle zero crossings, knot spacing from the SNR",
                   "knot_spacing_s": tone.knot_s,
                   "f": "(phi(t + lag + T/2) - phi(t + lag - T/2)) / T, Hz"},
    }
    modes = {"declared": modes_hz is not None, "modes_hz": modes_hz or {},
             "source": "contest.toml" if modes_hz is not None else None,
             "f_range_hz": [float(np.min(res.f_hz)), float(np.max(res.f_hz))]}
    meta["modes"] = modes

    def figure(png):
        from harness.references import figures
        figures.c2_figure(png, res.t_s, res.f_hz, f_fr, modes_hz)

    return Computed("c2", buf.getvalue(), meta, figure, "C2_shaker.csv", "C2_shaker.png",
                    {"C2_modes.json": meta["modes"]})


def write_outputs(out_dir: str | os.PathLike, results: list[Computed]) -> Path:
    """Write every result into ``out_dir`` atomically (staged, moved in only when all succeeded)."""
    from harness.atomic import staged_dir, write_json, write_text

    meta = {}
    old = Path(out_dir) / "meta.json"
    if old.is_file():  # keep the other challenge's record when one challenge is recomputed
        import json

        try:
            meta = {k: v for k, v in json.loads(old.read_text(encoding="utf-8")).items() if k != "harness_version"}
        except (ValueError, OSError):
            meta = {}
    meta = {"harness_version": __version__, **meta}
    with staged_dir(out_dir) as stage:
        for r in results:
            write_text(stage / r.table_name, r.table)
            r.figure(stage / r.figure_name)
            meta[r.name] = r.meta
            for name, obj in r.extras.items():
                write_json(stage / name, obj)
        write_json(stage / "meta.json", meta)
    return Path(out_dir)
