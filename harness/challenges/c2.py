"""C2, shake the snake: the beam's two bending-mode frequencies, direct and shadow view (paper, Sec. 4).

A solver writes ``C2.json`` (``{"modes_hz": {"direct": f, "shadow": f}}``, Hz,
optionally ``"shutter_hz"``: the f_sh it found) and may write ``C2.csv``
(``t,f_hz,view``: its instantaneous-frequency track). The modes are scored
against the contest's known modes (the references' ``C2_modes.json``, the
declared ``[c2].modes_hz``, or a synthetic contest's truth); the track, when
given, against the function generator's frequency from the soundtrack.
Formats: ``docs/submission-format.md``; metrics: ``docs/scoring.md``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness import scoring
from harness.challenges._base import Challenge, Column, Figure, num, pct, signed_pct
from harness.config import REQUIRED, Key
from harness.errors import HarnessError
from harness.submissions import (FORMAT_DOC, MAX_ABS_VALUE, MAX_CSV_BYTES, Rejected, check_times, parse_csv,
                                 read_json_object, read_text)

C2_FILE, C2_TRACK_FILE = "C2.json", "C2.csv"
C2_TRACK_COLUMNS = ("t", "f_hz", "view")
MODES = ("direct", "shadow")
VIEWS = MODES
#: The shape of ``C2.json``, for the hints.
C2_EXAMPLE = '{"modes_hz": {"direct": 58.6, "shadow": 55.0}}'
#: The C2 metrics, in display order.
C2_METRICS = ("direct_err_hz", "direct_rel_err", "shadow_err_hz", "shadow_rel_err", "mean_rel_mode_err",
              "shutter_err_hz", "shutter_rel_err", "track_e", "track_rms_hz", "direct_z", "shadow_z")
VIEW_COLOURS = {"direct": "tab:blue", "shadow": "tab:orange"}


@dataclass
class C2Result:
    """What a team sends for C2.

    Attributes
    ----------
    modes_hz : dict
        ``{"direct": f, "shadow": f}``, Hz.
    shutter_hz : float or None
        The rolling-shutter column rate the team found, if it says.
    track : dict or None
        ``C2.csv`` as arrays ``t_s``, ``f_hz``, ``view`` (array of str), when given.
    modes_sigma_hz : dict or None
        The standard uncertainty the solver gives each mode (``C2.json``'s optional ``modes_sigma_hz``), Hz.
    """

    modes_hz: dict[str, float]
    shutter_hz: float | None = None
    track: dict[str, np.ndarray] | None = None
    modes_sigma_hz: dict[str, float] | None = None


@dataclass
class C2Known:
    """What a basis knows of C2: any of the shaker's frequency per frame, the two modes, f_sh.

    Attributes
    ----------
    track : dict or None
        ``{"t_s", "f_hz"}``: frame times and shaker frequency.
    modes : dict or None
        ``{"direct": f_hz, "shadow": f_hz}``.
    shutter_hz : float or None
    """

    track: dict[str, np.ndarray] | None = None
    modes: dict[str, float] | None = None
    shutter_hz: float | None = None

    def __bool__(self) -> bool:
        return self.modes is not None or self.track is not None


def _frequency(value: Any, where: str) -> float:
    hint = "give the frequency in Hz as a positive JSON number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Rejected(f"{where} must be a number, not {json.dumps(value)[:30]}", hint)
    value = float(value)
    if not (math.isfinite(value) and 0 < value <= MAX_ABS_VALUE):
        raise Rejected(f"{where} must be a positive finite number up to {MAX_ABS_VALUE:g}, not {value:g}", hint)
    return value


def load_c2(path: Path, track_path: Path | None) -> C2Result:
    """``C2.json`` (and ``C2.csv`` if given) -> :class:`C2Result`."""
    obj = read_json_object(path)
    modes = obj.get("modes_hz")
    if not isinstance(modes, dict):
        raise Rejected(f"{path.name}: no \"modes_hz\" object", f"write {C2_EXAMPLE} ({FORMAT_DOC})")
    missing = [m for m in MODES if m not in modes]
    if missing:
        raise Rejected(f"{path.name}: modes_hz lacks {', '.join(missing)}",
                       "give both modes in Hz: \"direct\" (seen in the direct view) and \"shadow\"")
    result = C2Result({m: _frequency(modes[m], f"{path.name}: modes_hz.{m}") for m in MODES})
    if obj.get("shutter_hz") is not None:
        result.shutter_hz = _frequency(obj["shutter_hz"], f"{path.name}: shutter_hz")
    sigma = obj.get("modes_sigma_hz")
    if sigma is not None:
        if not isinstance(sigma, dict) or any(m not in sigma for m in MODES):
            raise Rejected(f"{path.name}: modes_sigma_hz must give both modes' uncertainty",
                           'write "modes_sigma_hz": {"direct": 0.1, "shadow": 0.1} (Hz), or leave it out')
        result.modes_sigma_hz = {m: _frequency(sigma[m], f"{path.name}: modes_sigma_hz.{m}") for m in MODES}
    if track_path is not None:
        cols = parse_csv(read_text(track_path, MAX_CSV_BYTES), C2_TRACK_COLUMNS, track_path.name,
                         text_columns=("view",))
        check_times(cols["t"], track_path.name)
        bad = ~np.isin(cols["view"], VIEWS)
        if bad.any():
            i = int(np.argmax(bad))
            raise Rejected(f"{track_path.name}: row {i + 2}: view {cols['view'][i][:20]!r} is not direct or shadow",
                           "write direct or shadow in the view column")
        result.track = {"t_s": cols["t"], "f_hz": cols["f_hz"], "view": cols["view"]}
    return result


def read_modes(obj: dict, path: Path) -> dict[str, float]:
    """``{"direct": f, "shadow": f}`` from ``obj`` (numbers, or ``{"f_hz": f}`` tables); HarnessError naming ``path``."""
    try:
        return {m: float(obj[m]["f_hz"] if isinstance(obj[m], dict) else obj[m]) for m in MODES}
    except (KeyError, TypeError, ValueError):
        raise HarnessError("needs the direct and shadow mode frequencies", path=path) from None


def _track(path: Path) -> dict[str, np.ndarray] | None:
    from harness.basis import read_series

    if not path.is_file():
        return None
    t_s, f_hz = read_series(path, "f_hz")
    return {"t_s": t_s, "f_hz": f_hz}


def _prefix(basis, bases) -> str:
    return f"against {basis.name}: " if len(bases) > 1 else ""


class C2(Challenge):
    """C2, shake the snake: two mode frequencies, scored by their mean relative error."""

    name = "c2"
    label = "C2"
    title = "C2 (shake the snake): mode frequency errors"
    result_file = C2_FILE
    optional_files = (C2_TRACK_FILE,)
    entry_files = (C2_FILE, C2_TRACK_FILE)
    sort_metric = "mean_rel_mode_err"
    case_metrics = ("mean_rel_mode_err_vs_truth", "mean_rel_mode_err_vs_reference", "mean_rel_mode_err")
    metrics = C2_METRICS
    interval_metrics = ("direct_err_hz", "shadow_err_hz", "track_e", "track_rms_hz")
    columns = (Column("direct_err_hz", "direct err Hz", num("+.3g")),
               Column("shadow_err_hz", "shadow err Hz", num("+.3g")),
               Column("mean_rel_mode_err", "mean mode err %", pct),
               Column("shutter_err_hz", "f_sh err Hz", num("+.4g")), Column("track_e", "track E %", pct))
    estimate_columns = (Column("shutter_rel_err", "f_sh err %", signed_pct),
                        Column("direct_z", "direct z", num("+.2g")), Column("shadow_z", "shadow z", num("+.2g")))
    submitted_columns = (Column("direct_hz", "direct Hz", num(".4g")), Column("shadow_hz", "shadow Hz", num(".4g")))
    submitted_keys = ("direct_hz", "shadow_hz", "shutter_hz")
    summary_metric = ("mean_rel_mode_err", "mean mode error")
    #: A mode off by 0.2 Hz: the accuracy the C2 baseline is held to (docs/benchmarks.md), a third of the
    #: half-power band 2 zeta f (~0.6 Hz) of the synthetic modes.
    breaking = (("direct_err_hz", 0.2), ("shadow_err_hz", 0.2))
    reference_files = ("C2_shaker.csv", "C2_modes.json")
    truth_files = ("C2_frames.csv", "C2_params.json")
    reference_column = "f_hz"
    video_stem = "C2"
    synthesis_module = "harness.synth.c2"
    config_keys = (Key("modes_hz", "table", "the declared resonance frequencies, when the organisers know them",
                       keys=tuple(Key(m, "number", f"the mode seen in the {m} view", unit="Hz", default=REQUIRED,
                                      lo=0, lo_open=True, hi=1e6) for m in MODES)),)

    def load_result(self, folder: Path, present: set[str]) -> C2Result:
        if C2_FILE not in present:
            raise Rejected(f"{C2_TRACK_FILE} without {C2_FILE}",
                           f"add {C2_FILE} with the two mode frequencies, or remove {C2_TRACK_FILE}")
        return load_c2(folder / C2_FILE, folder / C2_TRACK_FILE if C2_TRACK_FILE in present else None)

    def check_result(self, folder: Path) -> None:
        track = folder / C2_TRACK_FILE
        load_c2(folder / C2_FILE, track if track.exists() else None)

    def load_reference(self, folder: Path, contest) -> C2Known | None:
        from harness.basis import read_json

        known = C2Known(track=_track(folder / "C2_shaker.csv"))
        if (folder / "C2_modes.json").is_file():
            obj = read_json(folder / "C2_modes.json")
            # {"direct": f, "shadow": f}, or harness references' {"declared": ..., "modes_hz": {...} or {}, ...}
            modes = obj["modes_hz"] if isinstance(obj.get("modes_hz"), dict) else obj
            if modes.get("direct") is not None or modes.get("shadow") is not None:
                known.modes = read_modes(modes, folder / "C2_modes.json")
            if obj.get("shutter_hz") is not None:
                known.shutter_hz = float(obj["shutter_hz"])
        if known.modes is None and contest is not None and self.name in contest.challenges \
                and contest.challenges[self.name].modes_hz:
            known.modes = read_modes(contest.challenges[self.name].modes_hz, contest.root / "contest.toml")
        return known if known else None  # f_sh alone scores nothing

    def load_truth(self, folder: Path) -> C2Known | None:
        from harness.basis import read_json

        known = C2Known(track=_track(folder / "C2_frames.csv"))
        if (folder / "C2_params.json").is_file():
            params = read_json(folder / "C2_params.json")
            if "modes" in params:
                known.modes = read_modes(params["modes"], folder / "C2_params.json")
            if params.get("f_sh_hz") is not None:
                known.shutter_hz = float(params["f_sh_hz"])
        return known if known else None  # f_sh alone scores nothing

    def compute_reference(self, source, options, *, lag_ms, fps, spec=None, contest_toml=None, **common):
        from harness.references import outputs

        return outputs.compute_c2(source, audio_lag_ms=lag_ms, fps=fps,
                                  modes_hz=spec.modes_hz if spec is not None else None, **common)

    def reference_summary(self, meta):
        f_lo, f_hi = meta["modes"]["f_range_hz"]
        return f"C2: {meta['frames']['written']} frames, f {f_lo:.2f}-{f_hi:.2f} Hz"

    def score(self, rec, result: C2Result, bases, options):
        rec.submitted = {"direct_hz": result.modes_hz["direct"], "shadow_hz": result.modes_hz["shadow"],
                         "shutter_hz": result.shutter_hz}
        usable = [b for b in bases if b.has(self.name)]
        if not usable:
            return rec.reject("not scored: no C2 reference or truth available")
        track_options = scoring.SeriesOptions(closeup_s=options.series.closeup_s, max_lag_s=0.0)
        for basis in usable:
            known: C2Known = basis.get(self.name)
            m: dict[str, float | None] = dict.fromkeys(C2_METRICS)
            if known.modes is not None:
                m.update(scoring.mode_metrics(result.modes_hz, known.modes))
            if result.shutter_hz is not None and known.shutter_hz is not None:
                m["shutter_err_hz"] = result.shutter_hz - known.shutter_hz
                m["shutter_rel_err"] = scoring.relative_error(result.shutter_hz, known.shutter_hz)
            if result.track is not None and known.track is not None:
                try:
                    tm = scoring.series_metrics(result.track["t_s"], result.track["f_hz"], known.track["t_s"],
                                                known.track["f_hz"], track_options)
                    m["track_e"], m["track_rms_hz"] = tm["e"], tm["rms"]
                    rec.terms[basis.name] = {"track_e": tm["terms"]["e"], "track_rms_hz": tm["terms"]["rms"]}
                except scoring.CoverageError as exc:
                    rec.notes.append(f"C2.csv not scored: {_prefix(basis, usable)}{exc}")
            rec.against[basis.name] = m
            self._mode_intervals(rec, result, known, m)
        if result.track is not None:
            rec.series = dict(result.track)
        return rec

    def _mode_intervals(self, rec, result: C2Result, known: C2Known, m: dict) -> None:
        """``<mode>_err_hz_lo`` / ``_hi`` in ``m``: +/- 1.96 sigma, sigma from ``modes_sigma_hz`` or the track
        (:func:`track_sigma_hz`); ``rec.intervals`` says which, or why there is none. With ``modes_sigma_hz``,
        ``<mode>_z`` too: the error in units of the solver's own sigma (its calibration)."""
        if known.modes is None:
            return
        if result.modes_sigma_hz is not None:
            for mode in MODES:
                if m.get(f"{mode}_err_hz") is not None:
                    m[f"{mode}_z"] = scoring.z_score(result.modes_hz[mode], known.modes[mode],
                                                     result.modes_sigma_hz[mode])
        if result.modes_sigma_hz is not None:
            sigma, how = result.modes_sigma_hz, "+/- 1.96 x the solver's modes_sigma_hz (C2.json)"
        elif result.track is not None and known.track is not None:
            sigma = {mode: track_sigma_hz(result.track, known.track, mode) for mode in MODES}
            how = (f"+/- 1.96 x the spread of the track's mean error over {TRACK_SEGMENTS} segments of its "
                   "view (C2.csv against the shaker)")
        else:
            sigma, how = {}, "none: C2.json gives no modes_sigma_hz and there is no C2.csv track"
        for mode in MODES:
            key = f"{mode}_err_hz"
            if m.get(key) is None:
                continue
            s = sigma.get(mode)
            rec.intervals[key] = how if s is not None else "none: too few track rows in this view"
            if s is not None:
                m[f"{key}_lo"], m[f"{key}_hi"] = m[key] - 1.96 * s, m[key] + 1.96 * s

    def figures(self, records, bases, best):
        return [Figure("fig13", "C2: instantaneous frequency per view (as the paper's Fig. 13, right)",
                       "C2 instantaneous frequency", figure_13(records, bases))]

    def team_plot(self, plotter, r):
        known = [b.get(self.name) for b in plotter.bases if b.has(self.name)]
        ref = next((k.track for k in known if k.track is not None), None)
        if r.series is None or ref is None:
            ref_modes = next((k.modes for k in known if k.modes), {})
            return plotter.modes_plot(MODES, [ref_modes.get(m, np.nan) for m in MODES],
                                      [r.submitted[f"{m}_hz"] for m in MODES], unit="Hz")
        groups = {view: (r.series["t_s"][r.series["view"] == view], r.series["f_hz"][r.series["view"] == view],
                         colour) for view, colour in VIEW_COLOURS.items()}
        v = ref["f_hz"]
        pad = 0.2 * float(v.max() - v.min()) + 0.5
        return plotter.points_plot(self.name, ref["t_s"], v, groups, ylim=(float(v.min()) - pad, float(v.max()) + pad),
                                   unit="Hz")


#: Consecutive segments of a view's track whose mean errors give a mode's uncertainty.
TRACK_SEGMENTS = 8


def track_sigma_hz(track: dict, shaker: dict, view: str, segments: int = TRACK_SEGMENTS) -> float | None:
    """The frequency scale's uncertainty of a solver in one view, from its own track, Hz.

    A mode is read on the solver's frequency scale at one moment; that scale's
    error at a moment is measured by the track's error against the shaker
    (``f_track - f_shaker`` at the track's times, the shaker interpolated),
    averaged over each of ``segments`` consecutive segments of the view's rows
    (each long enough to be nearly independent of the others). Their standard
    deviation is the returned sigma.

    Returns None when the view has fewer than ``4 * segments`` rows in the shaker's span.
    """
    t, f = track["t_s"], track["f_hz"]
    keep = (track["view"] == view) & (t >= shaker["t_s"][0]) & (t <= shaker["t_s"][-1])
    if keep.sum() < 4 * segments:
        return None
    err = f[keep] - np.interp(t[keep], shaker["t_s"], shaker["f_hz"])
    means = np.array([part.mean() for part in np.array_split(err, segments)])
    return float(np.std(means, ddof=1))


def figure_13(records, bases, best: int = 3) -> str | None:
    """Fig. 13 right: the best C2 teams' instantaneous frequency per view against the shaker; a data URI."""
    from harness.evaluate import ranked
    from harness.report import plt, png_data_uri

    teams = [r for r in ranked(records, "c2") if r.ok and r.series is not None][:best]
    known = [(b.name, b.get("c2")) for b in bases if b.has("c2")]
    tracks = [(name, k.track) for name, k in known if k.track is not None]
    if not teams or not tracks:
        return None
    fig, axes = plt.subplots(len(teams), 1, figsize=(10, 2.8 * len(teams)), squeeze=False, sharex=True)
    modes = next((k.modes for _, k in known if k.modes), None)
    for a, r in zip(axes[:, 0], teams):
        name, sh = tracks[0]
        a.plot(sh["t_s"], sh["f_hz"], color="k", lw=1.5, label=f"shaker ({name})")
        for view, colour in VIEW_COLOURS.items():
            m = r.series["view"] == view
            if m.any():
                a.plot(r.series["t_s"][m], r.series["f_hz"][m], ".", ms=2.5, color=colour, label=f"{view} view")
        if modes:
            for view, f in modes.items():
                a.axhline(f, color=VIEW_COLOURS.get(view, "0.5"), ls=":", lw=1)
        track_e = r.metric("track_e")
        a.set_title(f"{r.name}" + (f" (track E={100 * track_e:.3g} %)" if track_e is not None else ""), fontsize=10)
        a.set_ylabel("frequency (Hz)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best", markerscale=3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


CHALLENGE = C2()
