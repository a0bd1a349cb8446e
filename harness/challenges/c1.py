"""C1, hypnotic fan: the fan's instantaneous angular speed at the frame rate (paper, Sec. 3).

A solver writes ``C1.csv`` (``t,ias_hz``, one row per frame; the IAS in rev/s,
its sign ignored: the zebra tape has none; optionally a third column
``ias_sigma_hz``, its 1-sigma uncertainty), and may write ``C1.json`` (its
camera estimates: ``f_sh_hz``, ``scan_direction``, ``n_blades``, ``n_holes``;
its confidence: ``f_sh_sigma_hz``, ``expected_e``, ``expect_e_above_2pct``)
and ``C1_centre.csv`` (the rotation centre per frame). The score is the
paper's E (Sec. 3.5) against the reference IAS of the zebra tape (and a
synthetic contest's truth), with the RMS error, E over a 1 s close-up and the
lag that would minimise E; the side estimates are scored against a truth that
knows them, the confidence by its calibration (the share of frames within 2
sigma, the z-score of f_sh, whether the E flag was right).
Formats: ``docs/submission-format.md``; metrics: ``docs/scoring.md``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness import scoring
from harness.challenges._base import Challenge, Column, Figure, ms, num, pct, right, signed_pct
from harness.config import Key, key_named
from harness.conventions import SCAN_DIRECTIONS
from harness.errors import HarnessError
from harness.submissions import MAX_CSV_BYTES, Rejected, check_times, parse_csv, read_json_object, read_text

#: The C1 parameters a solver may report beside its IAS in ``C1.json``, scored where a truth knows them.
C1_SIDE_KEYS = ("f_sh_hz", "scan_direction", "n_blades", "n_holes")
#: What a solver may say of its own accuracy in ``C1.json``: the 1-sigma uncertainty of its f_sh (Hz), the E it
#: expects of itself (a fraction) and whether that E is above 2 % (Table 2's first band).
C1_CONFIDENCE_KEYS = ("f_sh_sigma_hz", "expected_e", "expect_e_above_2pct")
#: The E above which a solver should raise ``expect_e_above_2pct`` (:attr:`C1.breaking`'s limit too).
E_FLAG_LIMIT = 0.02
C1_FILE = "C1.csv"
C1_COLUMNS = ("t", "ias_hz")
#: ``C1.csv``'s header with the optional per-frame uncertainty of the IAS (rev/s, 1 sigma).
C1_SIGMA_COLUMNS = ("t", "ias_hz", "ias_sigma_hz")
#: Name of each C1 metric in a record -> key in :func:`harness.scoring.series_metrics`'s result.
C1_METRICS = {"e": "e", "rms_hz": "rms", "e_closeup": "e_closeup", "lag_s": "lag_s", "e_at_lag": "e_at_lag"}
#: Scores of the C1 side estimates of ``C1.json`` and ``C1_centre.csv`` (against a truth that gives them).
C1_ESTIMATE_METRICS = ("f_sh_rel_err", "direction_ok", "n_blades_ok", "n_holes_ok", "centre_rms_px")
#: Scores of the solver's own uncertainty (``ias_sigma_hz``, ``C1.json``'s confidence), null where not given.
C1_CALIBRATION_METRICS = ("ias_cover_2sigma", "f_sh_z", "e_flag_ok")


@dataclass
class C1Result:
    """What a team sends for C1.

    Attributes
    ----------
    t_s, ias_hz : ndarray
        ``C1.csv``: frame times (s, video clock) and the IAS as sent (rev/s; the scorer takes its magnitude).
    ias_sigma_hz : ndarray or None
        ``C1.csv``'s optional third column: the 1-sigma uncertainty of each row's IAS (rev/s, positive).
    claims : dict
        The valid claims of ``C1.json`` (any of :data:`C1_SIDE_KEYS` and :data:`C1_CONFIDENCE_KEYS`).
    centre : dict or None
        ``C1_centre.csv`` as ``{"t_s", "xy_px"}``.
    notes : list of str
        Why a claim or the centre track is not scored (never a rejection).
    """

    t_s: np.ndarray
    ias_hz: np.ndarray
    ias_sigma_hz: np.ndarray | None = None
    claims: dict = field(default_factory=dict)
    centre: dict | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class C1Known:
    """What a basis knows of C1.

    Attributes
    ----------
    t_s, ias_hz : ndarray
        Frame times and IAS (rev/s, unsigned), finite rows only.
    side : dict
        Besides the IAS, for scoring the solvers' side estimates: any of
        :data:`C1_SIDE_KEYS` and ``centre`` (``{"t_s", "xy_px"}``, the rotation
        centre per frame). A truth's (``C1_params.json``, ``C1_centre.csv``);
        empty for a reference.
    """

    t_s: np.ndarray
    ias_hz: np.ndarray
    side: dict = field(default_factory=dict)


def load_c1(path: Path, min_rows: int = 2) -> dict[str, np.ndarray | None]:
    """``C1.csv`` -> ``{"t_s", "ias_hz", "ias_sigma_hz"}`` (``ias_hz`` as sent: the scorer takes its magnitude).

    The header is ``t,ias_hz`` or, with the optional uncertainty, ``t,ias_hz,ias_sigma_hz``
    (a header of three fields is held to the latter); ``ias_sigma_hz`` is None without it,
    and each of its values must be a positive number. ``min_rows``: the scorer needs two
    rows to resample; the runner's check asks for one (the format), leaving how much of
    the video is covered to the scorer.
    """
    text = read_text(path, MAX_CSV_BYTES)
    first = text.lstrip("\ufeff").lstrip().split("\n", 1)[0]
    columns = C1_SIGMA_COLUMNS if first.count(",") == len(C1_SIGMA_COLUMNS) - 1 else C1_COLUMNS
    cols = parse_csv(text, columns, path.name)
    if cols["t"].size < min_rows:
        raise Rejected(f"{path.name}: one row", "write one row per video frame")
    check_times(cols["t"], path.name)
    sigma = cols.get("ias_sigma_hz")
    if sigma is not None and not np.all(sigma > 0):
        i = int(np.argmax(~(sigma > 0)))
        raise Rejected(f"{path.name}: row {i + 2}, column ias_sigma_hz: {sigma[i]:g} is not a positive number",
                       "write each frame's 1-sigma uncertainty of the IAS in rev/s (> 0), or leave the column out")
    return {"t_s": cols["t"], "ias_hz": cols["ias_hz"], "ias_sigma_hz": sigma}


def _claim(obj: dict, key: str):
    """A C1.json claim, checked: f_sh_hz and f_sh_sigma_hz positive numbers, expected_e a number >= 0,
    expect_e_above_2pct true or false, scan_direction rtl/ltr, counts whole numbers >= 0."""
    value = obj.get(key)
    if value is None:
        return None
    if key == "expect_e_above_2pct":
        if not isinstance(value, bool):
            raise Rejected(f"C1.json: {key} must be true or false, not {json.dumps(value)[:30]}")
        return value
    if key in ("f_sh_sigma_hz", "expected_e"):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or value < 0 or (key == "f_sh_sigma_hz" and value == 0):
            what = "a positive number (Hz)" if key == "f_sh_sigma_hz" else "a number >= 0 (a fraction)"
            raise Rejected(f"C1.json: {key} must be {what}, not {json.dumps(value)[:30]}")
        return float(value)
    if key == "scan_direction":
        if value not in SCAN_DIRECTIONS:
            raise Rejected(f"C1.json: scan_direction must be one of {', '.join(SCAN_DIRECTIONS)}, not "
                           f"{json.dumps(value)[:30]}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0 \
            or (key == "f_sh_hz" and value == 0) or (key != "f_sh_hz" and value != int(value)):
        what = "a positive number" if key == "f_sh_hz" else "a whole number >= 0"
        raise Rejected(f"C1.json: {key} must be {what}, not {json.dumps(value)[:30]}")
    return float(value) if key == "f_sh_hz" else int(value)


def read_c1_estimates(folder: Path) -> tuple[dict, dict | None, list[str]]:
    """A team's C1 side estimates: (claims of ``C1.json``, ``C1_centre.csv`` as ``{"t_s", "xy_px"}`` or None, notes).

    Both files are optional; a malformed claim or track is a note (it is not
    scored), never a rejection: the IAS is the challenge's answer. The centre
    track's header is ``t,x_px,y_px`` (what the baselines write) or ``t,x,y``.
    """
    claims: dict = {}
    centre = None
    notes: list[str] = []
    if (folder / "C1.json").is_file():
        try:
            obj = read_json_object(folder / "C1.json")
        except Rejected as exc:
            notes.append(f"{exc}: estimates not scored")
            obj = {}
        for key in (*C1_SIDE_KEYS, *C1_CONFIDENCE_KEYS):
            try:
                value = _claim(obj, key)
            except Rejected as exc:
                notes.append(f"{exc}: not scored")
                continue
            if value is not None:
                claims[key] = value
    path = folder / "C1_centre.csv"
    if path.is_file():
        try:
            text = read_text(path, MAX_CSV_BYTES)
            header = tuple(h.strip() for h in text.lstrip().split("\n", 1)[0].split(","))
            columns = ("t", "x", "y") if header == ("t", "x", "y") else ("t", "x_px", "y_px")
            cols = parse_csv(text, columns, path.name)
            check_times(cols["t"], path.name)
            if cols["t"].size < 2:
                raise Rejected(f"{path.name}: one row; one row per video frame is expected")
            centre = {"t_s": cols["t"], "xy_px": np.column_stack([cols[columns[1]], cols[columns[2]]])}
        except Rejected as exc:
            notes.append(f"{exc}: centre track not scored")
    return claims, centre, notes


def _side_known(folder: Path) -> dict:
    """The truth's C1 side parameters (``C1_params.json``) and centre track (``C1_centre.csv``), where present."""
    from harness.basis import read_json

    out: dict = {}
    path = folder / "C1_params.json"
    if path.is_file():
        params = read_json(path)
        out.update({k: params[k] for k in C1_SIDE_KEYS if params.get(k) is not None})
    path = folder / "C1_centre.csv"
    if path.is_file():
        import pandas as pd

        try:
            df = pd.read_csv(path)
            out["centre"] = {"t_s": df["t"].to_numpy(float), "xy_px": df[["x_px", "y_px"]].to_numpy(float)}
        except (OSError, ValueError, KeyError) as exc:
            raise HarnessError(f"cannot read the centre track ({exc})", path=path) from None
    return out


def _known(path: Path) -> C1Known | None:
    from harness.basis import read_series

    if not path.is_file():
        return None
    t_s, ias_hz = read_series(path, "ias_hz")
    return C1Known(t_s, np.abs(ias_hz))


def figure_8(records, bases, best: int = 8) -> str | None:
    """Fig. 8: the ``best`` C1 teams' IAS over the reference (and truth), whole video and close-up; a data URI."""
    from harness.evaluate import ranked
    from harness.report import plt, png_data_uri

    teams = [r for r in ranked(records, "c1") if r.ok][:best]
    curves = [(b.name, b.get("c1")) for b in bases if b.has("c1")]
    if not teams or not curves:
        return None
    window = teams[0].closeup
    fig, (ax, az) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [2, 1]})
    for a in (ax, az):
        for (name, known), style in zip(curves, ({"color": "k", "lw": 2.0}, {"color": "0.5", "lw": 1.2, "ls": "--"})):
            a.plot(known.t_s, known.ias_hz, label=name, zorder=3 if name == "reference" else 2, **style)
        for r in teams:
            value = r.metric("e")
            a.plot(r.series["t_s"], r.series["ias_hz"], lw=0.9,
                   label=f"{r.name} (E={100 * value:.3g} %)" if value is not None else r.name)
        a.set_xlabel("time (s)")
        a.grid(alpha=0.3)
    ax.set_ylabel("IAS (rev/s)")
    ax.set_title("C1: best IAS curves, whole video")
    if window:
        t0, d = window["start_s"], window["duration_s"]
        ax.axvspan(t0, t0 + d, color="0.85", zorder=0)
        az.set_xlim(t0, t0 + d)
        ref = curves[0][1]
        m = (ref.t_s >= t0) & (ref.t_s <= t0 + d)
        if m.any():
            lo, hi = ref.ias_hz[m].min(), ref.ias_hz[m].max()
            pad = 0.25 * (hi - lo) + 0.02 * abs(hi) + 1e-9
            az.set_ylim(lo - pad, hi + pad)
    az.set_title("close-up (1 s window)" if window and abs(window["duration_s"] - 1) < 1e-9 else "close-up")
    az.legend(fontsize=7, loc="best")
    fig.tight_layout()
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


def _calibration(result: C1Result, known: C1Known, m: dict) -> dict:
    """The calibration metrics (:data:`C1_CALIBRATION_METRICS`) of ``result`` against one basis.

    ``m``: :func:`harness.scoring.series_metrics` of the IAS against that basis
    (its ``values`` on the basis' frames, its ``e``). ``ias_cover_2sigma``: the share
    of those frames whose error lies within 2 ``ias_sigma_hz`` (resampled as the IAS
    is); ``f_sh_z``: the f_sh error over ``f_sh_sigma_hz`` (a basis that knows f_sh);
    ``e_flag_ok``: whether ``expect_e_above_2pct`` matches E > :data:`E_FLAG_LIMIT`.
    """
    claims, side = result.claims, known.side
    out = dict.fromkeys(C1_CALIBRATION_METRICS)
    if result.ias_sigma_hz is not None:
        sigma = scoring.resample_to_grid(result.t_s, result.ias_sigma_hz, known.t_s)
        out["ias_cover_2sigma"] = scoring.coverage(m["values"] - known.ias_hz, sigma, 2.0)
    if claims.get("f_sh_sigma_hz") is not None and claims.get("f_sh_hz") is not None \
            and side.get("f_sh_hz") is not None:
        out["f_sh_z"] = scoring.z_score(claims["f_sh_hz"], side["f_sh_hz"], claims["f_sh_sigma_hz"])
    if claims.get("expect_e_above_2pct") is not None:
        out["e_flag_ok"] = claims["expect_e_above_2pct"] == (m["e"] > E_FLAG_LIMIT)
    return out


def figure_calibration(records, bases, best: int = 8) -> str | None:
    """Each of the ``best`` C1 teams giving ``ias_sigma_hz``: its IAS error against the first basis over time,
    inside its own +/- 2 sigma band, with the share of frames within it; a data URI (None: no such team)."""
    from harness.evaluate import ranked
    from harness.report import plt, png_data_uri

    basis = next((b for b in bases if b.has("c1")), None)
    teams = [r for r in ranked(records, "c1") if r.ok and r.series and "ias_sigma_hz" in r.series][:best]
    if basis is None or not teams:
        return None
    known = basis.get("c1")
    fig, axes = plt.subplots(len(teams), 1, figsize=(10, 2.2 * len(teams)), squeeze=False, sharex=True)
    for a, r in zip(axes[:, 0], teams):
        t, band = r.series["t_s"], 2 * r.series["ias_sigma_hz"]
        inside = (t >= known.t_s[0]) & (t <= known.t_s[-1])
        err = r.series["ias_hz"][inside] - np.interp(t[inside], known.t_s, known.ias_hz)
        a.fill_between(t, -band, band, color="tab:blue", alpha=0.25, lw=0, label="+/- 2 sigma (the team's)")
        a.plot(t[inside], err, color="k", lw=0.8, label=f"error against {basis.name}")
        cover = r.metric("ias_cover_2sigma", basis.name)
        a.set_title(r.name + (f": {100 * cover:.3g} % of frames within 2 sigma" if cover is not None else ""),
                    fontsize=10)
        a.set_ylabel("rev/s")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


def _prefix(basis, bases) -> str:
    return f"against {basis.name}: " if len(bases) > 1 else ""


def reference_e_estimate(ias_hz: np.ndarray, meta: dict) -> float | None:
    """The expected E of a zebra-tape reference against the true IAS, from its own ``meta.json`` record.

    The reference's IAS is ``|u(t + T/2) - u(t - T/2)| / T`` (``T`` the frame
    period, ``u`` the tape's angle law through the edges), so an angle error of
    standard deviation ``s_u`` at each end gives an IAS error ``sqrt(2) s_u / T``.
    The angle error has two independent parts: the tape model's RMS residual
    (``geometry.fit_residual_rev``, rev), and the edges' timing jitter
    ``s_t = (noise / step) / rate`` (the step detector's noise over the step
    height, one audio sample's slope) times the IAS. Then

        E_ref = sum(2 (s_res^2 + ias^2 s_t^2) / T^2) / sum(ias^2).

    Returns None when the record lacks a part.
    """
    edges, geo = meta["edges"], meta["geometry"]
    rate, f_fr = float(meta["audio"]["rate_hz"]), float(meta["f_fr_hz"])
    step, noise, resid = edges.get("step_fs"), edges.get("noise_fs"), geo.get("fit_residual_rev")
    if None in (step, noise, resid) or not step > 0:
        return None
    s_t = float(noise) / float(step) / rate
    ias = np.asarray(ias_hz, dtype=float)
    var = 2 * (float(resid) ** 2 + ias ** 2 * s_t ** 2) * f_fr ** 2
    return float(np.sum(var) / np.sum(ias ** 2))


class C1(Challenge):
    """C1, hypnotic fan: IAS per frame, scored by E."""

    name = "c1"
    label = "C1"
    title = "C1 (hypnotic fan): IAS error score E"
    result_file = C1_FILE
    optional_files = ("C1.json", "C1_centre.csv")
    entry_files = (C1_FILE,)
    sort_metric = "e"
    case_metrics = ("e_vs_truth", "e_vs_reference", "e")
    metrics = (*C1_METRICS, *C1_ESTIMATE_METRICS, *C1_CALIBRATION_METRICS)
    interval_metrics = ("e", "rms_hz", "e_closeup")
    columns = (Column("e", "E %", pct), Column("rms_hz", "RMS rev/s", num(".3g")),
               Column("e_closeup", "E 1 s %", pct), Column("lag_s", "lag ms", ms),
               Column("e_at_lag", "E at lag %", pct))
    estimate_columns = (Column("f_sh_rel_err", "f_sh err %", signed_pct), Column("direction_ok", "direction", right),
                        Column("n_blades_ok", "blades", right), Column("n_holes_ok", "holes", right),
                        Column("centre_rms_px", "centre RMS px", num(".3g")),
                        Column("ias_cover_2sigma", "within 2 sigma %", pct), Column("f_sh_z", "f_sh z", num("+.2g")),
                        Column("e_flag_ok", "E > 2 % flag", right))
    submitted_keys = (*C1_SIDE_KEYS, *C1_CONFIDENCE_KEYS)
    summary_metric = ("e", "E")
    #: E of 2 %: the paper's first band of Table 2, the accuracy a usable IAS method reaches (Sec. 3.5).
    breaking = (("e", E_FLAG_LIMIT),)
    reference_files = ("C1_ias.csv",)
    truth_files = ("C1_frames.csv",)
    reference_column = "ias_hz"
    video_stem = "C1"
    synthesis_module = "harness.synth.c1"
    config_keys = (Key("zebra_marks", "integer", "marks on the zebra tape (the reference needs it, or `--marks`)",
                       lo=2, hi=10000),)
    table2_metric = "e"

    def load_result(self, folder: Path, present: set[str]) -> C1Result:
        series = load_c1(folder / C1_FILE)
        claims, centre, notes = read_c1_estimates(folder)
        return C1Result(series["t_s"], series["ias_hz"], series["ias_sigma_hz"], claims, centre, notes)

    def check_result(self, folder: Path) -> None:
        load_c1(folder / C1_FILE, min_rows=1)
        if (folder / "C1.json").exists():
            read_json_object(folder / "C1.json")

    def load_reference(self, folder: Path, contest) -> C1Known | None:
        return _known(folder / "C1_ias.csv")

    def load_truth(self, folder: Path) -> C1Known | None:
        known = _known(folder / "C1_frames.csv")
        if known is not None:
            known.side = _side_known(folder)
        return known

    def compute_reference(self, source, options, *, lag_ms, fps, spec=None, contest_toml=None, **common):
        from harness.references import outputs

        if options.marks is not None:
            key = key_named(self.config_keys, "zebra_marks")
            if not key.holds(options.marks):
                raise HarnessError(f"--marks must be a count of {key.lo:g} to {key.hi:g} marks, not {options.marks}",
                                   path=source, hint="give the marks on the zebra tape, e.g. --marks 36")
        marks = options.marks if options.marks is not None else (spec.zebra_marks if spec is not None else None)
        if marks is None:
            if spec is None:
                raise HarnessError("no marks count given", path=source, hint="give --marks 36")
            raise HarnessError("[c1] has no zebra_marks", path=contest_toml, hint="add zebra_marks = 36 or give --marks")
        return outputs.compute_c1(source, n_marks=marks, audio_lag_ms=lag_ms, fps=fps, marks_model=options.marks_model,
                                  interp=options.interp, still_gap_s=options.still_gap_s, **common)

    def reference_summary(self, meta):
        g = meta["geometry"]
        return (f"C1: {meta['frames']['written']} frames, {meta['edges']['count']} edges, {len(meta['runs'])} run(s), "
                f"odd mark ratio {g['odd_ratio']:.3f}, duty {g['duty']:.3f}, marks model {g['model']} "
                f"({g['model_used']})")

    def score(self, rec, result: C1Result, bases, options):
        usable = [b for b in bases if b.has(self.name)]
        if not usable:
            return rec.reject("not scored: no C1 reference or truth available")
        t, v = result.t_s, np.abs(result.ias_hz)
        first = usable[0].get(self.name)
        window = scoring.closeup_window(first.t_s, first.ias_hz, options.series.closeup_s,
                                        options.series.closeup_start_s)
        rec.closeup = {"start_s": window[0], "duration_s": window[1]}
        calibration = {}
        for basis in usable:
            known = basis.get(self.name)
            try:
                m = scoring.series_metrics(t, v, known.t_s, known.ias_hz, options.series, window)
            except scoring.CoverageError as exc:
                return rec.reject(f"C1.csv: {_prefix(basis, usable)}{exc}")
            rec.against[basis.name] = {name: m[key] for name, key in C1_METRICS.items()}
            rec.terms[basis.name] = {name: m["terms"][key] for name, key in C1_METRICS.items() if key in m["terms"]}
            calibration[basis.name] = _calibration(result, known, m)
        rec.series = {"t_s": t, "ias_hz": v}
        if result.ias_sigma_hz is not None:
            rec.series["ias_sigma_hz"] = result.ias_sigma_hz
        self._score_estimates(rec, result, usable)
        for name, values in calibration.items():
            rec.against[name].update(values)
        return rec

    def reference_share(self, bases):
        """E of the reference against the truth when there is one, else :func:`reference_e_estimate` of its meta.json."""
        ref = next((b for b in bases if b.name == "reference" and b.has(self.name)), None)
        truth = next((b for b in bases if b.name == "truth" and b.has(self.name)), None)
        if ref is None:
            return None
        r = ref.get(self.name)
        if truth is not None:
            t = truth.get(self.name)
            inside = (r.t_s >= t.t_s[0]) & (r.t_s <= t.t_s[-1])  # the reference's frames the truth spans
            if inside.sum() < 2:
                return None
            true_hz = np.interp(r.t_s[inside], t.t_s, t.ias_hz)
            w = scoring.trapezoid_weights(r.t_s[inside])
            return {"value": scoring.e_score(true_hz, r.ias_hz[inside], w),
                    "method": "the reference's E against the truth"}
        meta_path = Path(ref.source) / "meta.json" if ref.source else None
        if meta_path is None or not meta_path.is_file():
            return None
        from harness.basis import read_json

        meta = read_json(meta_path)
        c1_meta = meta.get("c1", meta)
        try:
            e = reference_e_estimate(r.ias_hz, c1_meta)
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            return None
        return None if e is None else {"value": e, "method": "estimated from the reference's edge timing noise and "
                                                            "tape-model residual (docs/references.md)"}

    def _score_estimates(self, rec, result: C1Result, bases) -> None:
        """Add the C1 estimate metrics (:data:`C1_ESTIMATE_METRICS`, null where not known) and the claims to ``rec``."""
        rec.submitted.update(result.claims)
        rec.notes.extend(result.notes)
        for basis in bases:
            side = basis.get(self.name).side
            m = dict.fromkeys(C1_ESTIMATE_METRICS)
            m.update(scoring.c1_estimate_metrics(result.claims, side))
            if result.centre is not None and side.get("centre") is not None:
                try:
                    m["centre_rms_px"] = scoring.centre_rms_px(result.centre["t_s"], result.centre["xy_px"],
                                                               side["centre"]["t_s"], side["centre"]["xy_px"])
                except scoring.CoverageError as exc:
                    rec.notes.append(f"C1_centre.csv not scored: {_prefix(basis, bases)}{exc}")
            rec.against[basis.name].update(m)

    def figures(self, records, bases, best):
        return [Figure("fig8", "C1: best IAS curves (as the paper's Fig. 8)", "C1 IAS curves",
                       figure_8(records, bases, best)),
                Figure("c1-calibration", "C1: IAS error against the solvers' own 2-sigma band",
                       "C1 calibration (teams giving ias_sigma_hz)", figure_calibration(records, bases, best))]

    def card_summary(self, r):
        value = r.metric("e")
        return "" if value is None else f"E={100 * value:.3g} %"

    def team_plot(self, plotter, r):
        ref = next((b.get(self.name) for b in plotter.bases if b.has(self.name)), None)
        if ref is None:
            return None
        return plotter.curve_plot(self.name, ref.t_s, ref.ias_hz, r.series["t_s"], r.series["ias_hz"],
                                  ylim=(0.0, 1.4 * float(ref.ias_hz.max())), unit="rev/s")


CHALLENGE = C1()
