"""The zebra tape model: exact edge times and the box-filtered TTL."""

import numpy as np
from hypothesis import given, settings, strategies as st

from harness.synth import zebra


def _law(speed_hz, t_on_s=0.2):
    return lambda t: speed_hz * np.maximum(np.asarray(t) - t_on_s, 0.0)


@settings(max_examples=25, deadline=None)
@given(n_marks=st.integers(4, 72), ratio=st.floats(0.4, 1.6), speed=st.floats(-14, 14).filter(lambda v: abs(v) > 0.5))
def test_constant_speed_edges_are_exact(n_marks, ratio, speed):
    widths = zebra.mark_widths_rev(n_marks, odd_mark=1, odd_ratio=ratio)
    assert np.isclose(widths.sum(), 1.0)
    edges, _ = zebra.edge_angles_rev(widths)
    t, idx = zebra.crossing_times_s(_law(speed), 0.0, 1.0, edges)
    # at constant speed the angle at each crossing is the crossed edge's position (mod 1)
    theta = _law(speed)(t)
    err = ((theta - edges[idx]) + 0.5) % 1.0 - 0.5
    assert np.max(np.abs(err)) < 1e-9
    assert len(t) == int(abs(speed) * 0.8 * 2 * n_marks) or abs(len(t) - abs(speed) * 0.8 * 2 * n_marks) <= 2


def test_box_filtered_ttl_keeps_subsample_edge_time():
    rate = 48000.0
    edge = 0.01 + 0.37 / rate  # between two samples
    x = zebra.render_steps(np.array([edge]), np.array([1.0]), 0.0, 1000, rate)
    k = int(np.floor(edge * rate + 0.5))
    # the straddling sample holds the fraction of its period after the edge
    assert np.isclose(x[k], (k + 0.5) - edge * rate)
    assert np.isclose(x[k - 1], 0.0) and np.isclose(x[k + 1], 1.0)
    # area is conserved: sum of samples = time high * rate
    assert np.isclose(x.sum(), (1000 - 0.5) - edge * rate)


def test_still_rotor_gives_constant_level():
    widths = zebra.mark_widths_rev(36)
    ttl, times = zebra.probe_ttl(lambda t: np.zeros_like(np.asarray(t, dtype=float)), widths, 4800, 48000.0)
    assert times.size == 0
    assert np.allclose(ttl, ttl[0])
