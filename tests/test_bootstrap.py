"""The moving-block bootstrap (harness.bootstrap): known answers, coverage against a plain bootstrap, properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter

from harness import bootstrap as bs

F_FR = 30.0
#: The demo video: the survishno2019 preset's 40.5 s at 30 fps.
DEMO_FRAMES = int(40.5 * F_FR)


def ar1(rng: np.random.Generator, series: int, n: int, phi: float, sigma: float = 1.0) -> np.ndarray:
    """``series`` stationary AR(1) series of ``n`` values, ``x_t = phi x_(t-1) + e_t``, ``e ~ N(0, sigma^2)``."""
    e = rng.normal(0.0, sigma, size=(series, n))
    e[:, 0] /= np.sqrt(1 - phi ** 2)  # the first value from the stationary law
    return lfilter([1.0], [1.0, -phi], e, axis=1)


def scored(rng, errors: np.ndarray, samples: int = 1000) -> np.ndarray:
    """E of each row of ``errors`` (against a reference of 1 everywhere) in each block resample."""
    num = errors ** 2
    block = bs.block_frames(num, 1 / F_FR)
    return bs.ratio(bs.block_counts(num.shape[1], block, samples, rng), num, np.ones(num.shape[1]))


def test_identical_teams_are_tied_in_the_same_group():
    rng = np.random.default_rng(0)
    err = 0.01 * ar1(rng, 1, DEMO_FRAMES, 0.6)
    samples = scored(rng, np.vstack([err, err, 1.5 * err]))
    p = bs.p_better(samples)
    assert p[0, 1] == 0.5 and p[1, 0] == 0.5
    g = bs.groups(np.array([0, 1, 2]), p)
    assert g[0] == g[1] == 1 and g[2] == 2
    r = bs.rank_summary(bs.ranks(samples))
    assert r["median"][0] == r["median"][1] == 1.5


def test_an_error_scaled_by_one_and_a_half_is_separated_on_the_demo_video():
    rng = np.random.default_rng(1)
    err = 0.01 * ar1(rng, 2, DEMO_FRAMES, 0.8)  # two teams' own errors, independent, correlated in time
    samples = scored(rng, np.vstack([err[0], 1.5 * err[1]]))
    p = bs.p_better(samples)
    assert p[0, 1] > 0.99
    assert list(bs.groups(np.array([0, 1]), p)) == [1, 2]


def test_the_block_interval_covers_the_true_e_and_a_plain_bootstrap_does_not():
    """400 AR(1) error series (phi 0.5 at 30 fps, 1800 frames) of known E = sigma^2 / (1 - phi^2)."""
    rng = np.random.default_rng(2019)
    phi, sigma, n, trials = 0.5, 0.01, 1800, 400
    err = ar1(rng, trials, n, phi, sigma)
    true_e = sigma ** 2 / (1 - phi ** 2)
    num, den = err ** 2, np.ones(n)
    block = bs.block_frames(num, 1 / F_FR)
    assert block == 30  # the one-second floor: phi = 0.5 forgets in a few frames

    def coverage(b: int) -> float:
        lo, hi = bs.percentile_interval(bs.ratio(bs.block_counts(n, b, 1000, rng), num, den))
        return float(np.mean((lo <= true_e) & (true_e <= hi)))

    assert 0.92 <= coverage(block) <= 0.98
    assert coverage(1) < 0.91  # frames taken as independent: too narrow


def test_the_block_length_follows_the_autocorrelation():
    rng = np.random.default_rng(3)
    white, slow = rng.normal(size=(1, 4000)), ar1(rng, 1, 4000, 0.95)
    lw, ls = bs.optimal_block_length(white)[0], bs.optimal_block_length(slow)[0]
    assert lw < 3 < 10 < ls
    assert bs.block_frames(slow, 1 / F_FR) > bs.block_frames(white, 1 / F_FR) == 30
    assert bs.block_frames(slow, 1 / F_FR) <= 400  # at most a tenth of the frames


@settings(max_examples=30, deadline=None)
@given(n=st.integers(2, 300), block=st.integers(1, 400), seed=st.integers(0, 2 ** 32 - 1))
def test_block_counts_draw_n_frames_in_runs(n, block, seed):
    counts = bs.block_counts(n, block, 7, np.random.default_rng(seed))
    assert counts.shape == (7, n)
    assert np.all(counts.sum(axis=1) == n) and np.all(counts >= 0)
    assert np.all(counts == np.round(counts))


def test_block_counts_are_the_same_for_the_same_seed():
    a = bs.block_counts(100, 10, 5, np.random.default_rng(bs.DEFAULT_SEED))
    b = bs.block_counts(100, 10, 5, np.random.default_rng(bs.DEFAULT_SEED))
    c = bs.block_counts(100, 10, 5, np.random.default_rng(bs.DEFAULT_SEED + 1))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_ratio_of_all_ones_counts_is_the_point_estimate():
    rng = np.random.default_rng(4)
    num, den = rng.random((3, 50)), rng.random(50) + 0.1
    out = bs.ratio(np.ones((2, 50)), num, den)
    assert out == pytest.approx(np.tile(num.sum(axis=1) / den.sum(), (2, 1)))


def test_p_better_is_antisymmetric_with_half_on_the_diagonal():
    rng = np.random.default_rng(5)
    samples = rng.random((200, 6))
    samples[:, 4] = samples[:, 3]
    p = bs.p_better(samples)
    assert np.allclose(p + p.T, 1.0) and np.all(np.diag(p) == 0.5) and p[3, 4] == 0.5


def test_rank_frequencies_sum_to_one_per_team_and_per_rank():
    rng = np.random.default_rng(6)
    r = bs.rank_summary(bs.ranks(rng.random((300, 5)) + np.arange(5) * 0.1))
    assert np.allclose(r["frequency"].sum(axis=1), 1) and np.allclose(r["frequency"].sum(axis=0), 1)
    assert np.all(np.diff(r["median"]) >= 0)
    assert np.all(r["interval"][0] <= r["median"]) and np.all(r["median"] <= r["interval"][1])


def test_band_counts_spread():
    samples = np.array([[0.01, 0.05, 0.2], [0.01, 0.015, 0.2], [0.03, 0.05, 0.6]])
    out = bs.band_counts(samples, np.array([0.02, 0.1, 0.5]))
    assert list(out["median"]) == [1, 1, 1, 0]
    assert list(out["interval"][0]) == [0, 0, 0, 0] and list(out["interval"][1]) == [2, 2, 1, 1]


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.lists(st.sampled_from([0.0, 1.0, 2.5, -1.0, np.inf, -np.inf, np.nan]), min_size=1,
                                max_size=7), min_size=1, max_size=5).filter(lambda v: len({len(r) for r in v}) == 1),
       axis=st.sampled_from([0, 1, -1]))
def test_average_ranks_are_scipys_rankdata(values, axis):
    """Ties (and infinities) share their mean rank; a slice with a NaN is NaN, as ``scipy.stats.rankdata`` has it."""
    from scipy.stats import rankdata

    x = np.array(values)
    np.testing.assert_array_equal(bs.average_ranks(x, axis=axis), rankdata(x, axis=axis))
