"""TTL edge detection: sub-sample times through what a phone does to a TTL."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from harness.references.edges import NoEdges, detect_edges
from harness.references.scenarios import PiecewiseLinearSpeed
from harness.synth import phone, zebra

KNOTS = ((0.0, 0.0), (0.3, 0.0), (1.0, -4.0), (2.0, -14.0), (2.5, -14.0))


def _ttl(rate=48000.0, n_marks=36, ratio=0.6, duty=0.5):
    law = PiecewiseLinearSpeed(KNOTS)
    w = zebra.mark_widths_rev(n_marks, odd_mark=3, odd_ratio=ratio)
    return zebra.probe_ttl(law, w, int(2.5 * rate), rate, duty=duty, phase_rev=0.21)


def test_box_filtered_edges_are_exact():
    ttl, te = _ttl()
    e = detect_edges(ttl, 48000.0)
    assert e.t_s.size == te.size
    assert np.max(np.abs(e.t_s - te)) * 48000 < 1e-5


def test_phone_input_keeps_edges_to_a_small_fraction_of_a_sample():
    ttl, te = _ttl()
    x = phone.phone_input(ttl, 48000.0, rng=np.random.default_rng(1))
    e = detect_edges(x, 48000.0)
    assert e.t_s.size == te.size
    err = (e.t_s - te) * 48000
    # AC coupling shifts every edge alike (a constant, harmless); the scatter is what matters
    assert np.std(err) < 0.05 and abs(np.mean(err)) < 0.5


@settings(max_examples=8, deadline=None)
@given(rate=st.sampled_from([44100.0, 48000.0]), polarity=st.sampled_from([1, -1]), snr=st.floats(10, 60),
       stereo=st.booleans(), n_marks=st.sampled_from([24, 36, 60]), seed=st.integers(0, 2 ** 16))
def test_edges_survive_phone_noise_polarity_and_stereo(rate, polarity, snr, stereo, n_marks, seed):
    ttl, te = _ttl(rate, n_marks)
    rng = np.random.default_rng(seed)
    x = phone.phone_input(ttl, rate, rng=rng, snr_db=snr, polarity=polarity)
    if stereo:
        x = np.column_stack([0.02 * rng.standard_normal(x.size), x])
    e = detect_edges(x, rate)
    assert e.channel == (1 if stereo else 0)
    assert e.t_s.size == te.size
    assert np.sqrt(np.mean(((e.t_s - te) * rate) ** 2)) < 1.5
    assert np.all(e.rising[1:] != e.rising[:-1])  # a TTL's edges alternate


def test_silent_and_noise_only_tracks_have_no_edges():
    with pytest.raises(NoEdges, match="silent"):
        detect_edges(np.zeros(48000), 48000.0)
    with pytest.raises(NoEdges):
        detect_edges(0.1 * np.random.default_rng(0).standard_normal(48000), 48000.0)


def test_a_noisy_sample_at_the_tracks_end_is_no_edge():
    """Within a few samples of a track's end the step detector's boxes shrink to what is there, so a lone
    sample over half a step off its neighbours (3 times the noise here) makes a peak there: a stopped rotor
    then seemed to move on to the end. The edges are the TTL's, whatever that sample; a real edge 20 samples
    before the end is kept."""
    ttl, te = _ttl()
    x = np.concatenate([ttl, np.full(9600, ttl[-1])])      # the rotor stands still for the last 0.2 s
    x = x + np.random.default_rng(4).normal(0.0, 0.2, x.size)
    step, toward = np.ptp(ttl), np.sign(0.5 - ttl[-1])      # toward the other level: what an edge would be
    y = x.copy()
    y[-1] = ttl[-1] + toward * 0.6 * step
    e = detect_edges(y, 48000.0)
    assert e.t_s.size == te.size and abs(e.t_s[-1] - te[-1]) * 48000 < 5.0  # samples; 8 dB of noise
    y = x.copy()
    y[-20:] += toward * step                                # an edge, 20 samples before the end
    e = detect_edges(y, 48000.0)
    assert e.t_s.size == te.size + 1 and abs(e.t_s[-1] - (x.size - 20.5) / 48000.0) * 48000 < 5.0
