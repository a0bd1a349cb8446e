"""Shared numpy building blocks of the C1 solvers (paper, Sec. 3.2-3.4 and 5).

Angles are in revolutions, counter-clockwise in the image with y up
(``docs/conventions.md``); ``x`` is the image column, ``y`` the image row.
A *ring* is a circle of radius ``rho`` around the rotation centre, sampled
at about one pixel per sample (the paper's ``d theta = 1 / (2 pi rho)``).

Small pure functions:

- :func:`otsu_threshold`, :func:`sample_bilinear`, :func:`circle_offsets`;
- :func:`inscribed_circle` - centring by the largest inscribed white circle (Sec. 3.2.3);
- :func:`dominant_count` - blade / hole count from the angular spectrum of a ring;
- :func:`ring_edges` - sub-pixel threshold crossings along a ring (Sec. 3.4, Fig. 7);
- :func:`fit_lattice` - least-squares angle and slope of a ``K``-periodic edge lattice
  in one frame (Sec. 3.4, eq. ``theta_0^(b) = Omega t_b + Theta``, in column units);
- :func:`singular_filter`, :func:`circular_shift` - tracking a singular feature
  (the screw mark, the stain: Sec. 3.3.1, M1/M2) by circular cross-correlation;
- :func:`unwrap_lattice` - unfolding the wagon wheel of a ``1/K``-periodic angle
  with a rough speed (Sec. 3.3.1);
- :func:`smoothing_spline_values` - the cubic smoothing spline of an angle law (Reinsch);
- :func:`running_nanmedian` - a centred running median that ignores NaNs.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from solvers.lib import banded

TWO_PI = 2.0 * np.pi


def otsu_threshold(values: np.ndarray) -> float:
    """Otsu's threshold of 8-bit-range values (between-class variance maximum)."""
    hist = np.bincount(np.clip(np.asarray(values, float).ravel(), 0, 255).astype(np.int64), minlength=256)
    p = hist / max(hist.sum(), 1)
    w0 = np.cumsum(p)
    mu = np.cumsum(p * np.arange(256))
    with np.errstate(divide="ignore", invalid="ignore"):
        sb = (mu[-1] * w0 - mu) ** 2 / (w0 * (1 - w0))
    return float(np.nanargmax(np.where(np.isfinite(sb), sb, np.nan)) + 0.5)


def sample_bilinear(img: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Image values at sub-pixel points (bilinear, edge pixels replicated outside).

    Parameters
    ----------
    img : ndarray (H, W)
        Gray image (uint8 or float32).
    xs, ys : ndarray, same shape
        Column and row coordinates in pixels (pixel centres at integers).
    """
    shape = np.shape(xs)
    n = int(np.prod(shape))
    cols = min(n, 4096) or 1
    rows = -(-n // cols)
    mx = np.zeros(rows * cols, np.float32)
    my = np.zeros(rows * cols, np.float32)
    mx[:n] = np.ravel(xs)
    my[:n] = np.ravel(ys)
    src = img if img.dtype in (np.uint8, np.float32) else img.astype(np.float32)
    out = cv2.remap(src, mx.reshape(rows, cols), my.reshape(rows, cols), interpolation=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.ravel()[:n].reshape(shape).astype(np.float32, copy=False)


def n_samples_for(rho: float, minimum: int = 64) -> int:
    """Samples of a ring of radius ``rho``: about one per pixel, at least ``minimum``."""
    return max(minimum, int(round(TWO_PI * rho)))


def circle_offsets(rho: float, n: int, eps: float = 0.0, tilt_rev: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles ``k/n`` (rev) and the (dx, dy) image offsets of a ring (y row axis points down).

    With the view's ellipse (``eps``, ``tilt_rev`` of :func:`fit_rim_ellipse`) the ring is a circle
    on the rotor's plane, the angles are the plane's: see :func:`plane_offsets`.
    """
    th = np.arange(n) / n
    return (th, *plane_offsets(rho, th, eps, tilt_rev))


def plane_offsets(rho, theta_rev, eps: float = 0.0, tilt_rev: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Image offsets (dx, dy) of the rotor-plane point at radius ``rho``, angle ``theta_rev``.

    The inverse of :func:`rectify_angles`: a circle of the plane is seen as an ellipse of axes
    ``rho (1 + eps/2)`` (at ``tilt_rev``) and ``rho (1 - eps/2)``.
    """
    a = TWO_PI * (np.asarray(theta_rev, float) - tilt_rev)
    u, v = (1 + eps / 2) * np.cos(a), (1 - eps / 2) * np.sin(a)
    c, s = np.cos(TWO_PI * tilt_rev), np.sin(TWO_PI * tilt_rev)
    rho = np.asarray(rho, float)
    return rho * (c * u - s * v), -rho * (s * u + c * v)


def inscribed_circle(img: np.ndarray, guess: tuple[float, float], thr: float, *, search_px: float,
                     r_max: float, step_px: float = 1.0, r_min: float = 2.0,
                     r_step: float = 0.5) -> tuple[float, float, float]:
    """Centre of the largest circle whose pixels are all brighter than ``thr`` (paper, Sec. 3.2.3).

    For each candidate centre on a grid around ``guess``, circles of growing
    radius are sampled; the candidate's radius is the largest one whose
    minimum stays above ``thr``. The sub-pixel centre is the mean of the
    candidates within one grid step of the best radius (the radius is a cone
    around the true centre, so its upper level set is centred on it).

    Returns
    -------
    cx, cy, radius : float
        Centre (column, row) and radius in pixels.
    """
    offs = np.arange(-search_px, search_px + step_px / 2, step_px)
    gx, gy = np.meshgrid(guess[0] + offs, guess[1] + offs)
    gx, gy = gx.ravel(), gy.ravel()
    radii = np.arange(r_min, r_max, r_step)
    n = n_samples_for(r_max, 128)
    th = np.arange(n) / n
    cos, sin = np.cos(TWO_PI * th), np.sin(TWO_PI * th)
    # from the largest radius down, each vectorised over centres x angles: a centre's radius is the first
    # all-bright circle met; below the best radius less a grid step no centre can join the best ones.
    # A circle is first read at every 8th angle: one dark sample there rules it out (most circles
    # cross a gap), and only the others are read whole.
    best = np.zeros(gx.size)
    found = np.zeros(gx.size, bool)
    few = slice(None, None, 8)
    for r in radii[::-1]:
        if found.any() and r < best.max() - step_px:
            break
        todo = np.flatnonzero(~found)
        if todo.size == 0:
            break
        bright = sample_bilinear(img, gx[todo, None] + r * cos[few], gy[todo, None] - r * sin[few]).min(axis=1) > thr
        todo = todo[bright]
        if todo.size:
            v = sample_bilinear(img, gx[todo, None] + r * cos, gy[todo, None] - r * sin)
            new = todo[v.min(axis=1) > thr]
            best[new] = r
            found[new] = True
    top = best >= best.max() - step_px
    if best.max() <= r_min:
        return float(guess[0]), float(guess[1]), 0.0
    return float(gx[top].mean()), float(gy[top].mean()), float(best.max())


def dominant_count(profile: np.ndarray, k_max: int = 40) -> tuple[int, float]:
    """Dominant number of periods of a ring profile and its share of the AC energy.

    Returns
    -------
    k : int
        Harmonic (>= 2) of largest amplitude, a candidate blade or hole count.
    share : float
        Fraction of the AC energy in harmonics ``k, 2k, 3k...`` (1 for a perfectly ``1/k``-periodic ring).
    """
    spec = np.abs(np.fft.rfft(profile - profile.mean())) ** 2
    total = spec[1:].sum()
    if total <= 0:
        return 0, 0.0
    k = int(np.argmax(spec[2:k_max + 1]) + 2)
    return k, float(spec[k::k].sum() / total)


class RingLayout:
    """Several closed rings sampled into one flat array: per sample its ring, position, ring size, next sample."""

    def __init__(self, sizes, thresholds):
        sizes = np.asarray(sizes, int)
        self.ring = np.repeat(np.arange(sizes.size), sizes)
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        self.pos = np.arange(sizes.sum()) - starts[self.ring]
        self.size = sizes[self.ring]
        self.nxt = starts[self.ring] + (self.pos + 1) % self.size
        self.thr = np.asarray(thresholds, np.float32)[self.ring]


def layout_edges(values: np.ndarray, lay: RingLayout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sub-pixel threshold crossings of every ring of a layout at once.

    Returns
    -------
    ring : ndarray of int
        Ring of each crossing.
    theta_rev : ndarray
        Crossing angle in [0, 1) on its ring (linear interpolation between samples).
    rising : ndarray of bool
        True for dark to bright with increasing angle.
    """
    v = np.asarray(values, np.float32)
    above = v > lay.thr
    k = np.flatnonzero(above != above[lay.nxt])
    nk = lay.nxt[k]
    p0, p1 = v[k], v[nk]
    frac = (lay.thr[k] - p0) / (p1 - p0)
    return lay.ring[k], np.mod((lay.pos[k] + frac) / lay.size[k], 1.0), above[nk]


def ring_edges(profile: np.ndarray, thr: float) -> tuple[np.ndarray, np.ndarray]:
    """Sub-pixel threshold crossings of a closed ring profile.

    Parameters
    ----------
    profile : ndarray (n,)
        Values at angles ``k / n`` rev.
    thr : float
        Threshold (mid-level between rotor and background).

    Returns
    -------
    theta_rev : ndarray
        Crossing angles in [0, 1), linear interpolation between samples.
    polarity : ndarray of int8
        +1 dark to bright with increasing angle, -1 bright to dark.
    """
    _, th, rising = layout_edges(profile, RingLayout([np.size(profile)], [thr]))
    return th, np.where(rising, 1, -1).astype(np.int8)


def circular_mean(values: np.ndarray, period: float, weights: np.ndarray | None = None) -> float:
    """Mean of angles defined modulo ``period``, in [0, period)."""
    z = np.exp((1j * TWO_PI / period) * np.asarray(values))
    m = complex(z.mean() if weights is None else np.average(z, weights=weights))
    return float(math.atan2(m.imag, m.real) / TWO_PI * period % period)


def fit_lattice(theta: np.ndarray, x: np.ndarray, count: int, slope_prior: float, *,
                x_ref: float = 0.0, n_iter: int = 2, reject: float = 0.2) -> tuple[float, float, float, int]:
    """Angle and slope of a ``1/count``-periodic edge lattice seen along the columns of one frame.

    Each edge ``e`` (calibration offsets already removed) obeys
    ``theta_e = Theta + n_e / count + slope * (x_e - x_ref)`` with an unknown
    integer ``n_e``: the rolling shutter makes the angle a linear function of
    the column (paper, Sec. 3.4, with ``t_b = i_b / f_sh``). The labels come
    from the prior slope (previous frame), then ``(Theta, slope)`` by least
    squares, iterated; edges off the lattice by more than ``reject / count``
    (folds of fast blades, noise) are dropped.

    Returns
    -------
    theta_ref : float
        ``Theta`` (rev, modulo ``1/count``): lattice angle at column ``x_ref``.
    slope : float
        rev per column.
    rms : float
        Residual rms (rev) of the kept edges.
    n_used : int
        Number of edges kept (0: no fit, the prior is returned).
    """
    period = 1.0 / count
    dx = np.asarray(x, float) - x_ref
    th = np.asarray(theta, float)
    slope = float(slope_prior)
    keep = None  # all edges
    nk = th.size
    theta0 = 0.0
    rms = np.inf
    for _ in range(n_iter):
        if nk < 3:
            return theta0, float(slope_prior), np.inf, 0
        u = th - slope * dx
        theta0 = circular_mean(u if keep is None else u[keep], period)
        lab = np.round((u - theta0) * count)
        y = th - lab * period
        xk, yk = (dx, y) if keep is None else (dx[keep], y[keep])
        xm, ym = xk.sum() / nk, yk.sum() / nk
        xc = xk - xm
        sxx = float(xc @ xc)
        slope = float(xc @ (yk - ym) / sxx) if sxx > 0 else slope
        theta0 = float(ym - slope * xm)
        res = y - theta0 - slope * dx
        keep = np.abs(res) < reject * period
        nk = int(np.count_nonzero(keep))
        rk = res[keep]
        rms = float(np.sqrt((rk @ rk) / nk)) if nk else np.inf
    return theta0, slope, rms, nk


def refine_quadratic(theta: np.ndarray, x: np.ndarray, count: int, theta0: float, slope: float, *,
                     x_ref: float = 0.0, reject: float = 0.2) -> tuple[float, float, float, float, int]:
    """Add a curvature to a :func:`fit_lattice` solution: ``theta = Theta + slope dx + curv dx^2``.

    The speed changes within a frame (the once-per-revolution ripple turns by a
    radian across the rotor at 14 rev/s), which bends the lattice line; the
    labels are those of the linear fit.

    Returns
    -------
    theta_ref, slope, curv, rms, n_used
        As :func:`fit_lattice`, ``slope`` at ``x_ref``, ``curv`` in rev per column squared.
    """
    period = 1.0 / count
    dx = np.asarray(x, float) - x_ref
    th = np.asarray(theta, float)
    line = theta0 + slope * dx
    lab = np.round((th - line) * count)
    y = th - lab * period
    res = y - line
    keep = np.abs(res) < reject * period
    nk = int(np.count_nonzero(keep))
    if nk < 6:
        return theta0, slope, 0.0, float(np.sqrt(np.mean(res[keep] ** 2))) if nk else np.inf, nk
    d = dx[keep]
    a = np.empty((3, d.size))
    a[0] = 1.0
    a[1] = d
    np.multiply(d, d, out=a[2])
    yk = y[keep]
    sol = solve_normal(a @ a.T, a @ yk)
    r = yk - sol @ a
    return float(sol[0]), float(sol[1]), float(sol[2]), float(np.sqrt(r @ r / r.size)), int(keep.sum())


@dataclasses.dataclass
class LatticeFits:
    """Per-frame lattice angle at column ``x_ref`` (rev, modulo 1/B), slope (rev per column), curvature."""

    theta: np.ndarray
    slope: np.ndarray
    rms: np.ndarray
    n_used: np.ndarray
    x_ref: float
    curv: np.ndarray | None = None


class LatticeTracker:
    """Frame-by-frame lattice fits in video order: each frame's labels from the previous frame's slope.

    Fed while the video streams (:meth:`add`, one call per frame), so that the fits overlap the
    decoding; ``quadratic`` adds :func:`refine_quadratic`'s curvature.
    """

    def __init__(self, count: int, x_ref: float, quadratic: bool = False):
        self.count, self.x_ref, self.quadratic = count, x_ref, quadratic
        self.rows: list[tuple[float, float, float, int, float]] = []
        self.prior = 0.0

    def add(self, theta: np.ndarray, x: np.ndarray) -> None:
        """Fit one frame's edges (calibration offsets removed) at columns ``x``."""
        # with the curvature refit (which relabels), one linear pass is enough
        th, sl, rms, nu = fit_lattice(theta, x, self.count, self.prior, x_ref=self.x_ref,
                                      n_iter=1 if self.quadratic else 2)
        cv = 0.0
        if nu == 0:
            th = self.rows[-1][0] if self.rows else 0.0
        else:
            self.prior = sl
            if self.quadratic:
                th, sl, cv, rms, nu = refine_quadratic(theta, x, self.count, th, sl, x_ref=self.x_ref)
        self.rows.append((th, sl, rms, nu, cv))

    def result(self) -> LatticeFits:
        a = np.array(self.rows, float).reshape(-1, 5)
        return LatticeFits(a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(int), self.x_ref,
                           a[:, 4] if self.quadratic else None)


def singular_filter(spec: np.ndarray, counts: tuple[int, ...]) -> np.ndarray:
    """Zero the mean, the first harmonic and those of every ``1/k``-periodic pattern (``k`` in ``counts``).

    What is left of a ring's spectrum belongs to its singular features (the
    screw mark, the stain), which identify the rotor's absolute angle.
    """
    out = spec.copy()
    out[..., :2] = 0  # mean, and the first harmonic: a lighting gradient or a centring error, fixed in the image
    for k in counts:
        if k >= 1:
            out[..., ::k] = 0
    return out


def circular_shift(ref_spec: np.ndarray, spec: np.ndarray, n: int) -> tuple[float, float]:
    """Rotation (rev, in [-0.5, 0.5)) that best maps the reference rings on the current ones.

    Parameters
    ----------
    ref_spec, spec : ndarray (n_rings, n // 2 + 1)
        rfft of the rings of the reference and of the current frame along the angle.
    n : int
        Samples per ring.

    Returns
    -------
    shift_rev : float
        Sub-sample (parabolic) peak of the circular cross-correlation summed over rings.
    quality : float
        Normalised correlation at the peak (1: identical up to the rotation).
    """
    cross = np.fft.irfft((np.conj(ref_spec) * spec).sum(axis=0), n)
    k = int(np.argmax(cross))
    c0, cm, cp = cross[k], cross[k - 1], cross[(k + 1) % n]
    den = cm - 2 * c0 + cp
    frac = 0.5 * (cm - cp) / den if den < 0 else 0.0
    e1 = np.sqrt(np.sum(np.abs(ref_spec) ** 2) * np.sum(np.abs(spec) ** 2)) * 2 / n
    shift = (k + frac) / n
    return float(shift - np.floor(shift + 0.5)), float(c0 / e1) if e1 > 0 else 0.0


def unwrap_lattice(angle: np.ndarray, period: float, increment_prior: np.ndarray) -> np.ndarray:
    """Unfold the wagon wheel: add multiples of ``period`` so each step follows the prior.

    Parameters
    ----------
    angle : ndarray (n,)
        Angles known modulo ``period`` (e.g. a blade lattice, ``1/B`` rev).
    period : float
        The ambiguity.
    increment_prior : ndarray (n - 1,)
        Expected increments (e.g. rough speed x time step from a singular feature),
        accurate to better than ``period / 2``.

    Returns
    -------
    ndarray (n,)
        Continuous angle.
    """
    d = np.diff(angle)
    d = d + period * np.round((increment_prior - d) / period)
    return angle[0] + np.concatenate([[0.0], np.cumsum(d)])


def wrap_half(x: np.ndarray, period: float = 1.0) -> np.ndarray:
    """Values folded into [-period/2, period/2)."""
    return np.asarray(x) - period * np.floor(np.asarray(x) / period + 0.5)


def ray_offsets(r_mid: float, half_width: float, n_rays: int, dr: float = 0.5):
    """Radial rays crossing the circle ``r_mid``: angles (rev), radii, and (dx, dy) offsets (n_rays, n_r)."""
    phi = (np.arange(n_rays) + 0.5) / n_rays
    r = np.arange(r_mid - half_width, r_mid + half_width + dr / 2, dr)
    dx = r[None, :] * np.cos(TWO_PI * phi)[:, None]
    dy = -r[None, :] * np.sin(TWO_PI * phi)[:, None]
    return phi, r, dx, dy


def outward_edges(profiles: np.ndarray, r: np.ndarray, thr: float) -> tuple[np.ndarray, np.ndarray]:
    """Radius of the first bright-to-dark crossing going outward on each ray (sub-pixel).

    Only rays bright at their inner end and dark at their outer end count
    (those through a gap between blades, for rays across the hub's rim).

    Returns
    -------
    valid : ndarray of bool (n_rays,)
    radius : ndarray (n_rays,)
        Crossing radius (NaN where not valid).
    """
    below = profiles < thr
    valid = ~below[:, 0] & below[:, -1]
    k = np.argmax(below, axis=1)                 # first dark sample
    rows = np.arange(profiles.shape[0])
    p1 = profiles[rows, k]
    p0 = profiles[rows, np.maximum(k - 1, 0)]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip((p0 - thr) / (p0 - p1), 0, 1)
    dr = r[1] - r[0]
    rad = r[0] + (k - 1 + frac) * dr
    return valid, np.where(valid, rad, np.nan)


def solve_normal(ata: np.ndarray, atb: np.ndarray) -> np.ndarray:
    """``ata^-1 atb`` for a small symmetric positive system (normal equations), in Python floats.

    Gaussian elimination without pivoting (the matrix is positive definite): for the 3x3
    systems of the per-frame fits it costs a fraction of ``np.linalg.solve``'s call overhead.
    Falls back to ``np.linalg.solve`` on a zero pivot (which then raises as it would).
    """
    m = ata.tolist()
    b = atb.tolist()
    n = len(b)
    if n == 3:
        x = _solve3(m, b)
        return np.linalg.solve(ata, atb) if x is None else np.array(x)
    for i in range(n):
        piv = m[i][i]
        if piv == 0.0:
            return np.linalg.solve(ata, atb)
        for k in range(i + 1, n):
            f = m[k][i] / piv
            if f:
                rk, ri = m[k], m[i]
                for c in range(i, n):
                    rk[c] -= f * ri[c]
                b[k] -= f * b[i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for c in range(i + 1, n):
            acc -= m[i][c] * x[c]
        x[i] = acc / m[i][i]
    return np.array(x)


def _solve3(m: list, b: list) -> list | None:
    """:func:`solve_normal`'s elimination written out for 3 unknowns (None on a zero pivot).

    The same operations in the same order as the general loop (the per-frame fits are 3x3: the
    loop's bookkeeping cost more than its arithmetic), less the updates of the eliminated column,
    which nothing reads after.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = m
    b0, b1, b2 = b
    if a00 == 0.0:
        return None
    f = a10 / a00
    if f:
        a11 -= f * a01
        a12 -= f * a02
        b1 -= f * b0
    f = a20 / a00
    if f:
        a21 -= f * a01
        a22 -= f * a02
        b2 -= f * b0
    if a11 == 0.0:
        return None
    f = a21 / a11
    if f:
        a22 -= f * a12
        b2 -= f * b1
    if a22 == 0.0:
        return None
    x2 = b2 / a22
    x1 = (b1 - a12 * x2) / a11
    x0 = (b0 - a01 * x1 - a02 * x2) / a00
    return [x0, x1, x2]


_RIM_DESIGN: dict = {}


def _rim_design(phi: np.ndarray) -> np.ndarray:
    """Columns ``1, cos(phi), sin(phi)`` of the rim's circle fit (cached: the rays are fixed for a video)."""
    key = (phi.size, phi.tobytes())
    a = _RIM_DESIGN.get(key)
    if a is None:
        if len(_RIM_DESIGN) > 16:
            _RIM_DESIGN.clear()
        a = np.column_stack([np.ones(phi.size), np.cos(TWO_PI * phi), np.sin(TWO_PI * phi)])
        _RIM_DESIGN[key] = a
    return a


def fit_circle_shift(phi: np.ndarray, radius: np.ndarray) -> tuple[float, float, float, int]:
    """Linearised circle fit ``radius = R + ex cos(phi) + ey sin(phi)`` (phi in rev, CCW, y up), robust.

    Returns
    -------
    ex, ey : float
        Shift of the circle's centre from the rays' origin (x right, y **up**), px.
    R : float
        Radius, px.
    n : int
        Rays used (0: fewer than 8 valid rays, no fit).
    """
    ok = np.isfinite(radius)
    n_ok = int(np.count_nonzero(ok))
    if n_ok < 8:
        return 0.0, 0.0, float(np.nanmean(radius)) if n_ok else 0.0, 0
    a = _rim_design(phi)
    rad = np.where(ok, radius, 0.0)
    sol = np.zeros(3)
    for _ in range(2):
        a_ok = a[ok]
        sol = solve_normal(a_ok.T @ a_ok, a_ok.T @ rad[ok])
        res = np.where(ok, rad - a @ sol, 0.0)
        rms = np.sqrt((res @ res) / n_ok)
        keep = ok & (np.abs(res) < max(3 * rms, 0.05))
        n_keep = int(np.count_nonzero(keep))
        if n_keep < 8 or n_keep == n_ok:
            break
        ok, n_ok = keep, n_keep
    return float(sol[1]), float(sol[2]), float(sol[0]), n_ok


def fit_rim_ellipse(phi: np.ndarray, radius: np.ndarray) -> tuple[float, float, float]:
    """Ellipticity of a circle seen in perspective (Sec. 3.2.2) from radii along rays.

    Fits ``radius = R + c1 cos + s1 sin + A cos(2 (phi - tilt))``: a circle squashed into an
    ellipse of axes ``R (1 + eps/2)`` (at ``tilt``) and ``R (1 - eps/2)`` has ``A = eps R / 2``.

    Returns
    -------
    eps, tilt_rev, R : float
    """
    ok = np.isfinite(radius)
    if ok.sum() < 12:
        return 0.0, 0.0, float(np.nanmean(radius)) if ok.any() else 0.0
    w = TWO_PI * phi[ok]
    a = np.column_stack([np.ones(w.size), np.cos(w), np.sin(w), np.cos(2 * w), np.sin(2 * w)])
    sol, *_ = np.linalg.lstsq(a, radius[ok], rcond=None)
    amp = float(np.hypot(sol[3], sol[4]))
    return float(2 * amp / sol[0]), float(np.arctan2(sol[4], sol[3]) / (2 * TWO_PI)), float(sol[0])


def rectify_angles(theta_rev: np.ndarray, eps: float, tilt_rev: float) -> np.ndarray:
    """Image angles to angles on the rotor's plane, undoing the ellipse of :func:`fit_rim_ellipse`."""
    if eps == 0.0:
        return theta_rev
    a = TWO_PI * (np.asarray(theta_rev) - tilt_rev)
    return tilt_rev + np.arctan2(np.sin(a) / (1 - eps / 2), np.cos(a) / (1 + eps / 2)) / TWO_PI


def ellipse_radius_term(phi: np.ndarray, eps: float, tilt_rev: float, radius: float) -> np.ndarray:
    """Second-harmonic radius term ``eps R / 2 cos(2 (phi - tilt))`` of the ellipse."""
    return 0.5 * eps * radius * np.cos(2 * TWO_PI * (np.asarray(phi) - tilt_rev))


def running_nanmedian(x: np.ndarray, width: int, min_count: int = 1) -> np.ndarray:
    """Centred running median over ``width`` samples, NaNs ignored.

    NaN where the window holds fewer than ``min_count`` (at least 1) values that are not NaN.
    """
    h = width // 2
    win = np.lib.stride_tricks.sliding_window_view(np.pad(x, h, constant_values=np.nan), width)
    enough = np.sum(~np.isnan(win), axis=1) >= min_count
    with np.errstate(all="ignore"):
        med = np.nanmedian(np.where(enough[:, None], win, 0.0), axis=1)  # no all-NaN window left to warn about
    return np.where(enough, med, np.nan)


def _reinsch_bands(t: np.ndarray) -> tuple:
    """The band terms of Reinsch's system ``A = R + lam Q^T Q`` at the knots ``t`` (Green and Silverman, Sec. 2.3).

    Returns ``a, b, c`` (column ``j`` of ``Q``, interior knot ``j + 1``: its rows ``j, j + 1, j + 2``),
    ``(r0, r1)`` the diagonal and first super-diagonal of ``R`` (tridiagonal) and ``(q0, q1, q2)``
    the diagonal and first two super-diagonals of ``Q^T Q`` (pentadiagonal): ``q0[j] = (Q^T Q)[j, j]``,
    ``q1[j] = (Q^T Q)[j, j + 1]``, ``q2[j] = (Q^T Q)[j, j + 2]``.
    """
    h = np.diff(t)
    a, c = 1.0 / h[:-1], 1.0 / h[1:]
    b = -a - c
    r = ((h[:-1] + h[1:]) / 3, h[1:-1] / 6)
    q = (a * a + b * b + c * c, b[:-1] * a[1:] + c[:-1] * b[1:], c[:-2] * a[2:])
    return a, b, c, r, q


def smoothing_spline_values(t: np.ndarray, y: np.ndarray, lam: float) -> np.ndarray:
    """Values at the knots of the cubic smoothing spline of ``(t, y)`` (Reinsch's algorithm).

    The natural cubic spline ``g`` minimising ``sum (y_i - g(t_i))^2 + lam * int g''(t)^2 dt``
    (:func:`scipy.interpolate.make_smoothing_spline` with ``lam``, without its per-sample
    Python loop): ``gamma = (R + lam Q^T Q)^-1 Q^T y``, ``g = y - lam Q gamma`` (Green and
    Silverman, 1994, Sec. 2.3), ``R`` tridiagonal, ``Q^T Q`` pentadiagonal: one banded solve.
    :func:`solvers.lib.interp.natural_cubic_spline` of ``(t, g)`` is then the smoothing spline itself.

    Parameters
    ----------
    t : (n,) array, strictly increasing, n >= 3
    y : (n,) or (n, k) array
        One curve, or ``k`` on the same knots (the spline of each column: one factorisation for all).
    lam : float
        Smoothing (units of ``y^2 / (y/t^2)^2 / t``); 0 interpolates.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    a, b, c, (r0, r1), (q0, q1, _) = _reinsch_bands(t)
    bands = (r0 + lam * q0, r1 + lam * q1, lam * c[:-2] * a[2:])  # lam * q2, in the order this function always took
    a, b, c = (v.reshape(v.shape + (1,) * (y.ndim - 1)) for v in (a, b, c))  # y may be (n, k)
    gamma = banded.solve(a * y[:-2] + b * y[1:-1] + c * y[2:], *bands)
    q_gamma = np.zeros(y.shape)
    q_gamma[:-2] += a * gamma
    q_gamma[1:-1] += b * gamma
    q_gamma[2:] += c * gamma
    return y - lam * q_gamma


def smoothing_spline_trace(t: np.ndarray, lams) -> np.ndarray:
    """Trace of the hat matrix of :func:`smoothing_spline_values` for each smoothing in ``lams``.

    ``H = I - lam Q A^-1 Q^T``, ``A = R + lam Q^T Q``, so ``tr H = n - lam tr(A^-1 Q^T Q)``;
    ``Q^T Q`` is pentadiagonal, so only the five central diagonals of ``A^-1`` are needed,
    which the recursion of Hutchinson and de Hoog (1985) gives from ``A = L D L^T`` in O(n)
    (exact for any spacing of ``t``, unlike the equivalent filter of equally spaced samples).
    The recursion runs once for all ``lams`` at a time.

    Parameters
    ----------
    t : (n,) array, strictly increasing, n >= 5
    lams : sequence of float

    Returns
    -------
    (len(lams),) array
    """
    t = np.asarray(t, float)
    lams = np.atleast_1d(np.asarray(lams, float))
    _, _, _, (r0, r1), (b0, b1, b2) = _reinsch_bands(t)
    m = t.size - 2
    k = lams.size
    f = banded.ldl(r0[:, None] + lams * b0[:, None], r1[:, None] + lams * b1[:, None], lams * b2[:, None])
    d = f.d
    l1 = np.zeros((m, k))  # L[j + 1, j]
    l2 = np.zeros((m, k))  # L[j + 2, j]
    l1[:-1], l2[:-2] = f.l1, f.l2
    # band of S = A^-1 from the bottom: S = D^-1 L^-1 + (I - L^T) S
    s00 = np.zeros((m + 2, k))  # S[j, j]
    s01 = np.zeros((m + 2, k))  # S[j, j + 1]
    s02 = np.zeros((m + 2, k))  # S[j, j + 2]
    inv_d = 1.0 / d
    for j in range(m - 1, -1, -1):
        p, q = l1[j], l2[j]
        s01[j] = -(p * s00[j + 1] + q * s01[j + 1])
        s02[j] = -(p * s01[j + 1] + q * s00[j + 2])
        s00[j] = inv_d[j] - p * s01[j] - q * s02[j]
    tr_sb = (s00[:m] * b0[:, None]).sum(0) + 2 * (s01[:m - 1] * b1[:, None]).sum(0) + 2 * (s02[:m - 2] * b2[:, None]).sum(0)
    return t.size - lams * tr_sb
