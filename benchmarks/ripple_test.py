"""The C1 marks model's ripple test: how often it takes a tape without ripple for a rippled one, and how often it
finds a real one, by mark count (``harness.references.tape.ripple_threshold``, ``docs/references.md``).

Usage::

    python benchmarks/ripple_test.py                       # 10 000 tapes a count without ripple, 2 000 with
    python benchmarks/ripple_test.py --tapes 2000 --marks 24 36
    python benchmarks/ripple_test.py --draws 250 --seed 21  # also the C1 property test's space at 5-9 dB

Each tape has 0.5 % random width errors and an odd mark (0.6 or 1.4 of a mark, alternately), its edge positions
exact (the marks model's decomposition alone, ``tape.decompose``); a rippled one has a 1 % once-per-turn speed
ripple of random phase added. Printed per mark count: the share of tapes without ripple whose statistic exceeds
the chi-square's 13.8 (p = 0.001 for a known error size) and the threshold in use, and the share of rippled
tapes found at each. ``--draws N`` then runs the whole C1 reference on N random tracks of the property test's
space (24/36/60 marks, 10-25 rev/s, 5-9 dB, 60 fps) and prints those over E = 1e-5, with their statistic.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from harness.references import c1, edges, scenarios, tape  # noqa: E402
from harness.synth import zebra  # noqa: E402

#: The chi-square's threshold for 2 degrees of freedom at p = 0.001, with the error size known.
CHI2_THRESHOLD = 13.8


def statistics(n_marks: int, n_tapes: int, ripple: float, rng: np.random.Generator) -> np.ndarray:
    """The ripple test's statistic on ``n_tapes`` tapes (``ripple``: the speed ripple's relative amplitude)."""
    qs = np.empty(n_tapes)
    for k in range(n_tapes):
        widths = zebra.mark_widths_rev(n_marks, odd_mark=k % n_marks, odd_ratio=(0.6, 1.4)[k % 2], jitter_std=0.005,
                                       rng=rng)
        e, _ = zebra.edge_angles_rev(widths)
        s = rng.integers(0, 2 * n_marks)  # the run starts at any edge
        e = np.concatenate((e, e + 1.0))[s:s + 2 * n_marks]
        e = e + ripple / (2 * np.pi) * np.sin(2 * np.pi * e + rng.uniform(0, 2 * np.pi))
        q = tape.decompose(e - e[0], n_marks, "auto").extra["ripple_chi2"]
        qs[k] = np.nan if q is None else q
    return qs


def property_draws(n: int, rng: np.random.Generator) -> None:
    """The whole C1 reference on ``n`` random tracks of the property test's space; those over 1e-5 printed."""
    refused = over = 0
    for _ in range(n):
        n_marks = int(rng.choice([24, 36, 60]))
        top = float(rng.uniform(10, 25)) * int(rng.choice([1, -1]))
        snr = float(rng.uniform(5.0, 9.0))
        seed = int(rng.integers(0, 1000))
        knots = ((0.0, 0.0), (0.3, 0.0), (1.3, top), (2.6, top), (3.0, 0.0), (3.3, 0.0))
        sc = scenarios.c1_scenario(knots=knots, n_marks=n_marks, odd_ratio=(0.6, 1.4)[seed % 2], odd_mark=seed % n_marks,
                                   jitter_std=0.005, f_fr_hz=60.0, snr_db=snr, seed=seed,
                                   polarity=int(rng.choice([1, -1])))
        try:
            r = c1.c1_reference(sc.samples, sc.rate_hz, sc.t_frames_s, sc.f_fr_hz, sc.audio_lag_s, sc.n_marks)
        except edges.NoEdges:
            refused += 1
            continue
        e = scenarios.e_score(r.ias_hz, sc.truth_ias_hz[np.searchsorted(sc.t_frames_s, r.t_s)])
        if e > 1e-5:
            over += 1
            g = r.geometry.extra
            print(f"  over 1e-5: {n_marks} marks, {top:+.1f} rev/s, {snr:.2f} dB, seed {seed}: E {e:.3g}, "
                  f"statistic {g['ripple_chi2']:.1f} (threshold {g['ripple_threshold']:.1f}), {g['model_used']}")
    print(f"{n} draws: {refused} refused under their floor, {over} over E = 1e-5")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--marks", type=int, nargs="+", default=[8, 12, 24, 36, 60])
    ap.add_argument("--tapes", type=int, default=10_000, help="tapes without ripple a count (a fifth with one)")
    ap.add_argument("--draws", type=int, default=0, help="random tracks of the C1 property test's space")
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(f"ripple test at p = {tape.RIPPLE_P:g}: {args.tapes} tapes a count without ripple, "
          f"{max(1, args.tapes // 5)} with a 1 % ripple")
    print(f"{'marks':>5} {'threshold':>9}  {'no ripple: >13.8':>16} {'> threshold':>11}  "
          f"{'1 % ripple: >13.8':>17} {'> threshold':>11}")
    for n in args.marks:
        thr = tape.ripple_threshold(n)
        null = statistics(n, args.tapes, 0.0, rng)
        rippled = statistics(n, max(1, args.tapes // 5), 0.01, rng)
        print(f"{n:>5} {thr:>9.2f}  {np.mean(null > CHI2_THRESHOLD):>16.2%} {np.mean(null > thr):>11.2%}  "
              f"{np.mean(rippled > CHI2_THRESHOLD):>17.2%} {np.mean(rippled > thr):>11.2%}")
    if args.draws:
        property_draws(args.draws, rng)
    return 0


if __name__ == "__main__":
    sys.exit(main())
