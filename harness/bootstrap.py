"""The uncertainty of scores and of rankings: a moving-block bootstrap over frames, as pure numpy functions.

A score such as E is a ratio of sums over the frames of one grid,
``E = sum(num) / sum(den)`` (``num = w (cand - ref)^2``, ``den = w ref^2``), and
a frame's error is strongly correlated with its neighbours'. So the frames are
resampled in **blocks** of consecutive frames (Kuensch's moving-block
bootstrap), one set of resamples shared by every team so that the comparisons
between teams are paired. A resample is a vector of **counts** (how many times
each frame is drawn), and every team's resampled score is then one matrix
product: ``E_b = (C @ num) / (C @ den)`` for counts ``C`` (samples x frames).

From the resampled scores (samples x teams): percentile intervals, each
team's rank distribution, the pairwise ``P(E_A < E_B)``, and the groups of
teams that cannot be told apart (``docs/scoring.md``, "Uncertainty").
Everything here is deterministic given a ``numpy.random.Generator``.

References
----------
H. R. Kuensch, "The jackknife and the bootstrap for general stationary observations",
Ann. Statist. 17 (1989) 1217-1241.
D. N. Politis and H. White, "Automatic block-length selection for the dependent bootstrap",
Econometric Reviews 23 (2004) 53-70, with the correction of A. Patton, D. N. Politis and H. White (2009).
M. Wiesenfarth et al., "Methods and open-source toolkit for analyzing and visualizing challenge
results", Scientific Reports 11 (2021) 2369 (challengeR: bootstrap ranks, blob plots, significance maps).
"""

from __future__ import annotations

import numpy as np

#: Confidence level of every interval and of the groups.
LEVEL = 0.95
#: Bootstrap samples unless told.
DEFAULT_SAMPLES = 1000
#: The seed of the bootstrap unless told: the same numbers on every run.
DEFAULT_SEED = 20190101
#: Shortest block, s: an error is never taken as independent over less than a second.
MIN_BLOCK_S = 1.0
#: Longest block, as a fraction of the frames: enough blocks remain to resample.
MAX_BLOCK_FRACTION = 0.1


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """The sample autocorrelation of each row of ``x`` at lags ``0..max_lag`` (FFT, biased estimator).

    Parameters
    ----------
    x : ndarray, shape (m, n)
        ``m`` series of ``n`` values.
    max_lag : int

    Returns
    -------
    ndarray, shape (m, max_lag + 1)
        1 at lag 0; 0 for a constant series.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    n = x.shape[1]
    x = x - x.mean(axis=1, keepdims=True)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.fft.rfft(x, size, axis=1)
    acov = np.fft.irfft(spec * np.conj(spec), size, axis=1)[:, :max_lag + 1] / n
    var = acov[:, :1]
    return np.divide(acov, var, out=np.zeros_like(acov), where=var > 0)


def optimal_block_length(x: np.ndarray) -> np.ndarray:
    """Politis and White's automatic block length of the moving-block bootstrap of the mean, per row of ``x``.

    ``L = (2 G^2 / D)^(1/3) n^(1/3)`` with ``G = sum lambda(k/M) |k| R(k)``,
    ``D = 4/3 (sum lambda(k/M) R(k))^2``, ``R`` the autocovariance, ``lambda``
    the flat-top window (1 to 1/2, then linear to 0 at 1) and ``M = 2 m``, ``m``
    the first lag after which ``K_N = max(5, sqrt(log10 n))`` autocorrelations
    in a row are below ``2 sqrt(log10(n) / n)``.

    Parameters
    ----------
    x : ndarray, shape (m, n)
        The series whose mean is bootstrapped (for E: the per-frame terms ``w (cand - ref)^2``).

    Returns
    -------
    ndarray, shape (m,)
        Block lengths in frames (float, >= 1); 1 for a series without correlation.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    n = x.shape[1]
    k_n = max(5, int(np.ceil(np.sqrt(np.log10(n)))))
    max_lag = min(n - 1, max(int(np.ceil(np.sqrt(n))) + k_n, 2 * k_n) * 2)
    rho = autocorrelation(x, max_lag)
    small = np.abs(rho[:, 1:]) < 2 * np.sqrt(np.log10(n) / n)  # lags 1..max_lag
    # run[j]: lags j+1 .. j+k_n all small
    c = np.concatenate([np.zeros((x.shape[0], 1)), np.cumsum(small, axis=1)], axis=1)
    run = (c[:, k_n:] - c[:, :-k_n]) == k_n
    m_hat = np.where(run.any(axis=1), np.argmax(run, axis=1), max_lag // 2)
    big_m = np.minimum(2 * np.maximum(m_hat, 1), max_lag)
    var = x.var(axis=1)
    acov = rho * var[:, None]
    k = np.arange(max_lag + 1)
    t = k[None, :] / big_m[:, None]
    lam = np.clip(2 * (1 - t), 0, 1)
    g = 2 * np.sum(lam[:, 1:] * k[1:] * acov[:, 1:], axis=1)
    g0 = acov[:, 0] + 2 * np.sum(lam[:, 1:] * acov[:, 1:], axis=1)
    d = 4.0 / 3.0 * g0 ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        length = np.cbrt(2 * g * g / d) * np.cbrt(n)
    return np.where(np.isfinite(length), np.maximum(length, 1.0), 1.0)


def block_frames(terms: np.ndarray, period_s: float, min_block_s: float = MIN_BLOCK_S) -> int:
    """The one block length (frames) of the bootstrap shared by the teams of ``terms``.

    The median over the teams of :func:`optimal_block_length`, at most
    :data:`MAX_BLOCK_FRACTION` of the frames, but never less than
    ``min_block_s`` (in frames of ``period_s``; on a video shorter than ten
    seconds the floor wins) nor more than half the frames.

    Parameters
    ----------
    terms : ndarray, shape (teams, frames)
        Each team's per-frame error terms.
    period_s : float
        Frame period, s.
    """
    terms = np.atleast_2d(terms)
    n = terms.shape[1]
    auto = float(np.median(optimal_block_length(terms))) if terms.shape[0] else 1.0
    floor = min_block_s / period_s if period_s > 0 else 1.0
    block = max(min(auto, MAX_BLOCK_FRACTION * n), floor)
    return int(max(1, min(np.ceil(block - 1e-3), n // 2)))  # 1e-3: a period a hair under 1/30 s


def block_counts(n: int, block: int, samples: int, rng: np.random.Generator) -> np.ndarray:
    """Moving-block bootstrap resamples of ``n`` frames, as counts.

    Each resample joins ``ceil(n / block)`` blocks of ``block`` consecutive
    frames whose starts are uniform in ``0 .. n - block``, the last block cut
    so that the resample has ``n`` frames. ``block = 1`` is the plain (iid)
    bootstrap.

    Returns
    -------
    ndarray, shape (samples, n), float
        How many times each frame is drawn in each resample; each row sums to ``n``.
    """
    block = int(min(max(block, 1), n))
    k = -(-n // block)
    lengths = np.full(k, block)
    lengths[-1] = n - block * (k - 1)
    starts = rng.integers(0, n - block + 1, size=(samples, k))
    diff = np.zeros((samples, n + 1))
    rows = np.repeat(np.arange(samples), k)
    np.add.at(diff, (rows, starts.ravel()), 1.0)
    np.add.at(diff, (rows, (starts + lengths).ravel()), -1.0)
    return np.cumsum(diff[:, :n], axis=1)


def ratio(counts: np.ndarray, num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Each team's ratio of sums in each resample: ``(counts @ num) / (counts @ den)``.

    Parameters
    ----------
    counts : ndarray, shape (samples, n)
    num : ndarray, shape (teams, n)
    den : ndarray, shape (n,) or (teams, n)

    Returns
    -------
    ndarray, shape (samples, teams)
        NaN where the resampled denominator is 0.
    """
    top = counts @ np.atleast_2d(num).T
    return quotient(top, counts @ (den[:, None] if np.ndim(den) == 1 else np.atleast_2d(den).T))


def quotient(top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """``top / bottom`` of resampled sums, NaN where ``bottom`` is not positive."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(bottom > 0, top / bottom, np.nan)


def percentile_interval(samples: np.ndarray, level: float = LEVEL) -> np.ndarray:
    """The percentile interval of resampled values, per column.

    Returns
    -------
    ndarray, shape (2, teams)
        Lower and upper ends (``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles); NaN samples are ignored.
    """
    a = (1 - level) / 2
    return np.nanquantile(np.asarray(samples, dtype=float), [a, 1 - a], axis=0)


def ranks(samples: np.ndarray) -> np.ndarray:
    """The rank of each team (column) in each resample (row), 1 the smallest score, ties sharing their mean rank.

    A NaN score ranks last.
    """
    values = np.where(np.isnan(samples), np.inf, samples)
    return average_ranks(values, axis=1)


def average_ranks(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Ranks along ``axis``, 1 the smallest, ties sharing their mean rank (``scipy.stats.rankdata``'s
    ``"average"``); a slice holding a NaN is all NaN.

    In numpy: importing ``scipy.stats`` costs about 0.8 s, which every ``harness score`` would pay.
    """
    x = np.moveaxis(np.asarray(values, dtype=float), axis, -1)
    n = x.shape[-1]
    if n == 0:
        return np.moveaxis(x.copy(), -1, axis)
    order = np.argsort(x, axis=-1, kind="stable")
    ordered = np.take_along_axis(x, order, axis=-1)
    index = np.broadcast_to(np.arange(n), x.shape)
    starts = np.ones(x.shape, bool)
    starts[..., 1:] = ordered[..., 1:] != ordered[..., :-1]      # each run of equal values begins here
    ends = np.ones(x.shape, bool)
    ends[..., :-1] = starts[..., 1:]
    first = np.maximum.accumulate(np.where(starts, index, 0), axis=-1)
    last = np.flip(np.minimum.accumulate(np.flip(np.where(ends, index, n - 1), axis=-1), axis=-1), axis=-1)
    rank = np.empty(x.shape)
    np.put_along_axis(rank, order, 0.5 * (first + last) + 1.0, axis=-1)
    rank[np.isnan(x).any(axis=-1)] = np.nan
    return np.moveaxis(rank, -1, axis)


def rank_summary(rank_samples: np.ndarray, level: float = LEVEL) -> dict[str, np.ndarray]:
    """Each team's rank distribution: median, interval and frequency of each rank (the blob plot).

    Parameters
    ----------
    rank_samples : ndarray, shape (samples, teams)
        :func:`ranks`.

    Returns
    -------
    dict
        ``median`` (teams,), ``interval`` (2, teams) (the percentile interval),
        ``frequency`` (teams, teams): the fraction of resamples in which team
        ``i`` has rank ``j + 1`` (a shared mean rank counts at its floor).
    """
    n_samples, n_teams = rank_samples.shape
    whole = np.clip(np.floor(rank_samples).astype(int) - 1, 0, n_teams - 1)
    freq = np.zeros((n_teams, n_teams))
    np.add.at(freq, (np.tile(np.arange(n_teams), n_samples), whole.ravel()), 1.0)
    a = (1 - level) / 2
    return {"median": np.median(rank_samples, axis=0),
            "interval": np.quantile(rank_samples, [a, 1 - a], axis=0, method="inverted_cdf"),
            "frequency": freq / max(n_samples, 1)}


def p_better(samples: np.ndarray) -> np.ndarray:
    """The pairwise matrix ``P[a, b] = P(score_a < score_b)`` over the resamples, ties counted as half.

    ``P[a, b] + P[b, a] = 1`` and the diagonal is 0.5; two teams with the same
    scores in every resample have 0.5. NaN scores count as the largest.

    Parameters
    ----------
    samples : ndarray, shape (samples, teams)

    Returns
    -------
    ndarray, shape (teams, teams)
    """
    values = np.where(np.isnan(samples), np.inf, np.asarray(samples, dtype=float))
    n_samples, n_teams = values.shape
    out = np.empty((n_teams, n_teams))
    for a in range(n_teams):  # one row at a time: teams x samples memory, not teams^2 x samples
        col = values[:, a:a + 1]
        out[a] = (np.sum(col < values, axis=0) + 0.5 * np.sum(col == values, axis=0)) / n_samples
    return out


def groups(order: np.ndarray, p: np.ndarray, level: float = LEVEL) -> np.ndarray:
    """Groups of teams that cannot be told apart: consecutive in ``order``, each led by its best.

    Walking down the ranking, a team opens a new group when the current
    group's leader is better than it in at least ``level`` of the resamples
    (``P[leader, team] >= level``, a one-sided paired test); otherwise it joins
    the leader's group.

    Parameters
    ----------
    order : ndarray of int, shape (teams,)
        Team indices from best to worst (by their point scores).
    p : ndarray, shape (teams, teams)
        :func:`p_better`.

    Returns
    -------
    ndarray of int, shape (teams,)
        Each team's group, 1 for the leading group.
    """
    out = np.zeros(len(order), dtype=int)
    group, leader = 0, None
    for i in order:
        if leader is None or p[leader, i] >= level:
            group, leader = group + 1, i
        out[i] = group
    return out


def band_counts(samples: np.ndarray, edges: np.ndarray, level: float = LEVEL) -> dict[str, np.ndarray]:
    """How many teams fall in each band of ``edges`` in each resample, and the spread of those counts.

    Bands are half-open ``[lo, hi)`` as in Table 2: ``np.searchsorted(edges, value, "right")``,
    band 0 below the first edge. NaN values are counted in no band.

    Returns
    -------
    dict
        ``median`` and ``interval`` (2, bands) of the counts, bands from the lowest up.
    """
    values = np.asarray(samples, dtype=float)
    band = np.searchsorted(np.asarray(edges, dtype=float), values, side="right")
    band = np.where(np.isnan(values), -1, band)
    n_bands = len(edges) + 1
    counts = np.stack([(band == k).sum(axis=1) for k in range(n_bands)], axis=1)
    a = (1 - level) / 2
    return {"median": np.median(counts, axis=0),
            "interval": np.quantile(counts, [a, 1 - a], axis=0, method="inverted_cdf")}
