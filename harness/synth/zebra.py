"""The zebra tape and the optical probe: exact edge times and the TTL waveform.

A zebra tape pasted on the rotor carries ``n_marks`` marks per revolution; a
mark is one white stripe followed by one black stripe. The tape's length is
never a whole number of marks, so the mark at the splice is shorter or longer
than the others (paper, Sec. 3.5). The optical probe outputs a TTL level:
high (1) on white, low (0) on black.

Angles are in revolutions (``theta_rev``), positive counter-clockwise
(``docs/conventions.md``). The probe reads the tape position
``theta_rev mod 1``; the direction of rotation does not matter to it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def mark_widths_rev(n_marks: int, *, odd_mark: int = 0, odd_ratio: float = 1.0, jitter_std: float = 0.0,
                    rng: np.random.Generator | None = None) -> np.ndarray:
    """Angular width of each mark of a tape, summing to one revolution.

    Parameters
    ----------
    n_marks : int
        Number of marks per revolution (36 for SURVISHNO).
    odd_mark : int
        Index of the splice mark.
    odd_ratio : float
        Width of the splice mark relative to the others (e.g. 0.6 or 1.4; 1 for a regular tape).
    jitter_std : float
        Relative standard deviation of a random error on every mark's width (printing and pasting errors).
    rng : numpy.random.Generator, optional
        Needed when ``jitter_std > 0``.

    Returns
    -------
    ndarray, shape (n_marks,)
        Widths in revolutions; ``widths.sum() == 1`` to rounding.
    """
    if n_marks < 2:
        raise ValueError("a tape needs at least two marks")
    w = np.ones(n_marks)
    w[odd_mark % n_marks] = odd_ratio
    if jitter_std > 0:
        if rng is None:
            raise ValueError("jitter_std > 0 needs an rng")
        w = w * (1.0 + jitter_std * rng.standard_normal(n_marks))
    if np.any(w <= 0):
        raise ValueError("mark widths must be positive")
    return w / w.sum()


def edge_angles_rev(widths_rev: np.ndarray, *, duty: float = 0.5, phase_rev: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Tape positions of the stripe edges within one revolution.

    Mark ``m`` starts at ``phase_rev + sum(widths[:m])``: its white stripe runs over the first
    ``duty`` of its width, its black stripe over the rest.

    Parameters
    ----------
    widths_rev : ndarray, shape (n_marks,)
        Mark widths, summing to 1 (:func:`mark_widths_rev`).
    duty : float
        Fraction of each mark that is white.
    phase_rev : float
        Tape position of the start of mark 0.

    Returns
    -------
    edges_rev : ndarray, shape (2 * n_marks,)
        Edge positions ``[white start of mark 0, white end of mark 0, white start of mark 1, ...]``,
        increasing from ``phase_rev`` (not reduced modulo 1).
    is_white_start : ndarray of bool, shape (2 * n_marks,)
        True where the stripe after the edge (in increasing angle) is white.
    """
    starts = phase_rev + np.concatenate(([0.0], np.cumsum(widths_rev)[:-1]))
    edges = np.empty(2 * len(widths_rev))
    edges[0::2] = starts
    edges[1::2] = starts + duty * widths_rev
    white = np.zeros(edges.size, dtype=bool)
    white[0::2] = True
    return edges, white


def _edge_count(theta_rev: np.ndarray, edges_rev: np.ndarray) -> np.ndarray:
    """Number of edges crossed from tape position ``edges_rev[0]`` up to ``theta_rev`` (a step function)."""
    u = theta_rev - edges_rev[0]
    turns = np.floor(u)
    within = np.searchsorted(edges_rev - edges_rev[0], u - turns, side="right")
    return turns.astype(np.int64) * edges_rev.size + within


def crossing_times_s(theta_rev: Callable[[np.ndarray], np.ndarray], t_start_s: float, t_stop_s: float,
                     edges_rev: np.ndarray, *, grid_dt_s: float = 1e-4, tol_s: float = 1e-12
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Times at which the tape position ``theta_rev(t) mod 1`` crosses an edge.

    The angle law is sampled on a grid, edges are bracketed between grid points
    and each crossing is refined by bisection on the exact ``theta_rev`` to
    ``tol_s``. The grid must be fine enough for the angle to cross at most one
    edge per step (checked); the law may change direction.

    Parameters
    ----------
    theta_rev : callable
        Vectorised angle law ``theta_rev(t_s) -> rev``.
    t_start_s, t_stop_s : float
        Time span.
    edges_rev : ndarray
        Edge positions from :func:`edge_angles_rev` (increasing, spanning less than one revolution).
    grid_dt_s : float
        Bracketing grid step.
    tol_s : float
        Bisection tolerance.

    Returns
    -------
    t_s : ndarray
        Crossing times, increasing.
    edge_index : ndarray of int
        Which edge of ``edges_rev`` is crossed at each time.
    """
    n = int(np.ceil((t_stop_s - t_start_s) / grid_dt_s)) + 1
    t = np.linspace(t_start_s, t_stop_s, n)
    count = _edge_count(theta_rev(t), edges_rev)
    step = np.diff(count)
    if np.any(np.abs(step) > 1):
        raise ValueError("grid_dt_s too coarse: more than one edge crossed per grid step")
    k = np.flatnonzero(step)
    lo, hi = t[k], t[k + 1]
    c_lo = count[k]
    for _ in range(int(np.ceil(np.log2(max(grid_dt_s / tol_s, 2.0))))):
        mid = 0.5 * (lo + hi)
        same = _edge_count(theta_rev(mid), edges_rev) == c_lo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    # count c means edges 0 .. c-1 (from edges_rev[0]) lie below: going c <-> c+1 crosses edge c
    edge = (np.maximum(count[k], count[k + 1]) - 1) % edges_rev.size
    return 0.5 * (lo + hi), edge


def ttl_level_at(theta_rev: np.ndarray, edges_rev: np.ndarray, is_white_start: np.ndarray) -> np.ndarray:
    """Probe level (1 on white, 0 on black) at tape positions ``theta_rev``."""
    count = _edge_count(np.asarray(theta_rev, dtype=float), edges_rev)
    return is_white_start[(count - 1) % edges_rev.size].astype(float)


def render_steps(edge_times_s: np.ndarray, levels_after: np.ndarray, level_before: float, n_samples: int,
                 rate_hz: float, t0_s: float = 0.0) -> np.ndarray:
    """Sample a piecewise-constant signal with exact sub-sample edge times, box-filtered.

    Sample ``k`` (at ``t0_s + k / rate_hz``) is the mean of the signal over the
    sample period centred on it, so an edge between two sample instants shows
    as an intermediate value and its time is kept to a small fraction of a
    sample (a first, mild anti-aliasing; the phone's own filtering and the AAC
    codec band-limit further).

    Parameters
    ----------
    edge_times_s : ndarray, increasing
        Times of the level changes.
    levels_after : ndarray
        Level after each edge.
    level_before : float
        Level before the first edge.
    n_samples : int
        Number of samples.
    rate_hz : float
        Sample rate.
    t0_s : float
        Time of sample 0.

    Returns
    -------
    ndarray, shape (n_samples,)
    """
    edge_times_s = np.asarray(edge_times_s, dtype=float)
    levels = np.concatenate(([level_before], np.asarray(levels_after, dtype=float)))
    # cumulative integral H(t) of the signal, piecewise linear with breakpoints at the edges
    h_edges = np.concatenate(([0.0], np.cumsum(levels[1:-1] * np.diff(edge_times_s)))) if edge_times_s.size else \
        np.zeros(0)
    bounds = t0_s + (np.arange(n_samples + 1) - 0.5) / rate_hz
    m = np.searchsorted(edge_times_s, bounds, side="right")  # number of edges before each bound
    if edge_times_s.size:
        last = np.maximum(m - 1, 0)
        h = np.where(m > 0, h_edges[last] + levels[m] * (bounds - edge_times_s[last]),
                     level_before * (bounds - edge_times_s[0]))
    else:
        h = level_before * bounds
    return np.diff(h) * rate_hz


def probe_ttl(theta_rev: Callable[[np.ndarray], np.ndarray], widths_rev: np.ndarray, n_samples: int, rate_hz: float,
              *, t0_s: float = 0.0, duty: float = 0.5, phase_rev: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The optical probe's TTL level (0/1), sampled, for an angle law and a tape.

    Parameters
    ----------
    theta_rev : callable
        Angle law on the time axis of the samples.
    widths_rev : ndarray
        The tape's mark widths.
    n_samples, rate_hz, t0_s
        Sampling: sample ``k`` at ``t0_s + k / rate_hz``.
    duty, phase_rev
        See :func:`edge_angles_rev`.

    Returns
    -------
    ttl : ndarray, shape (n_samples,)
        Box-filtered TTL level in [0, 1].
    edge_times_s : ndarray
        Exact times of every edge in the span (the truth a reference is checked against).
    """
    edges, white = edge_angles_rev(widths_rev, duty=duty, phase_rev=phase_rev)
    t_stop = t0_s + (n_samples + 0.5) / rate_hz
    t_first = t0_s - 0.5 / rate_hz
    times, idx = crossing_times_s(theta_rev, t_first, t_stop, edges)
    before = ttl_level_at(theta_rev(np.array([t_first])), edges, white)[0]
    after = ttl_level_at(theta_rev(times + 1e-9), edges, white) if times.size else np.zeros(0)
    return render_steps(times, after, before, n_samples, rate_hz, t0_s), times
