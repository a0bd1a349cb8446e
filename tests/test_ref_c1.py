"""C1 reference IAS against the exact truth (mean speed over the frame period centred on t_j)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from harness.references import c1, scenarios, tape
from harness.references.tape import TapeMismatch
from harness.synth import zebra

# still, ramp up (negative speed) to 14 rev/s, hold, stop: 15 s, light enough for the test suite
KNOTS = ((0.0, 0.0), (1.0, 0.0), (4.0, -6.0), (6.0, -6.0), (9.0, -14.0), (12.0, -14.0), (14.0, 0.0), (15.0, 0.0))


def _run(sc, **kw):
    r = c1.c1_reference(sc.samples, sc.rate_hz, sc.t_frames_s, sc.f_fr_hz, sc.audio_lag_s, sc.n_marks, **kw)
    truth = sc.truth_ias_hz[np.searchsorted(sc.t_frames_s, r.t_s)]
    return r, scenarios.e_score(r.ias_hz, truth)


@pytest.fixture(scope="module")
def four():
    """The four tape/ripple scenarios of the issue."""
    cases = {
        "odd": dict(odd_ratio=0.6),
        "odd+ripple": dict(odd_ratio=0.6, ripple=0.01),
        "random": dict(odd_ratio=1.0, jitter_std=0.01),
        "random+ripple": dict(odd_ratio=1.0, jitter_std=0.01, ripple=0.01),
    }
    return {k: scenarios.c1_scenario(knots=KNOTS, seed=3, **v) for k, v in cases.items()}


def test_odd_mark_is_corrected_and_correction_matters(four):
    sc = four["odd"]
    r, e = _run(sc)
    assert e < 3e-8  # measured 4.6e-9
    _, e_none = _run(sc, marks_model="none")
    assert e_none > 100 * e and e_none > 1e-5
    assert abs(r.geometry.odd_ratio - 0.6) < 0.02
    assert abs(r.geometry.duty - 0.5) < 1e-3


def test_ripple_is_kept_by_the_default_and_erased_by_the_full_model(four):
    sc = four["odd+ripple"]
    r, e = _run(sc)
    assert r.geometry.extra["model_used"] == "hybrid"
    _, e_full = _run(sc, marks_model="full")
    assert e < 2e-7  # measured 2.2e-8
    assert e_full > 1e-5  # a once-per-revolution ripple is absorbed as mark widths
    assert e_full > 50 * e


def test_random_mark_errors(four):
    r, e = _run(four["random"])
    _, e_hybrid = _run(four["random"], marks_model="hybrid")
    _, e_none = _run(four["random"], marks_model="none")
    # no first harmonic beyond what the marks' own errors give: every width is corrected
    assert r.geometry.extra["model_used"] == "full"
    assert e < 3e-8 and e_hybrid < 1e-5 and e < e_hybrid < e_none  # measured 4.8e-9, 3.0e-6, 4.9e-6


def test_random_mark_errors_with_ripple(four):
    r, e = _run(four["random+ripple"])
    _, e_full = _run(four["random+ripple"], marks_model="full")
    _, e_none = _run(four["random+ripple"], marks_model="none")
    assert r.geometry.extra["model_used"] == "hybrid"  # the ripple stands out of the marks' errors: kept
    # measured 3.0e-6 (the tape's own first harmonic is kept as speed with the ripple), 2.9e-5, 4.9e-6
    assert e < 1e-5 and e < e_full and e < e_none


def _null_tape_statistics(n_marks: int, n_tapes: int, seed: int) -> np.ndarray:
    """The ripple test's statistic on tapes with 0.5 % width errors and an odd mark, no ripple, positions exact."""
    rng = np.random.default_rng(seed)
    qs = np.empty(n_tapes)
    for k in range(n_tapes):
        widths = zebra.mark_widths_rev(n_marks, odd_mark=k % n_marks, odd_ratio=(0.6, 1.4)[k % 2], jitter_std=0.005,
                                       rng=rng)
        psi, _ = zebra.edge_angles_rev(widths)
        qs[k] = tape.decompose(psi - psi[0], n_marks, "auto").extra["ripple_chi2"]
    return qs


@pytest.mark.parametrize("n_marks, n_tapes", [(24, 2500), (60, 1500)])
def test_the_ripple_test_mistakes_a_tape_for_ripple_at_its_stated_rate(n_marks, n_tapes):
    """The marks' error size is a MAD of the widths, not known, so the statistic is 2 F(2, nu), not a chi-square:
    the threshold from that law takes RIPPLE_P of the tapes without ripple for rippled ones, at every count (the
    chi-square's 13.8 takes 1.8 % of 24-mark tapes, 0.2 % of 60-mark ones here: docs/benchmarks.md)."""
    qs = _null_tape_statistics(n_marks, n_tapes, seed=n_marks)
    rate = np.mean(qs > tape.ripple_threshold(n_marks))
    assert 0.5 * tape.RIPPLE_P < rate < 1.5 * tape.RIPPLE_P, rate


def test_a_24_mark_tapes_own_first_harmonic_is_no_ripple_at_6_db():
    """A 24-mark track at 5.97 dB whose statistic (13.85) is near the chi-square's threshold: its tape's own first
    harmonic, taken for speed ripple, would stay in the IAS and take E over the bound."""
    sc = scenarios.c1_scenario(knots=((0.0, 0.0), (0.3, 0.0), (1.3, 17.0), (2.6, 17.0), (3.0, 0.0), (3.3, 0.0)),
                               n_marks=24, odd_ratio=0.6, odd_mark=0, jitter_std=0.005, f_fr_hz=60.0, snr_db=5.97,
                               seed=0)
    r, e = _run(sc)
    assert r.geometry.extra["ripple_chi2"] == pytest.approx(13.85, abs=0.1)
    assert r.geometry.extra["model_used"] == "full" and e <= 1e-5  # measured 2.4e-6


@pytest.mark.parametrize("n_marks, odd_ratio", [(2, 0.6), (3, 1.0)])
def test_a_tape_of_too_few_marks_for_the_ripple_test_is_corrected_whole(n_marks, odd_ratio):
    """2 or 3 marks leave the edge positions too few degrees of freedom to measure the marks' random errors:
    the first harmonic is not tested (no statistic; one from a zero scatter would be huge, or singular on a
    regular tape) and auto corrects every position."""
    sc = scenarios.c1_scenario(n_marks=n_marks, odd_ratio=odd_ratio, snr_db=30, seed=1)
    r, e = _run(sc)
    assert r.geometry.extra["ripple_chi2"] is None and r.geometry.extra["model_used"] == "full"
    assert e < 5e-5  # measured 3.1e-5 and 1.3e-6


def test_still_spans_are_zero_not_nan(four):
    sc = four["odd"]
    r, _ = _run(sc)
    assert np.all(np.isfinite(r.ias_hz))
    still = (r.t_s + sc.audio_lag_s < 0.9 + sc.audio_lag_s) | (r.t_s > 14.1)
    assert np.all(np.abs(r.ias_hz[still]) < 1e-9)


SHORT = ((0.0, 0.0), (0.5, 0.0), (2.0, 9.0), (3.5, 9.0), (4.5, 0.0), (5.0, 0.0))


@settings(max_examples=6, deadline=None)
@given(n_marks=st.sampled_from([24, 36, 60]), ratio=st.sampled_from([0.6, 0.8, 1.25, 1.4]),
       rate=st.sampled_from([44100.0, 48000.0]), polarity=st.sampled_from([1, -1]), stereo=st.booleans(),
       snr=st.floats(10, 50), lag=st.floats(-0.3, 0.4), sign=st.sampled_from([1, -1]), seed=st.integers(0, 999))
def test_unseen_signals(n_marks, ratio, rate, polarity, stereo, snr, lag, sign, seed):
    knots = tuple((t, sign * w) for t, w in SHORT)
    sc = scenarios.c1_scenario(knots=knots, n_marks=n_marks, odd_ratio=ratio, odd_mark=seed % n_marks, rate_hz=rate,
                               polarity=polarity, stereo=stereo, snr_db=snr, audio_lag_s=lag, ripple=0.005,
                               duration_s=5.0, seed=seed)
    r, e = _run(sc)
    assert np.all(np.isfinite(r.ias_hz)) and np.all(r.ias_hz >= 0)
    # 200 examples measured: E up to 1.6e-7 above 30 dB, 5.5e-7 from 10 to 30 dB (timing noise); the odd ratio
    # within 0.0093. The mark correction switched off (none) gave E >= 2.8e-5, the ripple erased (full) 9.2e-6.
    bound = 1e-6 if snr > 30 else 3e-6
    assert e < bound
    assert abs(r.geometry.odd_ratio - ratio) < 0.04
    assert _run(sc, marks_model="none")[1] > bound and _run(sc, marks_model="full")[1] > bound


@pytest.mark.parametrize("jitter", [0.0, 0.01])
def test_rotor_that_stops_and_restarts_the_other_way(jitter):
    knots = ((0.0, 0.0), (0.3, 0.0), (1.5, 8.0), (2.5, 8.0), (3.5, 0.0), (4.0, 0.0), (5.0, -6.0), (6.5, -6.0),
             (7.5, 0.0), (8.0, 0.0))
    sc = scenarios.c1_scenario(knots=knots, odd_ratio=1.3, jitter_std=jitter, seed=5)
    r, e = _run(sc, marks_model="full")
    assert len(r.runs) == 2
    # a tape with one odd mark reads the same both ways; random mark errors tell the direction
    assert r.runs[1]["direction_observable"] == bool(jitter)
    if jitter:
        assert r.runs[1]["reversed"]
    assert e < 1e-6


def test_marks_count_that_does_not_fit():
    sc = scenarios.c1_scenario(knots=SHORT, duration_s=5.0, odd_ratio=0.6)
    with pytest.raises(TapeMismatch, match="does not repeat every 70 edges but every 72.*suggest 36 marks"):
        _run(_with_marks(sc, 35))


@pytest.mark.parametrize("n_true, n_given, ratio, snr, ripple", [
    (36, 12, 0.6, 40, 0.0), (36, 24, 1.4, 10, 0.005), (36, 72, 0.7, 10, 0.005), (36, 72, 1.25, 40, 0.0),
    (24, 36, 0.6, 10, 0.005), (60, 36, 1.25, 10, 0.005)])
def test_a_wrong_marks_count_is_refused_with_the_count_the_data_suggest(n_true, n_given, ratio, snr, ripple):
    """A count off by a factor fits the edges as well (the IAS would be off by n_true / n_given): the odd mark
    repeats every 2 n_true edges, and only the right count has that period."""
    sc = scenarios.c1_scenario(knots=SHORT, duration_s=5.0, n_marks=n_true, odd_ratio=ratio, odd_mark=5,
                               snr_db=snr, ripple=ripple, seed=n_given)
    with pytest.raises(TapeMismatch, match=f"suggest {n_true} marks"):
        _run(_with_marks(sc, n_given))
    _, e = _run(sc)  # the right count, same track
    assert e < 1e-5


def test_a_wrong_marks_count_through_the_command(tmp_path, capsys):
    import soundfile as sf

    from harness import cli

    sc = scenarios.c1_scenario(knots=SHORT, duration_s=5.0, odd_ratio=0.7)
    sf.write(tmp_path / "c1.wav", sc.samples, int(sc.rate_hz))
    out = tmp_path / "out"
    rc = cli.main(["references", "c1", str(tmp_path / "c1.wav"), "--marks", "24", "--audio-lag-ms", "127",
                   "--fps", "30", "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and not out.exists()
    assert "\n" not in err and "c1.wav" in err and "suggest 36 marks" in err


def test_a_regular_tape_cannot_tell_its_count():
    """No odd mark, no mark errors, no ripple: every count fits (docs/references.md, Limits); the right one works."""
    from harness.references import edges, tape

    sc = scenarios.c1_scenario(knots=SHORT, duration_s=5.0, odd_ratio=1.0, snr_db=20)
    et = edges.detect_edges(sc.samples, sc.rate_hz)
    run = max(tape.split_runs(et.t_s, et.rising, 0.25), key=lambda r: r.n_edges)
    assert tape.pattern_period(run.t_s, 36) is None and tape.pattern_period(run.t_s, 24) is None
    _, e = _run(sc)
    assert e < 1e-6


def test_under_two_revolutions():
    sc = scenarios.c1_scenario(knots=((0.0, 0.0), (0.2, 0.0), (0.7, 2.0), (1.2, 0.0), (2.0, 0.0)), odd_ratio=0.6)
    with pytest.raises(TapeMismatch, match="under two revolutions"):
        _run(sc)


def test_a_run_that_starts_in_the_odd_marks_wide_stripe():
    """Before its first edge the rotor crossed less than that stripe: the odd mark's, 1.4 nominal spacings."""
    sc = scenarios.c1_scenario(knots=SHORT, n_marks=24, odd_ratio=1.4, odd_mark=429 % 24, polarity=-1, stereo=True,
                               snr_db=34.26, audio_lag_s=-0.27617, ripple=0.005, duration_s=5.0, seed=429)
    _, e = _run(sc)
    assert e < 2e-7  # measured 2.8e-8; 2.7e-6 with the nominal spacing as the limit


def _with_marks(sc, n):
    import dataclasses

    return dataclasses.replace(sc, n_marks=n)


def test_clicks_and_a_dropout_on_the_line():
    """Real recordings click and drop out: spurious edge pairs are removed, a dropout cuts and realigns the run."""
    import dataclasses

    sc = scenarios.c1_scenario(knots=KNOTS, odd_ratio=0.7, seed=8)
    x = sc.samples.copy()
    rate = sc.rate_hz
    for t_click in (5.0123, 10.5071):  # 0.1-ms clicks of full amplitude
        i = int(t_click * rate)
        x[i:i + 5] = -x[i:i + 5] if abs(x[i]) > 0.1 else 0.6
    i = int(7.3 * rate)
    x[i:i + int(0.004 * rate)] = 0.0  # a 4-ms dropout at 6 rev/s: several edges lost
    r, e = _run(dataclasses.replace(sc, samples=x))
    assert any(run["cut_at_dropout"][1] for run in r.runs)
    assert e < 1e-7  # the angle across the dropout is known from the tape: as good as a clean track
    # the default detector's window (0.45 of a stripe at 14 rev/s) averages the clicks away; a 0.15-ms one sees
    # them as edge pairs, which the tape's pattern removes
    from harness.references import edges

    et = edges.detect_edges(x, rate, step_window_s=1.5e-4)
    _, geo, _ = c1.angle_law(et, sc.n_marks)
    assert geo.extra["spurious_edges_removed"] >= 2


def _width_error_marks(est, truth):
    """Largest width error (in marks) after the best circular alignment, either way round (rev / marks)."""
    return min(np.max(np.abs(np.roll(t, s) - est)) * truth.size
               for t in (truth, truth[::-1]) for s in range(truth.size))


@pytest.mark.parametrize("ratio, jitter, ripple, snr, sign", [
    (0.6, 0.0, 0.0, 40, -1), (0.7, 0.003, 0.007, 40, -1), (1.4, 0.003, 0.0, 10, 1), (0.8, 0.0, 0.01, 20, 1)])
def test_mark_widths_keep_the_odd_mark_whole(ratio, jitter, ripple, snr, sign):
    """The widths pair stripes from the odd mark's first edge (whatever its parity) and match the tape's."""
    knots = tuple((t, sign * w) for t, w in KNOTS)
    sc = scenarios.c1_scenario(knots=knots, odd_ratio=ratio, jitter_std=jitter, ripple=ripple, snr_db=snr, seed=11)
    geo = _run(sc)[0].geometry
    w = geo.mark_widths_rev()
    assert w.size == 36 and w.sum() == pytest.approx(1.0)
    assert _width_error_marks(w, sc.widths_rev) < 0.005  # measured 0.0003 to 0.0036
    assert w[geo.odd_stripe // 2] == pytest.approx(sc.widths_rev.min() if ratio < 1 else sc.widths_rev.max(),
                                                    rel=0.01)
