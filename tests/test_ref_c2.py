"""C2 shaker frequency and the automatic audio lag."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from harness.references import c1, lag, scenarios, shaker

KNOTS = ((0.0, 60.0), (2.0, 60.0), (3.0, 58.6), (6.0, 58.6), (7.5, 55.0), (10.0, 55.0))


def _rms(sc):
    r = shaker.c2_reference(sc.samples, sc.rate_hz, sc.t_frames_s, sc.f_fr_hz, sc.audio_lag_s)
    truth = sc.truth_f_hz[np.searchsorted(sc.t_frames_s, r.t_s)]
    return r, float(np.sqrt(np.mean((r.f_hz - truth) ** 2)))


def test_shaker_frequency_within_a_hundredth_of_a_hertz():
    r, rms = _rms(scenarios.c2_scenario(knots=KNOTS))
    assert rms < 0.005
    assert r.t_s.size >= 10 * 30 - 12


@settings(max_examples=5, deadline=None)
@given(rate=st.sampled_from([44100.0, 48000.0]), polarity=st.sampled_from([1, -1]), stereo=st.booleans(),
       lag_s=st.floats(-0.3, 0.4), seed=st.integers(0, 999))
def test_shaker_on_unseen_signals(rate, polarity, stereo, lag_s, seed):
    _, rms = _rms(scenarios.c2_scenario(knots=KNOTS, rate_hz=rate, polarity=polarity, stereo=stereo,
                                        audio_lag_s=lag_s, seed=seed))
    assert rms < 0.01


def test_shaker_at_10_db():
    _, rms = _rms(scenarios.c2_scenario(knots=KNOTS, snr_db=10))
    assert rms < 0.015  # measured 0.0094 (knots from the SNR, 4.9 frames); 0.029 with the clean track's 1.5


def test_aliased_frequency():
    assert np.allclose(shaker.aliased_hz([60.0, 58.6, 55.0, 44.0], 30.0), [0.0, 1.4, 5.0, 14.0])


def test_no_tone():
    with pytest.raises(shaker.NoTone):
        shaker.c2_reference(np.zeros(48000 * 2), 48000.0, np.arange(10) / 30, 30.0, 0.0)
    noise = np.random.default_rng(0).standard_normal(48000 * 3)
    with pytest.raises(shaker.NoTone):
        shaker.c2_reference(noise, 48000.0, np.arange(10) / 30, 30.0, 0.0)


def test_auto_lag_finds_the_lag_of_solver_outputs():
    knots = ((0.0, 0.0), (0.5, 0.0), (2.0, -6.0), (4.0, -6.0), (6.0, -12.0), (8.0, -12.0), (9.5, 0.0), (10.0, 0.0))
    sc = scenarios.c1_scenario(knots=knots, audio_lag_s=0.127)
    law, _, _ = c1.angle_law(c1._edges.detect_edges(sc.samples, sc.rate_hz), 36)
    span = (0.0, (len(sc.samples) - 1) / sc.rate_hz)

    def reference(t, lag_s):
        ok = c1.usable_frames(t, lag_s, span)
        out = np.full(t.shape, np.nan)
        out[ok] = c1._ias.frame_ias_hz(law, t[ok], sc.f_fr_hz, lag_s)
        return out

    rng = np.random.default_rng(2)
    cands = [(sc.t_frames_s, sc.truth_ias_hz * (1 + 0.01 * rng.standard_normal(sc.t_frames_s.size)))
             for _ in range(2)]
    est = lag.estimate_lag(reference, cands)
    assert abs(est.lag_s - 0.127) < 0.003
    assert 0 < est.sigma_s < 0.01
    assert not est.at_search_edge


def _refused(samples, rate_hz=48000.0):
    with pytest.raises(shaker.NoTone) as info:
        shaker.c2_reference(samples, rate_hz, np.arange(60) / 30, 30.0, 0.127)
    return str(info.value)


@pytest.mark.parametrize("knots", [
    ((0.0, 0.0), (0.5, 0.0), (2.0, -6.0), (4.0, -6.0), (6.0, -12.0), (8.0, -12.0), (9.5, 0.0), (10.0, 0.0)),
    ((0.0, -3.0), (3.0, -6.0), (6.0, -12.0), (8.0, -4.0)),  # turning throughout: no still gap to give it away
])
def test_a_ttl_square_wave_at_varying_speed_is_not_a_sine(knots):
    sc = scenarios.c1_scenario(knots=knots)
    assert "harmonics" in _refused(sc.samples)


def test_white_noise_is_not_a_sine():
    for seed in range(3):
        assert "irregular" in _refused(np.random.default_rng(seed).standard_normal(48000 * 3))


def test_a_chirp_leaving_the_band_pass_is_refused():
    from scipy.signal import chirp

    t = np.arange(3 * 48000) / 48000
    x = chirp(t, 20.0, 3.0, 2000.0, method="logarithmic") + 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    assert "outside the band-pass" in _refused(x)


def test_a_tone_that_drops_out_is_refused():
    sc = scenarios.c2_scenario(knots=KNOTS)
    x = sc.samples.copy()
    x[4 * 48000:4 * 48000 + 1440] = 0.0  # 30 ms of silence: cycles lost (10 ms, the band-pass rings through)
    assert "no zero crossing" in _refused(x)


def test_a_slightly_faster_sweep_is_still_a_sine():
    from scipy.signal import chirp

    t = np.arange(3 * 48000) / 48000
    r = shaker.c2_reference(chirp(t, 50.0, 3.0, 70.0), 48000.0, np.arange(80) / 30, 30.0, 0.0)
    assert np.all(np.abs(r.f_hz - (50.0 + 20.0 / 3.0 * r.t_s)) < 0.05)


def test_the_legit_sine_passes_the_checks_with_room():
    for kw in ({"snr_db": 10}, {"rate_hz": 44100.0}, {"polarity": -1}, {"stereo": True},
               {"clip": 0.5, "gain": 1.0}):  # soft-clipped twice as hard as the phone input: harmonics 16 %
        sc = scenarios.c2_scenario(knots=KNOTS, **kw)
        tone = shaker.find_tone(sc.samples, sc.rate_hz, sc.f_fr_hz)
        x, _ = shaker._pick_channel(sc.samples)
        assert shaker.harmonic_ratio(x, sc.rate_hz, tone.t_cross_s, tone.phase_law) < 0.2, kw
        assert tone.reference(sc.t_frames_s, sc.audio_lag_s).f_hz.size > 250


def _c2_tone_and_truth():
    sc = scenarios.c2_scenario(knots=KNOTS, seed=1)
    return shaker.find_tone(sc.samples, sc.rate_hz, sc.f_fr_hz), sc


def test_the_exact_truth_is_not_a_zero_uncertainty():
    tone, sc = _c2_tone_and_truth()
    est = lag.estimate_lag(tone.frame_f_hz, [(sc.t_frames_s, sc.truth_f_hz)])
    p = est.per_candidate[0]
    assert p["sigma_gauss_newton_s"] < 0.5e-3  # the statistic alone: the reference's error is all it sees
    assert est.sigma_s == pytest.approx(0.5e-3) == est.floor_s  # half the 1-ms fine step
    assert abs(est.lag_s - 0.127) < 2e-3 and est.usable  # 0.85 ms: the phone input's AC coupling delays the sweep


def test_combining_outputs_does_not_go_below_the_floor():
    tone, sc = _c2_tone_and_truth()
    est = lag.estimate_lag(tone.frame_f_hz, [(sc.t_frames_s, sc.truth_f_hz)] * 4)
    assert est.sigma_s == pytest.approx(est.floor_s)


def test_a_minimum_on_the_search_edge_is_not_usable():
    tone, sc = _c2_tone_and_truth()
    est = lag.estimate_lag(tone.frame_f_hz, [(sc.t_frames_s, sc.truth_f_hz)], search_s=0.05)  # the lag is 127 ms
    assert est.at_search_edge and not est.usable


def test_an_uncertain_lag_is_not_usable():
    tone, sc = _c2_tone_and_truth()
    rng = np.random.default_rng(0)
    noisy = sc.truth_f_hz * (1 + 0.05 * rng.standard_normal(sc.truth_f_hz.size))  # 3 Hz of noise on a 5-Hz sweep
    est = lag.estimate_lag(tone.frame_f_hz, [(sc.t_frames_s, noisy)])
    assert est.sigma_s > lag.MAX_SIGMA_S and not est.usable


def test_an_output_without_frames_in_common_gives_no_lag():
    tone, sc = _c2_tone_and_truth()
    est = lag.estimate_lag(tone.frame_f_hz, [(sc.t_frames_s + 100.0, sc.truth_f_hz)])
    assert not np.isfinite(est.sigma_s) and not est.usable
