"""Known answers of the metrics (harness.scoring): E, RMS, resampling, close-up window, lag diagnostic, modes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness import scoring

T = 1 / 30.0
t = np.arange(300) * T


def profile(t):
    return 8.0 + 4.0 * np.sin(np.pi * t / 10.0) ** 2 + 0.4 * np.sin(2 * np.pi * 1.7 * t)


REF = profile(t)
W = scoring.trapezoid_weights(t)


def e_of(cand, ref=REF, grid=t):
    return scoring.series_metrics(grid, cand, grid, ref, scoring.SeriesOptions(max_lag_s=0))["e"]


def test_a_candidate_equal_to_the_reference_scores_zero():
    assert e_of(REF.copy()) == 0.0
    assert scoring.rms_error(REF, REF, W) == 0.0


def test_a_one_percent_scale_error_gives_1e_4():
    assert abs(e_of(1.01 * REF) - 1e-4) < 1e-9


@settings(max_examples=40, deadline=None)
@given(k=st.floats(0.2, 3.0), seed=st.integers(0, 10_000))
def test_e_of_a_scaled_candidate_is_k_minus_1_squared(k, seed):
    ref = np.random.default_rng(seed).uniform(0.5, 20.0, 50)
    grid = np.arange(50) * T
    assert scoring.e_score(ref, k * ref, scoring.trapezoid_weights(grid)) == pytest.approx((k - 1) ** 2, rel=1e-9,
                                                                                        abs=1e-15)


@settings(max_examples=40, deadline=None)
@given(c=st.floats(1e-3, 1e3), t0=st.floats(-100, 100), seed=st.integers(0, 10_000))
def test_e_is_invariant_to_units_and_time_origin(c, t0, seed):
    rng = np.random.default_rng(seed)
    ref, cand = rng.uniform(1, 10, 40), rng.uniform(1, 10, 40)
    grid = np.arange(40) * T
    e = scoring.e_score(ref, cand, scoring.trapezoid_weights(grid))
    assert scoring.e_score(c * ref, c * cand, scoring.trapezoid_weights(grid + t0)) == pytest.approx(e, rel=1e-9)


def test_a_pure_delay_on_a_ramp_gives_its_analytic_e():
    # ref(t) = a + b t on [0, D]; a candidate delayed by d is ref(t - d) = ref(t) - b d.
    a, b, d = 5.0, 0.8, 0.1
    grid = np.arange(301) * T
    D = grid[-1]
    ref = a + b * grid
    cand = a + b * (grid - d)
    numerator = (b * d) ** 2 * D
    denominator = ((a + b * D) ** 3 - a ** 3) / (3 * b)
    # the trapezoid rule overestimates the integral of ref^2 by D T^2 (2 b^2) / 12
    denominator_trapezoid = denominator + D * T ** 2 * b ** 2 / 6
    assert e_of(cand, ref, grid) == pytest.approx(numerator / denominator_trapezoid, rel=1e-12)
    assert e_of(cand, ref, grid) == pytest.approx(numerator / denominator, rel=1e-5)


@settings(max_examples=15, deadline=None)
@given(delay=st.floats(-0.28, 0.28))
def test_the_lag_diagnostic_recovers_a_delay_applied_on_purpose(delay):
    m = scoring.series_metrics(t, profile(t - delay), t, REF)
    assert m["lag_s"] == pytest.approx(delay, abs=5e-4)
    # what is left is the linear interpolation's error at a sub-frame shift
    assert m["e_at_lag"] < 1e-6


def test_the_lag_diagnostic_is_zero_for_an_undelayed_candidate_and_reports_its_e():
    noisy = REF + np.random.default_rng(0).normal(0, 0.1, REF.size)
    m = scoring.series_metrics(t, noisy, t, REF)
    assert abs(m["lag_s"]) < 0.02
    assert m["e_at_lag"] <= m["e"] * 1.05


def test_resampling_interpolates_a_candidate_given_at_mid_frame_times():
    line = lambda x: 3.0 + 2.0 * x  # noqa: E731  linear interpolation is exact on a line
    tc = t + T / 2
    out = scoring.resample_to_grid(tc, line(tc), t)
    # frame 0 is half a frame before the candidate's first time: it takes the end value
    assert out[0] == pytest.approx(line(tc[0]))
    np.testing.assert_allclose(out[1:], line(t[1:]), rtol=1e-12)


def test_resampling_a_candidate_at_twice_the_frame_rate():
    tc = np.arange(600) / 60.0
    out = scoring.resample_to_grid(tc, 2 * tc, t)
    np.testing.assert_allclose(out, 2 * t, rtol=1e-12)


def test_candidate_times_equal_to_frame_times_are_used_as_they_are():
    jitter = t + 1e-6  # CSV rounding
    np.testing.assert_array_equal(scoring.resample_to_grid(jitter, REF, t), REF)


def test_a_candidate_missing_more_than_a_frame_at_the_end_is_rejected_with_the_span():
    with pytest.raises(scoring.CoverageError, match=r"missing 8\.000-9\.967 s"):
        scoring.resample_to_grid(t[:241], REF[:241], t)
    with pytest.raises(scoring.CoverageError, match=r"missing 0\.000-0\.067 s"):
        scoring.resample_to_grid(t[2:], REF[2:], t)
    # one frame short is tolerated: the end value is held
    assert scoring.resample_to_grid(t[:-1], REF[:-1], t)[-1] == REF[-2]


def test_a_gap_of_more_than_one_and_a_half_frames_is_rejected():
    keep = np.ones(t.size, bool)
    keep[100:102] = False
    with pytest.raises(scoring.CoverageError, match=r"gap of 0\.100 s .* t=3\.300 s and t=3\.400 s"):
        scoring.resample_to_grid(t[keep], REF[keep], t)
    keep = np.ones(t.size, bool)
    keep[100] = False  # a step of two frames still rejects (> 1.5)
    with pytest.raises(scoring.CoverageError):
        scoring.resample_to_grid(t[keep], REF[keep], t)


def test_a_hole_in_the_reference_grid_carries_no_weight():
    grid = np.concatenate([t[:100], t[150:]])
    w = scoring.trapezoid_weights(grid)
    assert w.sum() == pytest.approx(t[99] - t[0] + t[-1] - t[150])
    assert np.all(w >= 0)


def test_the_close_up_window_is_centred_on_the_highest_reference_value_and_clipped():
    start, dur = scoring.closeup_window(t, REF, 1.0)
    assert dur == 1.0
    assert start == pytest.approx(t[np.argmax(REF)] - 0.5)
    assert scoring.closeup_window(t, t, 1.0) == (pytest.approx(t[-1] - 1.0), 1.0)  # max at the end: clipped
    assert scoring.closeup_window(t, REF, 2.0, start_s=-5.0) == (0.0, 2.0)


def test_the_close_up_e_counts_only_the_window():
    cand = REF.copy()
    start, dur = scoring.closeup_window(t, REF, 1.0)
    cand[t < start - 0.1] *= 2  # an error outside the window
    m = scoring.series_metrics(t, cand, t, REF, scoring.SeriesOptions(max_lag_s=0))
    assert m["e_closeup"] == 0.0 and m["e"] > 0.1


def test_mode_metrics():
    m = scoring.mode_metrics({"direct": 59.0, "shadow": 54.0}, {"direct": 58.6, "shadow": 55.0})
    assert m["direct_err_hz"] == pytest.approx(0.4)
    assert m["shadow_rel_err"] == pytest.approx(-1 / 55)
    assert m["mean_rel_mode_err"] == pytest.approx((0.4 / 58.6 + 1 / 55) / 2)


@settings(max_examples=25, deadline=None)
@given(delay=st.floats(-0.29, 0.29), seed=st.integers(0, 1000))
def test_the_lag_search_finds_the_global_minimum_of_a_brute_force_scan(delay, seed):
    wobbly = lambda x: profile(x) + 0.3 * np.sin(2 * np.pi * 7.1 * x)  # noqa: E731  E(lag) with local minima
    cand = wobbly(t - delay) + np.random.default_rng(seed).normal(0, 0.05, t.size)
    lag, e = scoring.best_lag(t, cand, t, wobbly(t))
    brute = scoring.e_versus_lag(t, cand, t, wobbly(t), np.arange(-600, 601) * 0.0005, 0.3)
    assert e <= brute.min() * (1 + 1e-9)


def test_a_close_up_window_where_the_reference_is_zero_gives_no_close_up_e():
    ref = np.where(t < 2, 0.0, REF)  # the fan at rest for 2 s
    m = scoring.series_metrics(t, ref, t, ref, scoring.SeriesOptions(closeup_start_s=0.0))
    assert m["e"] == 0.0 and m["e_closeup"] is None


def test_c1_estimates_against_known_truth():
    truth = {"f_sh_hz": 4000.0, "scan_direction": "rtl", "n_blades": 10, "n_holes": 6}
    m = scoring.c1_estimate_metrics({"f_sh_hz": 4100.0, "scan_direction": "ltr", "n_blades": 10, "n_holes": 5}, truth)
    assert m == {"f_sh_rel_err": pytest.approx(0.025), "direction_ok": False, "n_blades_ok": True,
                 "n_holes_ok": False}
    assert scoring.c1_estimate_metrics({}, truth) == dict.fromkeys(m)         # nothing claimed: blank
    assert scoring.c1_estimate_metrics({"n_blades": 10}, {})["n_blades_ok"] is None  # nothing known: blank


def test_centre_rms_of_a_constant_offset_and_of_a_circle():
    xy = np.column_stack([64 + 0.1 * np.sin(t), 107 + 0 * t])
    assert scoring.centre_rms_px(t, xy + [3.0, 4.0], t, xy) == pytest.approx(5.0)  # a 3-4-5 offset
    phi = 2 * np.pi * t
    circle = xy + 2.0 * np.column_stack([np.cos(phi), np.sin(phi)])
    assert scoring.centre_rms_px(t, circle, t, xy) == pytest.approx(2.0)
    half = t + T / 2  # mid-frame times, shifted half a frame: interpolated, within the edge tolerance
    assert scoring.centre_rms_px(half, xy + [0.0, 1.0], t, xy) == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(scoring.CoverageError):
        scoring.centre_rms_px(t[:100], xy[:100], t, xy)
