"""Zebra-tape geometry from the edge times alone: runs, edge angles, odd mark, mark widths.

The tape has ``n_marks`` marks, i.e. ``2 n_marks`` stripe edges per revolution.
The probe sees them in the order the rotor presents them; the harness works in
that *observed* coordinate (an unsigned angle that increases along a run), so
the unknown direction of rotation never enters the angle law.

Geometry estimation (one linear least-squares problem per run)
    The angle ``u`` of edge ``k`` of a run is ``n_k + psi[i_k]`` with
    ``i_k = k mod 2N`` and ``n_k = k div 2N``: the unknown tape positions
    ``psi`` (``psi[0] = 0``) are shared by every revolution. Over the run, the
    angle is a smooth cubic B-spline ``u(t)`` with a knot every ``knot_revs``
    revolutions, too stiff to follow anything that repeats once per revolution.
    Solving ``u(t_k) - psi[i_k] = n_k`` for the spline coefficients and
    ``psi`` jointly gives the edge positions ``psi`` seen by the data.

What the data cannot tell
    A speed ripple locked to the rotor angle (once per revolution) shifts the
    edge times exactly as a geometry error would. The estimated positions
    ``psi`` are decomposed over columns (constant, duty, first harmonic
    ``cos/sin(2 pi i / 2N)``, odd-mark step) and the *marks model* decides
    which part is corrected (``docs/references.md``):

    ``none``   uniform marks (duty kept): no mark correction;
    ``odd``    the odd mark's step only (one parameter, plus the duty);
    ``full``   every edge position (erases any once-per-revolution ripple);
    ``hybrid`` every edge position except the first harmonic, which is kept
               as speed (an odd mark and random mark errors are corrected, a
               once-per-revolution ripple is kept);
    ``auto``   (the default) ``full`` when the first harmonic is no larger than
               random mark errors of the size seen in the other harmonics would
               make it (a test at p = 0.01, :func:`ripple_threshold`), else ``hybrid``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import interpolate, sparse
from scipy.sparse import linalg as sparse_linalg

from harness.references import MARKS_MODELS

#: False-alarm rate of the ripple test: the share of tapes without ripple whose own first harmonic is taken as one.
RIPPLE_P = 0.01
#: Asymptotic efficiency of the median absolute deviation against the standard deviation (normal data): a
#: scatter taken as the MAD of ``n`` values about their median weighs like a variance of about ``0.37 (n - 1)``
#: degrees of freedom.
MAD_EFFICIENCY = 0.3675

#: Fewest degrees of freedom the edge positions must keep beyond the columns fitted (constant, duty, first
#: harmonic, odd mark) for the ripple test: with fewer (tapes of 2 or 3 marks) the marks' random errors cannot be
#: measured, so the first harmonic is not tested (``auto`` is then ``full``).
RIPPLE_TEST_MIN_DOF = 3

#: Edge intervals under / over these multiples of the local mean are glitches (extra edges) / dropouts.
GLITCH_SHORT = 0.25
GLITCH_LONG = 2.5

#: Largest RMS residual of the geometry fit (in edge spacings) for the marks count to be taken as fitting the data.
MAX_RESIDUAL_SPACINGS = 0.1

#: The edge pattern tells the marks count when its period explains it this many standard deviations above noise.
PATTERN_Z = 10.0
#: A divisor of the pattern's period is the period when it explains this share of the pattern and not
#: significantly less (this many standard deviations); a multiple is when it explains significantly more.
EQUIVALENT_SHARE = 0.9
EQUIVALENT_Z = 3.0
MORE_Z = 6.0

#: An odd mark is declared when its width deviation exceeds this many robust standard deviations of the others'.
ODD_MARK_SIGMAS = 6.0


class TapeMismatch(ValueError):
    """The edge pattern does not repeat every ``2 n_marks`` edges."""


@dataclass(frozen=True)
class Run:
    """A span of continuous rotation: consecutive edges with no still gap between them.

    ``cut_start`` / ``cut_end``: the run was cut there at a glitch (edges lost), not ended by a still rotor.
    """

    t_s: np.ndarray        # edge times
    rising: np.ndarray     # polarity of each edge
    cut_start: bool = False
    cut_end: bool = False

    @property
    def n_edges(self) -> int:
        return int(self.t_s.size)


@dataclass
class Geometry:
    """The tape as seen along one run.

    Attributes
    ----------
    n_marks : int
    psi_full : ndarray, shape (2 n_marks,)
        Estimated edge positions (rev) in the observed direction, ``psi_full[0] = 0``.
    psi : ndarray, shape (2 n_marks,)
        Positions used for the angle law under ``model``.
    model : str
    odd_stripe : int
        First stripe (``psi[j] .. psi[j+2]``) of the odd mark in the observed order; -1 if no mark stands out.
    odd_ratio : float
        Estimated width of the odd mark relative to the others.
    duty : float
        Estimated fraction of a mark covered by the stripe that starts at even edges.
    ripple_rev : float
        Amplitude (rev) of the first-harmonic component of ``psi_full`` (ripple or geometry: not separable).
    residual_rev : float
        RMS residual of the least-squares fit (rev).
    mark_start : int
        Parity (0 or 1) of the edges that start a mark (a mark is two stripes): the odd mark's first stripe's;
        with no odd mark, the parity of the run's rising edges (the probe's polarity is unknown: a convention).
    """

    n_marks: int
    psi_full: np.ndarray
    psi: np.ndarray
    model: str
    odd_stripe: int
    odd_ratio: float
    duty: float
    ripple_rev: float
    residual_rev: float
    mark_start: int = 0
    extra: dict = field(default_factory=dict)

    def mark_widths_rev(self, which: str = "psi") -> np.ndarray:
        """Widths of the ``n_marks`` marks (rev, summing to 1) in the observed order, from the mark at edge
        ``mark_start``: the odd mark whole (at ``odd_stripe // 2``), not split between two marks."""
        p = getattr(self, which)
        starts = np.concatenate((p[self.mark_start::2], [1.0 + p[self.mark_start]]))
        return np.diff(starts)


def split_runs(t_s: np.ndarray, rising: np.ndarray, still_gap_s: float) -> list[Run]:
    """Split an edge train at gaps longer than ``still_gap_s`` (the rotor is still there)."""
    t_s = np.asarray(t_s, dtype=float)
    cut = np.flatnonzero(np.diff(t_s) > still_gap_s) + 1
    bounds = np.concatenate(([0], cut, [t_s.size]))
    return [Run(t_s[a:b], np.asarray(rising[a:b], dtype=bool)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _relative_intervals(dt: np.ndarray, m2: int) -> np.ndarray:
    """Edge intervals over their mean in a centred window of one revolution (shrunk at the run's ends)."""
    cs = np.concatenate(([0.0], np.cumsum(dt)))
    i = np.arange(dt.size)
    hi = np.clip(np.clip(i - m2 // 2, 0, None) + m2, None, dt.size)
    lo = np.clip(hi - m2, 0, None)
    return dt / ((cs[hi] - cs[lo]) / (hi - lo))


def repair_glitches(run: Run, n_marks: int, *, short: float = GLITCH_SHORT, long: float = GLITCH_LONG
                    ) -> tuple[list[Run], int]:
    """Remove spurious edge pairs and cut a run where edges were lost.

    A glitch (a click on the line) makes a pair of extra edges a fraction of a stripe apart: an interval
    under ``short`` times the local mean (over a revolution) and under half its longer neighbour (not a
smooth change of speed). Dropping both edges
    restores the stripe and the edge count. A dropout loses edges: an interval over ``long`` times the
    local mean and its neighbours (not among a run's first or last three, where the rotor starts or stops);
    the run is cut there and the pieces are realigned on the tape like separate runs.

    Returns
    -------
    runs : list of Run
    removed : int
        Spurious edges removed.
    """
    m2 = 2 * n_marks
    t, rising = run.t_s, run.rising
    removed = 0
    for _ in range(8):
        if t.size < 8:
            break
        dt = np.diff(t)
        r = _relative_intervals(dt, m2)
        nb = np.maximum(np.concatenate(([0.0], dt[:-1])), np.concatenate((dt[1:], [0.0])))
        bad = np.flatnonzero((r < short) & (dt < 0.5 * nb))
        if bad.size == 0:
            break
        # the shortest first; never two overlapping pairs in one pass
        keep = np.ones(t.size, bool)
        for k in bad[np.argsort(r[bad])]:
            if keep[k] and keep[k + 1]:
                keep[[k, k + 1]] = False
        removed += int((~keep).sum())
        t, rising = t[keep], rising[keep]
    if t.size < 8:
        return [Run(t, rising, run.cut_start, run.cut_end)], removed
    # a dropout: far longer than the revolution's mean and than both neighbours, away from a start or a stop
    dt = np.diff(t)
    nb = np.maximum(np.concatenate(([np.inf], dt[:-1])), np.concatenate((dt[1:], [np.inf])))
    lost = (_relative_intervals(dt, m2) > long) & (dt > long * nb)
    lost[:3] = lost[-3:] = False
    cut = np.flatnonzero(lost) + 1
    bounds = np.concatenate(([0], cut, [t.size]))
    pieces = [Run(t[a:b], rising[a:b], cut_start=(a > 0) or run.cut_start, cut_end=(b < t.size) or run.cut_end)
              for a, b in zip(bounds[:-1], bounds[1:]) if b - a >= 2]
    return pieces, removed


def _nominal(n_marks: int) -> np.ndarray:
    return np.arange(2 * n_marks) / (2.0 * n_marks)


def _step_column(n_marks: int, j: int) -> np.ndarray:
    """Linearised change of the edge positions when stripes ``j, j+1`` widen by a relative ``eps``.

    Positions are normalised to one revolution and gauged by ``psi[0] = 0``.
    """
    m2 = 2 * n_marks
    s = np.full(m2, 1.0 / m2)
    inside = np.zeros(m2)
    inside[[j % m2, (j + 1) % m2]] = 1.0
    ds = s * (inside - s[[j % m2, (j + 1) % m2]].sum())
    p = np.concatenate(([0.0], np.cumsum(ds)[:-1]))
    return p - p[0]


def fit_positions(run: Run, n_marks: int, *, knot_revs: float = 1.0) -> tuple[np.ndarray, float, np.ndarray]:
    """Least-squares edge positions ``psi`` of a run (see the module docstring).

    Returns
    -------
    psi : ndarray, shape (2 n_marks,)
        ``psi[0] = 0``; positions in the observed direction.
    residual_rev : float
        RMS residual in revolutions.
    spline_coef : ndarray
        (For diagnostics.)
    """
    m2 = 2 * n_marks
    t = run.t_s
    k = np.arange(t.size)
    n_k = (k // m2).astype(float)
    i_k = k % m2
    step = max(int(round(knot_revs * m2)), 4)
    inner = t[step:-step:step] if t.size > 2 * step else t[t.size // 2:t.size // 2 + 1][:0]
    knots = np.concatenate(([t[0]] * 4, inner, [t[-1]] * 4))
    B = interpolate.BSpline.design_matrix(t, knots, 3)
    nb = B.shape[1]
    rows = np.flatnonzero(i_k > 0)
    P = sparse.csr_matrix((-np.ones(rows.size), (rows, i_k[rows] - 1)), shape=(t.size, m2 - 1))
    A = sparse.hstack([B, P]).tocsr()
    # scale time columns and angle columns alike; a tiny ridge keeps the system regular
    AtA = (A.T @ A).tocsc()
    AtA = AtA + sparse.identity(AtA.shape[0], format="csc") * (1e-12 * AtA.diagonal().mean())
    rhs = A.T @ n_k
    sol = sparse_linalg.spsolve(AtA, rhs)  # banded spline block plus the dense tape columns: sparse LU
    res = A @ sol - n_k
    psi = np.concatenate(([0.0], sol[nb:]))
    return psi, float(np.sqrt(np.mean(res ** 2))), sol[:nb]


def decompose(psi_full: np.ndarray, n_marks: int, model: str) -> Geometry:
    """Split estimated edge positions into duty, odd mark, first harmonic and the rest; apply ``model``."""
    if model not in MARKS_MODELS:
        raise ValueError(f"marks model must be one of {MARKS_MODELS}, not {model!r}")
    m2 = 2 * n_marks
    nom = _nominal(n_marks)
    e = psi_full - nom
    stripes = np.diff(np.concatenate((psi_full, [1.0])))
    # stripe deviation from its parity's median: the odd mark is the pair of stripes that deviates most
    dev = stripes.copy()
    for par in (0, 1):
        dev[par::2] -= np.median(stripes[par::2])
    pair = dev + np.roll(dev, -1)
    j = int(np.argmax(np.abs(pair)))
    # an odd mark only if it stands out of the other marks' scatter; a spurious step would, through its
    # own first harmonic, distort the first harmonic kept as speed
    others = np.delete(pair, [(j - 1) % m2, j, (j + 1) % m2])
    spread = 1.4826 * np.median(np.abs(others - np.median(others))) + 1e-6 / m2
    odd = bool(abs(pair[j]) > ODD_MARK_SIGMAS * spread)
    ang = 2 * np.pi * nom
    cols = [np.ones(m2), (np.arange(m2) % 2).astype(float), np.cos(ang), np.sin(ang),
            _step_column(n_marks, j) if odd else np.zeros(m2)]
    X = np.column_stack(cols)
    beta = np.zeros(5)
    use = [0, 1, 2, 3, 4] if odd else [0, 1, 2, 3]
    beta[use], *_ = np.linalg.lstsq(X[:, use], e, rcond=None)
    duty = 0.5 + beta[1] * n_marks
    ratio = 1.0 + beta[4]
    harmonic = X[:, 2:4] @ beta[2:4]
    q = None
    if m2 - len(use) >= RIPPLE_TEST_MIN_DOF:
        q = _harmonic_significance(e - X @ beta, X[:, use], beta[2:4], n_marks, j if odd else 0)
    threshold = ripple_threshold(n_marks)
    ripple_found = q is not None and q > threshold
    if model == "auto":
        model_used = "hybrid" if ripple_found else "full"
    else:
        model_used = model
    if model_used == "full":
        psi = psi_full.copy()
    elif model_used == "hybrid":
        psi = psi_full - harmonic
    elif model_used == "odd":
        psi = nom + X[:, [0, 1, 4]] @ beta[[0, 1, 4]]
    else:  # none: uniform marks, duty kept
        psi = nom + X[:, [0, 1]] @ beta[[0, 1]]
    psi = psi - psi[0]
    return Geometry(n_marks=n_marks, psi_full=psi_full, psi=psi, model=model, odd_stripe=j if odd else -1,
                    odd_ratio=float(ratio), duty=float(duty), ripple_rev=float(np.hypot(beta[2], beta[3])),
                    residual_rev=0.0, mark_start=j % 2 if odd else 0,
                    extra={"model_used": model_used, "ripple_chi2": q, "ripple_threshold": threshold,
                           "ripple_found": ripple_found})


def ripple_threshold(n_marks: int, p: float = RIPPLE_P) -> float:
    """The value of :func:`_harmonic_significance`'s statistic over which the first harmonic is speed ripple.

    The statistic is the first harmonic's chi-square (2 dof) with the marks' error size known; here that size
    is the MAD of ``n_marks`` widths, a variance of about ``nu = MAD_EFFICIENCY (n_marks - 1)`` degrees of freedom,
    so the statistic is ``2 F(2, nu)`` and ``P(F > x) = (1 + 2 x / nu)^(-nu / 2)`` gives the threshold at
    ``p``: ``nu (p^(-2 / nu) - 1)``. The chi-square's own threshold, right for a size known exactly, would take
    more tapes without ripple for rippled ones the fewer their marks (``docs/references.md``).
    """
    nu = MAD_EFFICIENCY * max(n_marks - 1, 1)
    return float(nu * (p ** (-2.0 / nu) - 1.0))


def _harmonic_significance(resid: np.ndarray, X: np.ndarray, h: np.ndarray, n_marks: int,
                           first: int) -> float | None:
    """Chi-square (2 dof) of the first harmonic ``h`` against what random mark-width errors would give (None
    where such errors would not move the harmonic, as on a regular tape of too few marks to tell them).

    The marks' width errors are estimated from the residual positions (robust scatter of the mark widths);
    iid width errors of that size, integrated into positions and projected like the data, give the
    covariance of the first harmonic a tape alone would show.
    """
    m2 = 2 * n_marks
    r = np.roll(resid, -(first % 2))  # marks start at the odd mark's parity
    widths = np.roll(r, -2)[0::2] - r[0::2]
    sigma = 1.4826 * np.median(np.abs(widths - np.median(widths))) + 1e-9 / m2
    # positions from unit width errors: each mark's two stripes share its error; renormalised to one turn
    E = np.zeros((m2, n_marks))
    E[np.arange(m2), np.arange(m2) // 2] = 0.5
    C = np.tril(np.ones((m2, m2)), -1)
    P = C @ E - np.outer(np.arange(m2) / m2, np.ones(n_marks))
    P = np.roll(P, first % 2, axis=0)
    G = (np.linalg.pinv(X) @ P)[2:4]
    cov = sigma ** 2 * (G @ G.T)
    try:
        return float(h @ np.linalg.solve(cov + 1e-30 * np.eye(2), h))
    except np.linalg.LinAlgError:
        return None


def estimate_geometry(run: Run, n_marks: int, model: str = "auto", *, knot_revs: float = 1.0,
                      max_residual: float | None = None) -> Geometry:
    """Estimate the tape geometry from one run (at least two revolutions).

    Raises
    ------
    TapeMismatch
        If the run is under two revolutions, if the edge pattern's period is not ``2 n_marks`` edges
        (:func:`pattern_period`; the message gives the count the data suggest), or if the pattern does not
        fit ``n_marks`` (RMS residual above ``max_residual`` of an edge spacing).
    """
    m2 = 2 * n_marks
    if run.n_edges < 2 * m2 + 1:
        raise TapeMismatch(f"the longest run has {run.n_edges} edges, under two revolutions of {n_marks} marks")
    psi_full, resid, _ = fit_positions(run, n_marks, knot_revs=knot_revs)
    max_residual = MAX_RESIDUAL_SPACINGS if max_residual is None else max_residual
    own, better = check_marks_count(run, n_marks)
    if better is not None:
        p = 2 * better
        how = (f"repeats every {p} edges, not only every {m2}" if m2 % p == 0 else
               f"does not repeat every {m2} edges but every {p}")
        raise TapeMismatch(f"the edge pattern {how} ({n_marks} marks given): the data suggest {better} marks")
    if own > max_residual or np.any(np.diff(psi_full) <= 0) or psi_full[-1] >= 1:
        raise TapeMismatch(f"the edge pattern does not repeat every {m2} edges "
                           f"(residual {own:.2f} edge spacings)")
    geo = decompose(psi_full, n_marks, model)
    geo.residual_rev = resid
    if geo.odd_stripe < 0:
        geo.mark_start = 0 if run.rising[0] else 1
    return geo


def check_marks_count(run: Run, n_marks: int, *, knot_revs: float = 0.5, max_revs: int = 40
                      ) -> tuple[float, int | None]:
    """The fit residual (edge spacings) and the marks count the edge pattern suggests instead, if any.

    A supple spline (a knot every half revolution) follows sudden speed changes, so the residual measures
    the pattern, not the speed profile; the geometry itself is estimated with a stiffer one (one revolution,
    measured best). The residual is computed on (at most) the first ``max_revs`` revolutions. The other
    count comes from :func:`pattern_period` (None: the pattern fits ``n_marks``, or is too weak to tell).
    """
    n = min(run.n_edges, 2 * n_marks * max_revs + 1)
    sub = Run(run.t_s[:n], run.rising[:n])
    own = fit_positions(sub, n_marks, knot_revs=knot_revs)[1] * 2 * n_marks
    period = pattern_period(run.t_s, n_marks)
    return own, (period // 2 if period is not None and period != 2 * n_marks else None)


def interval_pattern(t_s: np.ndarray, window_edges: int) -> np.ndarray:
    """Log edge intervals minus their local quadratic trend over ``window_edges`` (the speed), ends trimmed.

    What is left is the tape's pattern (it repeats every revolution, whatever the speed) and timing noise.
    """
    from scipy import signal

    log_dt = np.log(np.diff(t_s))
    w = window_edges | 1
    if log_dt.size < 3 * w:
        return np.zeros(0)
    half = w // 2
    return (log_dt - signal.savgol_filter(log_dt, w, 2))[half:-half]


def _parity_ss(q: np.ndarray) -> float:
    """Sum of squares of ``q`` explained by the two parities' means (the duty)."""
    k = np.arange(q.size) % 2
    s2, c2 = np.bincount(k, q, 2), np.bincount(k, None, 2)
    return float(np.sum(s2 * s2 / c2))


def _folded_ess(q: np.ndarray, period: int, parity_ss: float) -> float:
    """Sum of squares of ``q`` explained by a pattern of ``period`` (even) beyond the two parities' means."""
    k = np.arange(q.size) % period
    s, c = np.bincount(k, q, period), np.bincount(k, None, period)
    return float(np.sum(s * s / c) - parity_ss)


def pattern_period(t_s: np.ndarray, n_marks: int) -> int | None:
    """The number of edges after which the edge pattern of a run repeats (``2 x`` the marks), or None.

    The normalised edge intervals (:func:`interval_pattern`) are folded over every even period ``P`` up to
    a third of the run; the sum of squares a period explains, over the ``P - 2`` degrees of freedom it adds
    to the duty, is a chi-square in the noise's units. The period found:

    1. the one that explains the pattern most significantly; None if that is under
       ``PATTERN_Z`` standard deviations above noise (a tape too regular to tell its count);
    2. replaced by its smallest divisor that explains at least ``EQUIVALENT_SHARE`` of it and not
       significantly less (``EQUIVALENT_Z``): a pattern that repeats every ``P / 2`` repeats every ``P``;
    3. replaced by its smallest multiple that explains significantly more (``MORE_Z``), and back to 2
       (a strong twice-per-revolution ripple can make half the period look best).

    With an odd mark the true period explains about twice what any other does; a once-per-revolution
    ripple or random mark errors also repeat every revolution. ``n_marks`` sets the detrending window.
    """
    m2 = 2 * n_marks
    q = interval_pattern(np.asarray(t_s, float), m2)
    n = q.size
    top = min(n // 3, max(3 * m2, 200)) // 2 * 2
    if top < max(m2, 4):
        return None
    periods = np.arange(4, top + 1, 2)
    parity_ss = _parity_ss(q)
    ess = {int(p): _folded_ess(q, int(p), parity_ss) for p in periods}
    total = float(np.sum(q * q) - parity_ss)
    sigma2 = min((total - ess[p]) / (n - p) for p in ess)
    if not sigma2 > 0:
        return None

    def z(p, base=None):  # significance of what p explains (beyond what base explains)
        extra = ess[p] - (ess[base] if base else 0.0)
        dof = p - (base if base else 2)
        return (extra / sigma2 - dof) / np.sqrt(2.0 * dof)

    best = max(ess, key=z)
    if z(best) < PATTERN_Z:
        return None
    for _ in range(8):
        down = [d for d in ess if best % d == 0 and d < best
                and ess[d] - (d - 2) * sigma2 >= EQUIVALENT_SHARE * (ess[best] - (best - 2) * sigma2)
                and z(best, d) < EQUIVALENT_Z]
        if down:
            best = min(down)
        up = [m for m in ess if m % best == 0 and m > best and z(m, best) > MORE_Z]
        if not up:
            return best
        best = min(up)
    return best


def _smooth_residual(t: np.ndarray, u: np.ndarray, m2: int) -> float:
    """RMS residual (rev) of a cubic spline with a knot every half revolution fitted to edge angles."""
    h = max(m2 // 2, 4)  # a knot every half revolution: follows starts and stops, not the tape pattern
    inner = t[h:-h:h] if t.size > 2 * h else np.zeros(0)
    knots = np.concatenate(([t[0]] * 4, inner, [t[-1]] * 4))
    if t.size < 5:
        return 0.0
    fit = interpolate.make_lsq_spline(t, u, knots, k=3)
    return float(np.sqrt(np.mean((fit(t) - u) ** 2)))


def _alignments(run: Run, geo: Geometry, directions, shortlist: int = 3) -> list[tuple[float, int, bool]]:
    """(residual, offset, reversed) of the best alignments in each direction, best first.

    The run's normalised intervals, matched against the geometry's stripes, shortlist the offsets; the
    angle laws they give are then fitted by a smooth spline, whose residual decides (speed changes do not
    confuse it, as they confuse a bare interval match).
    """
    m2 = 2 * geo.n_marks
    dt = np.diff(run.t_s)
    if dt.size < 3:
        return [(0.0, 0, False)]
    q = _relative_intervals(dt, m2) / m2
    stripes = np.diff(np.concatenate((geo.psi_full, [1.0])))
    kk = np.arange(q.size)
    out = []
    for rev in directions:
        cost = np.array([np.sum((q - stripes[(off - kk - 1) % m2 if rev else (off + kk) % m2]) ** 2)
                         for off in range(m2)])
        for off in np.argsort(cost)[:shortlist]:
            u = edge_angles(run, geo, int(off), rev)
            out.append((_smooth_residual(run.t_s, u, m2), int(off), rev))
    return sorted(out)


def align_run(run: Run, geo: Geometry, reverse: bool | None = None) -> tuple[int, bool]:
    """Offset (and reversal) that best matches a run to the geometry (see :func:`_alignments`).

    ``reverse`` given: search that direction only. Returns ``(offset, reversed)``: edge ``k`` of the run is
    tape edge ``offset + k`` (or ``offset - k``).
    """
    _, off, rev = _alignments(run, geo, (False, True) if reverse is None else (reverse,))[0]
    return off, rev


def direction_observable(run: Run, geo: Geometry, ratio: float = 1.5) -> bool:
    """Whether the run's edge pattern tells its direction relative to the geometry's run.

    A tape with one odd mark (any duty) reads the same both ways up to a shift: the best alignment in each
    direction then fits alike, and the direction is not observable. Observable: the best fit in one
    direction is ``ratio`` times better than in the other.
    """
    best = {}
    for res, _, rev in _alignments(run, geo, (False, True)):
        best.setdefault(rev, res)
    return bool(max(best.values()) > ratio * max(min(best.values()), 1e-12))


def tape_angle(g: np.ndarray | int, geo: Geometry) -> np.ndarray:
    """Tape position (rev, not reduced) of tape edge number ``g`` (``g`` counts edges from edge 0, any sign)."""
    m2 = 2 * geo.n_marks
    g = np.asarray(g)
    return np.floor_divide(g, m2) + geo.psi[g % m2]


def dropout_travel(geo: Geometry, g_last: int, g_next: int, reverse: bool, predicted_rev: float) -> float:
    """Angle travelled across a dropout, from tape edge ``g_last`` to the next seen edge ``g_next`` (mod 2N).

    The edges lost are a whole number of revolutions plus what the alignment says; the number of revolutions
    is the one closest to ``predicted_rev`` (the speeds on both sides times the gap).
    """
    m2 = 2 * geo.n_marks
    step = ((g_last - g_next) if reverse else (g_next - g_last)) % m2
    best = None
    for n in range(0, int(predicted_rev) + 2):
        d = step + n * m2
        far = g_last - d if reverse else g_last + d
        travel = float(abs(tape_angle(far, geo) - tape_angle(g_last, geo)))
        if best is None or abs(travel - predicted_rev) < abs(best - predicted_rev):
            best = travel
    return best


def edge_angles(run: Run, geo: Geometry, offset: int = 0, reverse: bool = False) -> np.ndarray:
    """Unsigned angle (rev, increasing from about 0) of each edge of a run under the geometry."""
    k = np.arange(run.n_edges)
    # going backwards over the tape, positions decrease: the unsigned angle is their negative
    ang = -tape_angle(offset - k, geo) if reverse else tape_angle(offset + k, geo)
    return ang - ang[0]


def end_stripes_rev(n_edges: int, geo: Geometry, offset: int = 0, reverse: bool = False) -> tuple[float, float]:
    """Widths (rev) of the stripes just before a run's first edge and just after its last, under the geometry.

    A rotor that starts (stops) there crossed less than that stripe before the first (after the last) edge.
    """
    k = np.array([-1, 0, n_edges - 1, n_edges])
    ang = -tape_angle(offset - k, geo) if reverse else tape_angle(offset + k, geo)
    return float(ang[1] - ang[0]), float(ang[3] - ang[2])
