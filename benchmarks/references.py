"""Benchmark of the C1 reference against simpler estimates and two PyPI peers, on the same synthetic signals.

Run::

    python benchmarks/references.py [--no-aac] [--no-peers] [--figure docs/figures/references_benchmark.png]

Scenarios (40 s, SURVISHNO-like speed profile: still, set points and ramps to
-14 rev/s, stop; 36 marks; phone input 20 Hz AC coupling, soft clip, 40 dB
SNR; 48 kHz AAC 128 kb/s; 127 ms lag): a tape with one odd mark (ratio 0.6) or
with 1 % random errors on every mark, each without and with a 1 %
once-per-revolution speed ripple. E is scored against the exact truth (mean
speed over the frame period centred on each frame time).

Methods:

- ``harness``: :func:`harness.references.c1.c1_reference` (default ``auto`` marks model), and its
  ``hybrid``, ``odd``, ``full`` and ``none`` models;
- ``plain``: uniform marks, rising-edge zero crossings by a sign test with linear interpolation, angle
  interpolated linearly (the paper's reference, Sec. 3.5);
- ``bladesight``: ``bladesight.ias.calculate_ias`` (Bayesian geometry compensation, Diamond et al. 2016)
  on the harness's rising-edge times;
- ``rota-order``: ``rota.tacho_to_rpm`` on the soundtrack, ``ppr = 36``.

``--noise`` adds the noisy-soundtrack tables: E (C1) and RMS error (C2) per SNR from 40 dB down to the
floor (white noise over the full band, PCM), on the 36-mark tape at 14 rev/s (30 fps) and on a 60-mark
spliced tape with 0.5 % pitch jitter at up to 25 rev/s (60 fps), next to the same peers and to the
harness's previous settings (a 0.15-ms step detector and the constant gate step/noise >= 5 on the
detector's robust spread; a phase knot every 1.5 frames for C2).

The peers are optional: installed by this script into the running interpreter
(``pip install bladesight rota-order``) if missing, never by the harness. If
one cannot be installed or imported, the benchmark says so and carries on.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from harness.references import c1, edges, scenarios, shaker

SCENARIOS = {
    "odd mark": dict(odd_ratio=0.6),
    "odd mark + ripple": dict(odd_ratio=0.6, ripple=0.01),
    "random marks": dict(odd_ratio=1.0, jitter_std=0.01),
    "random marks + ripple": dict(odd_ratio=1.0, jitter_std=0.01, ripple=0.01),
}


def _peer(module: str, package: str, install: bool):
    try:
        return importlib.import_module(module), None
    except ImportError:
        if not install:
            return None, "not installed"
    p = subprocess.run([sys.executable, "-m", "pip", "install", "-q", package], capture_output=True, text=True)
    if p.returncode != 0:
        return None, f"pip install {package} failed: {p.stderr.strip().splitlines()[-1] if p.stderr else '?'}"
    try:
        return importlib.import_module(module), None
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return None, f"import failed after install: {exc}"


def _frames_from_angle(t_knots, theta, sc):
    """Frame IAS from an angle law sampled at increasing times (linear interpolation), and the frames covered.

    A frame is covered when its window lies inside the law's span; peers are scored on the frames they cover.
    """
    tau = sc.t_frames_s + sc.audio_lag_s
    half = 0.5 / sc.f_fr_hz
    ias = np.abs(np.interp(tau + half, t_knots, theta) - np.interp(tau - half, t_knots, theta)) * sc.f_fr_hz
    covered = (tau - half >= t_knots[0]) & (tau + half <= t_knots[-1])
    return ias, covered


def sign_test(x, sc):
    """Uniform marks, rising crossings of the median by a bare sign test (linear interpolation), linear law."""
    x = np.asarray(x, float).reshape(len(x), -1)[:, 0]
    y = x - np.median(x)
    k = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    t = (k + y[k] / (y[k] - y[k + 1])) / sc.rate_hz
    return _frames_from_angle(t, np.arange(t.size) / sc.n_marks, sc)


def plain(rising_t, sc):
    """Uniform marks on good edges: the harness's rising edges, 1/N rev apart, angle interpolated linearly."""
    return _frames_from_angle(rising_t, np.arange(rising_t.size) / sc.n_marks, sc)


def bladesight_ias(bs_ias, rising_t, sc):
    """bladesight's calculate_ias on rising-edge times; angle from its compensated sections."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        df = bs_ias.calculate_ias(rising_t, N=sc.n_marks, M=10)
    df = df.to_pandas() if hasattr(df, "to_pandas") else df
    start = df["section_start_time"].to_numpy()
    end = df["section_end_time"].to_numpy()
    omega = df["Omega"].to_numpy()  # rad/s over each section
    order = np.argsort(start)
    start, end, omega = start[order], end[order], omega[order]
    # angle at section boundaries: integrate the per-section mean speed
    theta = np.concatenate(([0.0], np.cumsum(omega * (end - start)))) / (2 * np.pi)
    return _frames_from_angle(np.concatenate((start[:1], end)), theta, sc)


def rota_ias(rota, x, sc):
    """rota-order's tacho_to_rpm on a 1-kHz grid, integrated to the frame means."""
    x = np.asarray(x, float).reshape(len(x), -1)[:, 0]
    dur = len(x) / sc.rate_hz
    grid = np.arange(0.0, dur, 1e-3)
    rpm = rota.tacho_to_rpm(x, sc.rate_hz, ppr=sc.n_marks, t_out=grid)
    theta = np.concatenate(([0.0], np.cumsum(0.5 * (rpm[1:] + rpm[:-1]) * np.diff(grid)))) / 60.0
    return _frames_from_angle(grid, theta, sc)


def _score(values_covered, sc, harness_ias):
    """E of a method on the frames it covers, the harness's E on the same frames, and the coverage."""
    v, cov = values_covered
    e = scenarios.e_score(v[cov], sc.truth_ias_hz[cov])
    return e, scenarios.e_score(harness_ias[cov], sc.truth_ias_hz[cov]), float(cov.mean())


def _cell(r) -> str:
    e, e_ours, cov, dt = r
    extra = "" if cov == 1.0 else f" [{e_ours:.1e}; {cov:.0%}]"
    return f"{e:.2e}{extra} ({dt:.2f} s)"


#: The 60-mark tape's profile: the SURVISHNO-like one scaled to 25 rev/s.
FAST_KNOTS = tuple((t, w * 25.0 / 14.0) for t, w in scenarios.SURVISHNO_LIKE_KNOTS)
NOISE_SNRS_DB = (40.0, 20.0, 10.0, 8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0, -1.0)


def previous_gate(x, rate_hz):
    """The previous acceptance test: step over the robust spread of a 0.15-ms step detector, at least 5."""
    x = edges.pick_channel(x)[0]
    cs = np.concatenate(([0.0], np.cumsum(x)))
    d = edges.step_detector(cs, max(2, int(round(1.5e-4 * rate_hz))))
    peak = edges.step_peaks(d)
    spread = 1.4826 * np.median(np.abs(d - np.median(d))) + 1e-12
    return bool(peak.size >= 2 and np.median(np.abs(d[peak])) >= 5.0 * spread)


def _c1_noise_rows(label, kw, bs, rota):
    rows = []
    for snr_db in NOISE_SNRS_DB:
        sc = scenarios.c1_scenario(seed=1, snr_db=snr_db, **kw)
        x = sc.samples
        row = [label, f"{snr_db:g}"]
        t_a = time.perf_counter()
        try:
            r = c1.c1_reference(x, sc.rate_hz, sc.t_frames_s, sc.f_fr_hz, sc.audio_lag_s, sc.n_marks)
        except (edges.NoEdges, c1._tape.TapeMismatch) as exc:
            floor = str(exc).split("floor of ")[1].split(" dB")[0] if "floor of" in str(exc) else "?"
            rows.append(row + [f"refused (floor {floor} dB)", f"{time.perf_counter() - t_a:.2f}"] + ["-"] * 5)
            if len(rows) >= 2 and rows[-2][2].startswith("refused"):
                break
            continue
        dt = time.perf_counter() - t_a
        ours = r.ias_hz
        row += [f"**{scenarios.e_score(ours, sc.truth_ias_hz[np.searchsorted(sc.t_frames_s, r.t_s)]):.2e}**"
                f" ({r.edges.snr_db:.1f}; {r.edges.floor_snr_db:.1f})", f"{dt:.2f}"]
        row.append("taken" if previous_gate(x, sc.rate_hz) else "refused")
        if r.t_s.size != sc.t_frames_s.size:  # peers are scored on the harness's frames
            ours = np.interp(sc.t_frames_s, r.t_s, r.ias_hz)
        rising = r.edges.t_s[r.edges.rising]
        row.append(f"{_score(plain(rising, sc), sc, ours)[0]:.2e}")
        row.append(f"{_score(sign_test(x, sc), sc, ours)[0]:.2e}")
        for peer, fn in ((bs, lambda: bladesight_ias(bs, rising, sc)), (rota, lambda: rota_ias(rota, x, sc))):
            if peer is None:
                row.append("-")
                continue
            try:
                row.append(f"{_score(fn(), sc, ours)[0]:.2e}")
            except Exception as exc:  # a peer's failure is reported, not fatal
                row.append(f"failed ({type(exc).__name__})")
        rows.append(row)
    return rows


def _c2_noise_rows():
    rows = []
    for snr_db in NOISE_SNRS_DB:
        sc = scenarios.c2_scenario(snr_db=snr_db, seed=1)
        row = [f"{snr_db:g}"]
        for knots in (None, 1.5):
            t_a = time.perf_counter()
            try:
                tone = shaker.find_tone(sc.samples, sc.rate_hz, sc.f_fr_hz, phase_knot_frames=knots)
                r = tone.reference(sc.t_frames_s, sc.audio_lag_s)
            except shaker.NoTone as exc:
                floor = str(exc).split("floor of ")[1].split(" dB")[0] if "floor of" in str(exc) else "?"
                row += [f"refused (floor {floor} dB)", f"{time.perf_counter() - t_a:.2f}"]
                continue
            err = r.f_hz - sc.truth_f_hz[np.searchsorted(sc.t_frames_s, r.t_s)]
            extra = f" (knot {tone.knot_s * sc.f_fr_hz:.1f} fr; {tone.snr_db:.1f})" if knots is None else ""
            row += [f"{np.sqrt(np.mean(err ** 2)):.4f}{extra}", f"{time.perf_counter() - t_a:.2f}"]
        rows.append(row)
        if row[1].startswith("refused") and len(rows) >= 2 and rows[-2][1].startswith("refused"):
            break
    return rows


def noise_tables(bs, rota) -> None:
    """Print the noisy-soundtrack tables (``--noise``)."""
    from tabulate import tabulate

    print()
    print("C2 RMS frequency error (Hz) vs exact truth on noisy PCM soundtracks (40-s sweep)")
    print(tabulate(_c2_noise_rows(), headers=["SNR (dB)", "harness (knots from the SNR)", "time (s)",
                                              "knot every 1.5 frames", "time (s)"], tablefmt="github"), flush=True)
    rows = _c1_noise_rows("36 marks, 14 rev/s, 30 fps", dict(odd_ratio=0.6), bs, rota)
    rows += _c1_noise_rows("60 marks spliced, 0.5 % jitter, 25 rev/s, 60 fps",
                           dict(n_marks=60, odd_ratio=0.6, jitter_std=0.005, knots=FAST_KNOTS, f_fr_hz=60.0),
                           bs, rota)
    print()
    print("C1 reference E vs exact truth on noisy PCM soundtracks (40 s); harness cell: E (measured SNR; floor)")
    print(tabulate(rows, headers=["tape", "SNR (dB)", "harness", "time (s)", "previous gate", "plain",
                                  "sign test", "bladesight", "rota-order"], tablefmt="github"), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-aac", action="store_true", help="skip the AAC round trip (PCM soundtrack)")
    ap.add_argument("--no-peers", action="store_true", help="do not install missing peers")
    ap.add_argument("--figure", default="docs/figures/references_benchmark.png")
    ap.add_argument("--noise", action="store_true", help="add the noisy-soundtrack tables (SNR down to the floor)")
    ap.add_argument("--noise-only", action="store_true", help="only the noisy-soundtrack tables")
    args = ap.parse_args(argv)
    from tabulate import tabulate

    bs, bs_why = _peer("bladesight.ias", "bladesight", not args.no_peers)
    rota, rota_why = _peer("rota.speed", "rota-order", not args.no_peers)
    for name, why in (("bladesight", bs_why), ("rota-order", rota_why)):
        if why:
            print(f"# {name}: skipped ({why})")
    if args.noise_only:
        noise_tables(bs, rota)
        return 0
    methods = ["harness (auto)", "harness hybrid", "harness odd", "harness full", "harness none", "plain", "sign test",
               "bladesight", "rota-order"]
    rows, errs = [], {}
    first_call = {}
    for name, kw in SCENARIOS.items():
        sc = scenarios.c1_scenario(seed=0, **kw)
        x, t0 = sc.samples, 0.0
        if not args.no_aac:
            with tempfile.TemporaryDirectory() as d:
                x, t0 = scenarios.aac_round_trip(sc.samples, int(sc.rate_hz), Path(d) / "c1.m4a")
        res = {}
        for model in ("auto", "hybrid", "odd", "full", "none"):
            t_a = time.perf_counter()
            r = c1.c1_reference(x, sc.rate_hz, sc.t_frames_s, sc.f_fr_hz, sc.audio_lag_s, sc.n_marks, t0_s=t0,
                                marks_model=model)
            dt = time.perf_counter() - t_a
            key = "harness (auto)" if model == "auto" else f"harness {model}"
            assert np.array_equal(r.t_s, sc.t_frames_s)
            e = scenarios.e_score(r.ias_hz, sc.truth_ias_hz)
            res[key] = (e, e, 1.0, dt)
            if model == "auto":
                ours = r.ias_hz
        et = edges.detect_edges(x, sc.rate_hz, t0_s=t0)
        rising = et.t_s[et.rising]
        t_a = time.perf_counter()
        res["plain"] = (*_score(plain(rising, sc), sc, ours), time.perf_counter() - t_a)
        t_a = time.perf_counter()
        res["sign test"] = (*_score(sign_test(x, sc), sc, ours), time.perf_counter() - t_a)
        if bs is not None:
            try:
                if "bladesight" not in first_call:
                    t_a = time.perf_counter()
                    bladesight_ias(bs, rising[:2000], sc)
                    first_call["bladesight"] = time.perf_counter() - t_a
                t_a = time.perf_counter()
                v = bladesight_ias(bs, rising, sc)
                res["bladesight"] = (*_score(v, sc, ours), time.perf_counter() - t_a)
            except Exception as exc:  # a peer's failure is reported, not fatal
                print(f"# bladesight failed on {name}: {type(exc).__name__}: {exc}")
        if rota is not None:
            try:
                t_a = time.perf_counter()
                v = rota_ias(rota, x, sc)
                res["rota-order"] = (*_score(v, sc, ours), time.perf_counter() - t_a)
            except Exception as exc:
                print(f"# rota-order failed on {name}: {type(exc).__name__}: {exc}")
        errs[name] = res
        rows.append([name] + [_cell(res[m]) if m in res else "-" for m in methods])
    print("cell: E on the frames the method covers [harness auto's E on the same frames; coverage] (time)")
    print(f"C1 reference E vs exact truth ({'AAC 128 kb/s' if not args.no_aac else 'PCM'}), time per 40-s track")
    print(tabulate(rows, headers=["scenario"] + methods, tablefmt="github"))
    if first_call:
        print(f"bladesight first call (numba compilation, 2000 edges): {first_call['bladesight']:.1f} s")
    c2_rows = []
    for label, kw in (("40 dB", {}), ("10 dB", {"snr_db": 10.0}), ("44.1 kHz stereo inverted", {
            "rate_hz": 44100.0, "stereo": True, "polarity": -1})):
        sc2 = scenarios.c2_scenario(**kw)
        for codec in ("PCM", "AAC"):
            if codec == "AAC" and args.no_aac:
                continue
            y, t0 = sc2.samples, 0.0
            if codec == "AAC":
                with tempfile.TemporaryDirectory() as d:
                    y, t0 = scenarios.aac_round_trip(sc2.samples, int(sc2.rate_hz), Path(d) / "c2.m4a")
            t_a = time.perf_counter()
            r2 = shaker.c2_reference(y, sc2.rate_hz, sc2.t_frames_s, sc2.f_fr_hz, sc2.audio_lag_s, t0_s=t0)
            dt = time.perf_counter() - t_a
            err = r2.f_hz - sc2.truth_f_hz[np.searchsorted(sc2.t_frames_s, r2.t_s)]
            c2_rows.append([label, codec, f"{np.sqrt(np.mean(err ** 2)):.4f}", f"{np.max(np.abs(err)):.3f}",
                            f"{r2.t_s.size}/{sc2.t_frames_s.size}", f"{dt:.2f}"])
    print()
    print("C2 shaker frequency vs exact truth (40-s sweep 60 -> 58.6 -> 55 -> 57 Hz)")
    print(tabulate(c2_rows, headers=["signal", "codec", "RMS error (Hz)", "max error (Hz)", "frames", "time (s)"],
                   tablefmt="github"))
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(9, 4))
        shown = [m for m in methods if any(m in errs[s] for s in errs)]
        w = 0.8 / len(shown)
        for i, m in enumerate(shown):
            vals = [errs[s][m][0] if m in errs[s] else np.nan for s in errs]
            ax.bar(np.arange(len(errs)) + (i - len(shown) / 2 + 0.5) * w, vals, width=w, label=m)
        ax.set_yscale("log")
        ax.set_xticks(np.arange(len(errs)), list(errs), fontsize=8)
        ax.set_ylabel("E vs exact truth")
        ax.axhline(1e-5, color="k", ls="--", lw=0.8)
        ax.axhline(1e-6, color="k", ls=":", lw=0.8)
        ax.set_ylim(top=1e6)
        ax.legend(fontsize=7, ncol=5, loc="upper center")
        ax.set_title("C1 reference from a 40-s AAC soundtrack: error by scenario and method")
        fig.tight_layout()
        Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.figure, dpi=110)
        print(f"figure: {args.figure}")
    if args.noise:
        noise_tables(bs, rota)
    return 0


if __name__ == "__main__":
    sys.exit(main())
