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
    assert rms < 0.1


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
