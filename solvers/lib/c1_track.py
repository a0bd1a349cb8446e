"""Reading a C1 video: locating the rotor, calibrating it on the still frames, streaming the measurements.

Two passes over the video's luma (:func:`harness.io.iter_frames`), which a
:class:`FrameStream` decodes only once (without one, each pass decodes):

1. :func:`locate_rotor` reads the first frames (the rotor is still at the
   start of a SURVISHNO video, Sec. 3.3.2), averages the still ones, finds
   the rotation centre by the largest inscribed white circle (Sec. 3.2.3),
   the rotor's extent, the blade and hole counts (angular spectrum of the
   rings), the measurement rings with their thresholds and edge offsets, and
   the rings that carry singular features (screw mark, stain).
2. :func:`track_video` measures the crop around the rotor only and, per
   frame, re-centres (circle fit of the hub rim), samples every ring in one ``remap``,
   detects the sub-pixel blade edges and the rotation of the singular
   features. Per-frame fits are left to the solvers (:mod:`solvers.lib.c1_speed`).

Decoding runs in a background thread (PyAV releases the GIL), so the
numpy work of frame ``j`` overlaps the decoding of the next frames, and the
decoder runs on (up to :data:`READ_AHEAD_BYTES` ahead) while pass 1 works.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np

from harness import io
from harness.errors import HarnessError

from solvers.lib import c1_motion
from solvers.lib.filters import median_few
from solvers.lib.c1_core import (TWO_PI, circle_offsets, circular_mean, dominant_count, fit_circle_shift,
                             ellipse_radius_term, fit_rim_ellipse, inscribed_circle, layout_edges, n_samples_for,
                             otsu_threshold, outward_edges, plane_offsets, ray_offsets, rectify_angles, ring_edges,
                             solve_normal, LatticeFits, LatticeTracker, RingLayout, sample_bilinear, singular_filter)

#: Fewest frames a C1 video must have (still start, then motion).
MIN_FRAMES = 10
#: Samples per pixel of arc on the blade rings (2 lowers E by only ~4 % on the tiny video, at a cost).
RING_OVERSAMPLING = 1
#: Seconds the singular feature is tracked after it first moves, when not on all frames.
MARK_AFTER_START_S = 4.0
#: Largest ellipticity of the hub rim accepted as a rotor seen in perspective.
MAX_ELLIPSE = 0.25
#: Bright regions tried, largest first, when looking for the rotor.
MAX_CANDIDATES = 3
#: Radial step of the rim rays (px).
RIM_STEP_PX = 1.0
#: Most rings used to track the singular feature.
MAX_MARK_RINGS = 6
#: Most circle fits of the hub rim per frame, each from the centre the previous one found.
RIM_PASSES = 3
#: A frame whose rim is found within this (px, each axis) of the last centre is a steady camera's: one fit.
RIM_STEADY_PX = 1.0
#: A rim fit that moves the centre by less than this (px, each axis) ends the passes.
RIM_SETTLED_PX = 0.25
#: A rim fit is accepted only on at least this share of the rays through a gap on the frames found before
#: (the median of the last :data:`RIM_COUNT_SPAN`): from a wrong centre a few rays still cross an edge
#: (a hole's, a blade's) and a fit on them would hold the wrong centre frame after frame.
RIM_LEAST_SHARE = 0.5
#: Frames whose rays through a gap give the usual count.
RIM_COUNT_SPAN = 31
#: Frames read to find the still start.
STILL_PROBE_S = 0.5


@dataclasses.dataclass
class Ring:
    """A measurement circle: radius (px), samples, threshold, per-polarity lattice offset (rev)."""

    rho: float
    n: int
    thr: float
    count: int
    offset_rise: float
    offset_fall: float


@dataclasses.dataclass
class Geometry:
    """What the still frames tell about the rotor (full-frame pixel coordinates)."""

    width: int
    height: int
    fps_hz: float
    n_frames: int
    cx: float
    cy: float
    r_disc: float
    r_out: float
    thr: float
    n_blades: int
    n_holes: int | None
    rings: list[Ring]
    mark_radii: np.ndarray
    mark_n: int
    mark_ref_spec: np.ndarray | None
    mark_angle_rev: float
    mark_rho: float
    crop: tuple[int, int, int, int]
    n_still: int
    ellipse_eps: float = 0.0
    ellipse_tilt_rev: float = 0.0
    r_tip: float = 0.0
    rim_inner: float = 0.0
    strips: tuple | None = None  # the static background's strips above and below the rotor (c1_motion.Strip)

    def summary(self) -> dict:
        return {"centre_px": [round(self.cx, 3), round(self.cy, 3)], "r_disc_px": round(self.r_disc, 2),
                "r_out_px": round(self.r_out, 2), "n_blades": self.n_blades, "n_holes": self.n_holes,
                "ring_radii_px": [round(r.rho, 2) for r in self.rings],
                "mark_radii_px": [round(float(r), 2) for r in self.mark_radii],
                "crop_xywh": list(self.crop), "still_frames": self.n_still,
                "ellipse_eps": round(float(self.ellipse_eps), 5),
                "ellipse_tilt_rev": round(float(self.ellipse_tilt_rev), 4), "r_tip_px": round(self.r_tip, 2)}


def _still_mean(path: Path, n_probe: int, stream: FrameStream | None = None) -> tuple[np.ndarray, int]:
    """Mean of the leading still frames (at least the first one) and their number.

    A frame is still while its difference from frame 0 (every 4th pixel) is no larger on
    the edges of frame 0 than on its flat parts: noise is everywhere alike, motion shows
    on the edges first.
    """
    acc = f0 = edge = flat = None
    n_still, moving = 0, False
    frames = io.iter_frames(path, gray=True, stop=n_probe) if stream is None else stream.first(n_probe)
    for _, _, im in frames:
        sub = im[::4, ::4].astype(np.float32)
        if f0 is None:
            f0, acc, n_still = sub, im.astype(np.float32), 1
            grad = np.hypot(*np.gradient(f0))
            edge, flat = grad >= np.percentile(grad, 90), grad <= np.percentile(grad, 50)
            continue
        d = np.abs(sub - f0)
        if moving or d[edge].mean() > 2.0 * d[flat].mean() + 2.0:
            moving = True
            continue
        acc += im
        n_still += 1
    return acc / n_still, n_still


def _rings_profiles(img, cx, cy, radii, n=None, eps: float = 0.0, tilt_rev: float = 0.0):
    """Profiles of rings of the given radii (``n`` samples each, or one per pixel), in one remap.

    ``eps``, ``tilt_rev``: rings that are circles on the rotor's plane (the view's ellipse).
    """
    sizes = np.array([n or n_samples_for(r) for r in radii], int)
    ring = np.repeat(np.arange(sizes.size), sizes)
    # each ring's angles k / n (rev), as circle_offsets makes them, for all rings at once
    th = (np.arange(sizes.sum()) - np.repeat(np.cumsum(sizes) - sizes, sizes)) / sizes[ring]
    dx, dy = plane_offsets(np.asarray(radii, float)[ring], th, eps, tilt_rev)
    vals = sample_bilinear(img, cx + dx, cy + dy)
    return np.split(vals, np.cumsum(sizes)[:-1])


def _centre_by_inscribed_circle(mean: np.ndarray, guess: tuple[float, float], size: float, thr: float):
    """Largest inscribed white circle (Sec. 3.2.3), coarse to fine: 40 px, x3 per level, then full resolution."""
    f = min(1.0, 40.0 / size)
    img = cv2.resize(mean, None, fx=f, fy=f, interpolation=cv2.INTER_AREA) if f < 1 else mean
    cx, cy, r = inscribed_circle(img, (guess[0] * f, guess[1] * f), thr, search_px=max(3, int(0.15 * size * f)),
                                 r_max=size * f)
    while f < 1:
        g = min(1.0, 3 * f)
        k = g / f
        img = cv2.resize(mean, None, fx=g, fy=g, interpolation=cv2.INTER_AREA) if g < 1 else mean
        last = g == 1.0
        # resize maps pixel centres by (x + 0.5) * k - 0.5
        cx, cy, r = inscribed_circle(img, ((cx + 0.5) * k - 0.5, (cy + 0.5) * k - 0.5), thr,
                                     search_px=1.5 if last else 1.5 * k + 1, step_px=0.25 if last else 1.0,
                                     r_min=max(2.0, (r - 1.5) * k), r_max=(r + 1.5) * k + 1,
                                     r_step=0.25 if last else 0.5)
        f = g
    if f == 1.0 and 40.0 / size >= 1:  # the image was small: refine at sub-pixel steps
        cx, cy, r = inscribed_circle(mean, (cx, cy), thr, search_px=1.5, step_px=0.25, r_min=max(2.0, r - 2),
                                     r_max=r + 2, r_step=0.25)
    return cx, cy, r


def locate_rotor(path: str | Path, *, n_rings: int = 4, ring_span: tuple[float, float] = (0.12, 0.8),
                 stream: FrameStream | None = None) -> Geometry:
    """Find and calibrate the rotor on the still start of a C1 video.

    Parameters
    ----------
    path : path-like
        The video.
    n_rings : int
        Number of blade measurement rings (1: a single ring in the middle of the blades).
    ring_span : (float, float)
        Fractions of the blade band ``[r_disc, r_out]`` spanned by the rings.
    stream : FrameStream, optional
        The video's frames already decoding (then read once for both passes).

    Raises
    ------
    HarnessError
        Too short, or no rotor (no contrast, no white disc, no periodic blades).
    """
    with opencv_single_thread():
        return _locate_rotor(Path(path), n_rings, ring_span, stream)


def _locate_rotor(path: Path, n_rings: int, ring_span: tuple[float, float], stream: FrameStream | None) -> Geometry:
    """The body of :func:`locate_rotor`."""
    info = io.probe(path)
    if info.n_frames < MIN_FRAMES:
        raise HarnessError(f"too short for C1: {info.n_frames} frames, at least {MIN_FRAMES} needed", path=path,
                           hint="give the whole fan video (still start, then the run)")
    n_probe = min(info.n_frames, max(3, int(round(STILL_PROBE_S * info.fps_hz))))
    mean, n_still = _still_mean(path, n_probe, stream)
    lo, hi = np.percentile(mean, [1, 99])
    if hi - lo < 40:
        raise HarnessError("no rotor found: the first frames have no contrast (uniform image)", path=path,
                           hint="C1 needs a bright rotor on a dark background")
    thr = otsu_threshold(mean)
    mask = (mean > thr).astype(np.uint8)
    n_lab, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n_lab < 2:
        raise HarnessError("no rotor found: nothing bright in the first frames", path=path)
    order = 1 + np.argsort(-stats[1:, cv2.CC_STAT_AREA])
    candidates = [k for k in order[:MAX_CANDIDATES]
                  if stats[k, cv2.CC_STAT_AREA] >= 300
                  and max(stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT]) >= 24]
    if not candidates:
        raise HarnessError(f"no rotor found: the largest bright region is {stats[order[0], cv2.CC_STAT_AREA]} px",
                           path=path)
    first_error = None
    for k in candidates:  # the largest bright regions in turn: a bright stand or drill may be larger
        size = 0.5 * max(stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT])
        try:
            return _locate_in_region(path, info, mean, thr, (float(cents[k][0]), float(cents[k][1])), size,
                                     n_still, n_rings, ring_span)
        except HarnessError as exc:
            first_error = first_error or exc
    raise first_error


def _locate_in_region(path: Path, info, mean: np.ndarray, thr: float, guess: tuple[float, float], size: float,
                      n_still: int, n_rings: int, ring_span: tuple[float, float]) -> Geometry:
    """:func:`locate_rotor` on one bright region (centroid ``guess``, half-size ``size`` px)."""
    cx, cy, r_disc = _centre_by_inscribed_circle(mean, guess, size, thr)
    if r_disc < 4:
        raise HarnessError("no rotor found: no white disc at the centre of the bright region", path=path)
    # Perspective (Sec. 3.2.2): the hub rim's second harmonic along rays through the gaps.
    phi_r, r_r, dx_r, dy_r = ray_offsets(r_disc, max(3.0, 0.06 * r_disc), min(256, n_samples_for(r_disc)))
    _, rim_rad = outward_edges(sample_bilinear(mean, cx + dx_r, cy + dy_r), r_r, thr)
    eps, tilt, _ = fit_rim_ellipse(phi_r, rim_rad)
    if abs(eps) > MAX_ELLIPSE:
        raise HarnessError(f"no rotor found: the white disc is not round (ellipticity {eps:.2f})", path=path)
    # Radial analysis: extent, counts, rings.
    radii = np.arange(1.5, 1.4 * size, max(1.0, size / 120))  # about 170 rings whatever the scale
    profs = _rings_profiles(mean, cx, cy, radii)
    white = np.array([np.mean(p > thr) for p in profs])
    outside = np.flatnonzero((radii > r_disc) & (white < 0.03))
    r_out = float(radii[outside[0]] if outside.size else radii[-1])
    counts = [dominant_count(p) for p in profs]
    band = [(r, k, s) for r, (k, s) in zip(radii, counts) if r_disc + 1 < r < r_out - 1 and s > 0.6 and k >= 3]
    if not band:
        raise HarnessError("no rotor found: no periodic blades around the white disc", path=path)
    ks, nk = np.unique([k for _, k, _ in band], return_counts=True)
    n_blades = int(ks[np.argmax(nk)])
    inner = [(r, k, s, float(np.std(p))) for r, (k, s), p in zip(radii, counts, profs)
             if 0.25 * r_disc < r < r_disc - 1 and s > 0.5]
    n_holes = None
    if inner:
        amp = max(a for *_, a in inner)
        ks, nk = np.unique([k for _, k, _, a in inner if a > 0.5 * amp], return_counts=True)
        n_holes = int(ks[np.argmax(nk)])
    # Measurement rings in the blade band.
    good = np.array([r for r, k, s in band if k == n_blades])
    b_lo, b_hi = good.min(), good.max()
    fr = np.linspace(*ring_span, n_rings) if n_rings > 1 else np.array([0.5 * sum(ring_span)])
    rings = []
    for r in b_lo + fr * (b_hi - b_lo):
        prof = _rings_profiles(mean, cx, cy, [r], RING_OVERSAMPLING * n_samples_for(r))[0]
        p5, p95 = np.percentile(prof, [5, 95])
        t = 0.5 * (p5 + p95)
        th, pol = ring_edges(prof, t)
        th = rectify_angles(th, eps, tilt)
        per = 1.0 / n_blades
        if th.size != 2 * n_blades:
            continue
        rings.append(Ring(float(r), prof.size, float(t), n_blades, circular_mean(th[pol > 0], per),
                          circular_mean(th[pol < 0], per)))
    if not rings:
        raise HarnessError("no rotor found: the blades are not cleanly separated on any circle", path=path)
    mark_radii, mark_n, ref_spec, mark_angle, mark_rho = _singular_feature(mean, cx, cy, r_disc, n_blades, n_holes,
                                                                           eps, tilt)
    r_tip = c1_motion.tip_radius(mean, cx, cy, r_out, thr)
    rim_inner = c1_motion.white_annulus_inner_px(mean, cx, cy, r_disc, thr, eps, tilt)
    strips = c1_motion.matched_strips(mean, cx, cy, r_out)
    # Crop with room for the centre's drift and a hand-held camera's shake.
    half = int(np.ceil(r_out + 4 + 0.15 * r_out))
    x0, y0 = max(0, int(cx) - half), max(0, int(cy) - half)
    x1, y1 = min(info.width, int(cx) + half + 2), min(info.height, int(cy) + half + 2)
    crop = (x0, y0, x1 - x0, y1 - y0)
    geo = Geometry(info.width, info.height, info.fps_hz, info.n_frames, cx, cy, r_disc, r_out, thr, n_blades,
                   n_holes, rings, mark_radii, mark_n, ref_spec, mark_angle, mark_rho, crop, n_still, eps, tilt, r_tip, rim_inner, strips)
    return geo


def _singular_feature(mean: np.ndarray, cx: float, cy: float, r_disc: float, n_blades: int, n_holes: int | None,
                      eps: float = 0.0, tilt_rev: float = 0.0):
    """Rings inside the disc whose energy lies outside the blade and hole periodicities (Sec. 3.3.1, M1/M2).

    The rings are circles on the rotor's plane (the view's ellipse ``eps``, ``tilt_rev`` undone):
    an image circle would cut the disc's round features (hub, holes, screw) at radii that change
    twice a turn, a pattern fixed in the image, half-turn periodic, that no count filter removes
    and that outweighs the feature under a strong ellipse (the shift then jumps by half a turn).

    Returns
    -------
    mark_radii, mark_n, ref_spec, mark_angle_rev, mark_rho
        The rings tracked (one contiguous group around the strongest, at most
        :data:`MAX_MARK_RINGS`), their samples, their filtered reference spectra (None: no
        feature), the feature's angle and mean radius on the still frames.
    """
    mark_n = n_samples_for(r_disc, 128)
    m_radii = np.arange(1.5, r_disc - 0.5, 1.0)
    m_prof = np.array(_rings_profiles(mean, cx, cy, m_radii, mark_n, eps, tilt_rev))
    spec = np.fft.rfft(m_prof, axis=1)
    sing = singular_filter(spec, (n_blades, n_holes or 0))
    e_sing = np.sum(np.abs(sing[:, 1:mark_n // 4]) ** 2, axis=1)
    e_tot = np.sum(np.abs(spec[:, 1:]) ** 2, axis=1) + 1e-9
    sel = np.zeros(m_radii.size, bool)
    if e_sing.max() > 0:
        sel = (e_sing > 0.15 * e_sing.max()) & (e_sing / e_tot > 0.3)
    if sel.any():  # the contiguous group of rings around the strongest one: one feature, little skew
        top = int(np.argmax(np.where(sel, e_sing, -1)))
        lo_i, hi_i = top, top
        while lo_i > 0 and sel[lo_i - 1]:
            lo_i -= 1
        while hi_i < sel.size - 1 and sel[hi_i + 1]:
            hi_i += 1
        sel = np.zeros_like(sel)
        sel[np.unique(np.linspace(lo_i, hi_i, min(MAX_MARK_RINGS, hi_i - lo_i + 1)).round().astype(int))] = True
    mark_radii, ref_spec, mark_angle, mark_rho = m_radii[sel], None, 0.0, 0.0
    if sel.any():  # resampled at about 2 samples per pixel of the largest selected ring
        mark_n = max(64, 1 << int(np.ceil(np.log2(2 * TWO_PI * mark_radii.max()))))
        spec = np.fft.rfft(np.array(_rings_profiles(mean, cx, cy, mark_radii, mark_n, eps, tilt_rev)), axis=1)
        ref_spec = singular_filter(spec, (n_blades, n_holes or 0))
        ref_spec[:, mark_n // 4:] = 0
        resid = np.fft.irfft(ref_spec, mark_n)
        w = np.sum(resid ** 2, axis=1)
        mark_rho = float(np.sum(w * mark_radii) / np.sum(w))
        k = int(np.argmax(np.sum(resid ** 2, axis=0)))
        mark_angle = k / mark_n
    return mark_radii, mark_n, ref_spec, mark_angle, mark_rho


def rim_rays(geo: "Geometry", half_width_px: float | None = None):
    """Rays across the hub's rim (the inscribed circle), for tracking the centre frame by frame.

    ``half_width_px``: half their length (default 6 % of the hub's radius, at least 3 px: the precise rays).
    """
    w = max(3.0, 0.06 * geo.r_disc) if half_width_px is None else half_width_px
    return ray_offsets(geo.r_disc, w, min(96, n_samples_for(geo.r_disc)), dr=RIM_STEP_PX)


def rim_reach_px(geo: "Geometry") -> float:
    """Half the length of the long rim rays (px), which find the rim after a large step of the centre.

    The rays start where the hub is white all round (``Geometry.rim_inner``, measured on the still
    frames: inside it lie the holes and the screw), at most a quarter of the hub's radius in, and
    reach as far out; at least the precise rays' (:func:`rim_rays`). Their crossings are less precise
    (more of them graze a blade's edge), so only the first pass of a frame uses them.
    """
    short = max(3.0, 0.06 * geo.r_disc)
    if geo.rim_inner <= 0:
        return short
    return max(short, min(0.25 * geo.r_disc, geo.r_disc - geo.rim_inner))


def rim_centre_shift(profiles: np.ndarray, phi: np.ndarray, r: np.ndarray, thr: float,
                     ellipse_term: np.ndarray | float = 0.0) -> tuple[float, float, int]:
    """Image shift (columns, rows) of the hub rim's centre from the rays' origin, and rays used.

    The rim is where the inscribed white circle touches the gaps between the blades (Sec.
    3.2.3). Unlike a centroid, it is not moved by the rolling shutter: every point of a
    rotor turning about a fixed centre is seen at its true radius, only at another angle.
    ``ellipse_term`` (the view's ellipse, fixed in the image) is removed from the radii first.
    """
    valid, rad = outward_edges(profiles, r, thr)
    ex, ey, _, n = fit_circle_shift(phi, rad - ellipse_term)
    return ex, -ey, n


class RimTracker:
    """:func:`rim_centre_shift` for one video's fixed rays, streamlined for the per-frame loop.

    The same crossings and the same robust circle fit, computed on the rays through a gap only
    (the others are dropped before any arithmetic), with the design matrix made once.
    """

    def __init__(self, phi: np.ndarray, r: np.ndarray, thr: float, ellipse_term: np.ndarray | float = 0.0):
        self.thr = float(thr)
        # p < thr for the integer values of uint8 profiles is p < ceil(thr): an integer compare
        self.thr_u8 = np.uint16(min(256, max(0, math.ceil(self.thr))))
        self.r0, self.dr = float(r[0]), float(r[1] - r[0])
        self.ell = np.broadcast_to(np.asarray(ellipse_term, float), phi.shape).copy()
        self.a = np.column_stack([np.ones(phi.size), np.cos(TWO_PI * phi), np.sin(TWO_PI * phi)])

    def shift(self, profiles: np.ndarray) -> tuple[float, float, int]:
        """Image shift (columns, rows) of the rim's centre and rays used, as :func:`rim_centre_shift`."""
        return self.fit(*self.radii(profiles))

    def radii(self, profiles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rays through a gap (their indices) and the rim's radius on each, the ellipse's term removed."""
        thr = self.thr
        below = profiles < self.thr_u8 if profiles.dtype == np.uint8 else profiles < thr
        rows = np.flatnonzero(below[:, -1] & ~below[:, 0])
        if rows.size < 8:
            return rows[:0], np.empty(0)
        k = np.argmax(below[rows], axis=1)
        p1 = profiles[rows, k].astype(float)
        p0 = profiles[rows, k - 1].astype(float)  # k >= 1: the inner end is bright
        # p0 >= thr > p1 (the first dark sample and the bright one before it): frac lies in [0, 1) and
        # the division is by a positive number, without a clip or an error state to set
        frac = (p0 - thr) / (p0 - p1)
        rad = self.r0 + (k - 1 + frac) * self.dr - self.ell[rows]
        fin = np.isfinite(rad)
        if not fin.all():
            rows, rad = rows[fin], rad[fin]
        return rows, rad

    def fit(self, rows: np.ndarray, rad: np.ndarray) -> tuple[float, float, int]:
        """The robust circle fit of :meth:`radii`'s rays: image shift (columns, rows) and rays used."""
        a = self.a[rows]
        n_ok = rows.size
        if n_ok < 8:
            return 0.0, 0.0, 0
        sol = None
        for _ in range(2):
            sol = solve_normal(a.T @ a, a.T @ rad)
            res = rad - a @ sol
            rms = np.sqrt((res @ res) / n_ok)
            keep = np.abs(res) < max(3 * rms, 0.05)
            n_keep = int(np.count_nonzero(keep))
            if n_keep < 8 or n_keep == n_ok:
                break
            a, rad, n_ok = a[keep], rad[keep], n_keep
        return float(sol[1]), -float(sol[2]), n_ok


def rim_least_rays(counts: list[int]) -> int:
    """Fewest rays through a gap a frame's rim fit must rest on: :data:`RIM_LEAST_SHARE` of the usual count.

    ``counts``: the rays through a gap of each frame found so far (the usual count is the median of the
    last :data:`RIM_COUNT_SPAN`); 8, a circle fit's own least, before any.
    """
    if not counts:
        return 8
    return max(8, int(RIM_LEAST_SHARE * median_few(counts[-RIM_COUNT_SPAN:])))


def _rim_search(img: np.ndarray, start: tuple[float, float], rays: tuple, least: int, steady: bool = False):
    """The hub rim's centre in one frame, fitted from ``start`` (crop px): the passes of :func:`_track`.

    ``rays``: ``(tracker, dx, dy, half_length)`` of the first pass's rays, then the precise ones (the
    last). ``steady``: one fit, found when it stays within :data:`RIM_STEADY_PX` of ``start``; otherwise
    up to :data:`RIM_PASSES` fits, each from the last one's centre, found when the last is the precise
    rays' and moves the centre by less than their half length. A fit on fewer than ``least`` rays
    through a gap finds nothing.

    Returns
    -------
    found, cx, cy, ox, oy, rows, rad
        Whether the rim was found, the centre, the last pass's origin, its rays through a gap and their
        radii about the origin.
    """
    precise = rays[-1]
    ccx, ccy = start
    found, k, current = False, 0, rays[0]
    while k < (1 if steady else RIM_PASSES):
        tracker, rx, ry, half = current
        ox, oy = ccx, ccy
        rim = cv2.remap(img, rx + np.float32(ox), ry + np.float32(oy), interpolation=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
        rows, rad = tracker.radii(rim)
        sx, sy, n_rim = tracker.fit(rows, rad)
        k += 1
        reach = RIM_STEADY_PX if steady else 2 * half
        # beyond the rays' half length a fit is short of the step, but in its direction: the next pass ends it
        found = n_rim >= least and abs(sx) < reach and abs(sy) < reach
        if not found:
            break
        ccx, ccy, current = ox + sx, oy + sy, precise
        if tracker is precise[0] and abs(sx) < RIM_SETTLED_PX and abs(sy) < RIM_SETTLED_PX:
            break  # the precise rays agree with where the centre is
    found = found and (steady or (tracker is precise[0] and abs(sx) < half and abs(sy) < half))
    return found, ccx, ccy, ox, oy, rows, rad


class MarkTracker:
    """The singular feature's rotation per frame: :func:`solvers.lib.c1_core.circular_shift` with the filter made once."""

    def __init__(self, ref_spec: np.ndarray, n: int, counts: tuple[int, ...]):
        self.ref, self.n = ref_spec, n
        keep = singular_filter(np.ones((1, n // 2 + 1)), counts)[0]
        keep[n // 4:] = 0
        self.keep = keep
        self.conj_ref = np.conj(ref_spec)
        self.e_ref = float(np.sum(np.abs(ref_spec) ** 2))

    def shift(self, patch: np.ndarray) -> tuple[float, float]:
        """Rotation (rev, in [-0.5, 0.5)) and quality of the rings ``patch`` (n_rings, n) against the reference."""
        s, q = self.shifts(patch[None])
        return float(s[0]), float(q[0])

    def shifts(self, patches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`shift` of many frames' rings ``patches`` (n_frames, n_rings, n) at once: rotations and qualities.

        The transforms of all frames in one call each (the same values as frame by frame), the peak's
        parabola vectorised over the frames.
        """
        n = self.n
        spec = np.fft.rfft(patches, axis=2)
        spec *= self.keep
        cross = np.fft.irfft((self.conj_ref * spec).sum(axis=1), n)
        f = np.arange(cross.shape[0])
        k = np.argmax(cross, axis=1)
        c0, cm, cp = (cross[f, i].astype(float) for i in (k, k - 1, (k + 1) % n))
        den = cm - 2 * c0 + cp
        frac = np.zeros(f.size)
        peak = den < 0
        frac[peak] = 0.5 * (cm[peak] - cp[peak]) / den[peak]
        power = np.array([float(np.vdot(sp, sp).real) for sp in spec])
        e1 = np.sqrt(self.e_ref * power) * 2 / n
        sh = (k + frac) / n
        quality = np.zeros(f.size)
        np.divide(c0, e1, out=quality, where=e1 > 0)
        return sh - np.floor(sh + 0.5), quality


@dataclasses.dataclass
class Track:
    """Per-frame measurements of :func:`track_video` (full-frame pixel coordinates)."""

    t_s: np.ndarray            # frame times
    centre: np.ndarray         # (n, 2) rotation centre per frame
    edge_frame: np.ndarray     # frame index of each edge
    edge_theta: np.ndarray     # edge angle minus its ring/polarity offset (rev, mod 1/B)
    edge_x: np.ndarray         # image column of each edge
    edge_ring: np.ndarray      # ring index of each edge
    mark_shift: np.ndarray     # rotation of the singular features since the still frames (rev, wrapped)
    mark_quality: np.ndarray   # normalised correlation at the peak
    mark_x: np.ndarray         # image column where the singular feature was seen
    fits: LatticeFits | None = None  # per-frame lattice fits made while streaming
    edge_phi: np.ndarray | None = None    # image angle of each edge on its ring about the frame's centre (rev)
    ray_frame: np.ndarray | None = None   # frame of each outline ray (hub rim, blade tips: solvers.lib.c1_motion)
    ray_phi: np.ndarray | None = None     # its angle (rev)
    ray_radius: np.ndarray | None = None  # its outline's radius about the frame's centre, ellipse removed (px)
    ray_kind: np.ndarray | None = None    # c1_motion.RIM or c1_motion.TIP
    roll_frame: np.ndarray | None = None  # frame of each roll sample from the static background (c1_motion)
    roll_x: np.ndarray | None = None      # its column
    roll_rad: np.ndarray | None = None    # the camera's roll there (rad, counter-clockwise as displayed)
    motion_fits: tuple | None = None      # c1_motion.fit_motions of the outline rays, made while streaming


#: Bytes of decoded frames the background decoder may hold ahead: it decodes on while the
#: rotor is located on the first frames (about 0.1-0.2 s of decoding at 540x960 or 1080x1920).
READ_AHEAD_BYTES = 48 << 20


class FrameStream:
    """A video's full luma frames, decoded once from the start in a background thread, for both passes.

    :func:`locate_rotor` reads the first frames (:meth:`first`, kept) while the decoder runs on
    (up to :data:`READ_AHEAD_BYTES` ahead); :func:`track_video` then iterates all of them, the
    kept ones first (the first ``stop`` frames only, if given). Use as a context manager (or
    :meth:`close`) to stop the decoder early.
    """

    def __init__(self, path: str | Path, stop: int | None = None):
        self._it = io.read_ahead(io.iter_frames(path, gray=True, stop=stop), None, READ_AHEAD_BYTES)
        self._head: list = []
        self._done = False

    def first(self, n: int) -> list:
        """The first ``n`` frames ``(j, t_s, image)`` (fewer if the video is shorter)."""
        while not self._done and len(self._head) < n:
            item = next(self._it, None)
            if item is None:
                self._done = True
                break
            self._head.append(item)
        return self._head[:n]

    def __iter__(self):
        head, self._head = self._head, []
        yield from head
        if not self._done:
            yield from self._it

    def close(self) -> None:
        self._it.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _remap_block(dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Offsets as remap maps: remap's maps must be narrower than 32767 columns, so a padded 2-D block."""
    n = dx.size
    cols = max(1, min(n, 4096))
    rows = -(-n // cols)
    map_x = np.zeros(rows * cols, np.float32)
    map_y = np.zeros(rows * cols, np.float32)
    map_x[:n], map_y[:n] = dx, dy
    return map_x.reshape(rows, cols), map_y.reshape(rows, cols), n


def track_video(path: str | Path, geo: Geometry, *, mark_all_frames: bool = True,
                fitter: LatticeTracker | None = None, stream: FrameStream | None = None) -> Track:
    """Stream the video's crop and measure every frame (edges, singular-feature rotation, centre).

    ``mark_all_frames`` False tracks the singular feature only through the start-up
    (:data:`MARK_AFTER_START_S` after it first moves), which is all the scan-direction vote needs.
    ``fitter`` (a :class:`solvers.lib.c1_core.LatticeTracker`) is fed each frame's edges as they come,
    so the per-frame fits overlap the decoding; ``Track.fits`` then holds them.
    ``stream`` (the :class:`FrameStream` given to :func:`locate_rotor`) supplies the full frames,
    which are measured on their crop without copying; without it the crop is decoded anew.
    """
    with opencv_single_thread():
        return _track(path, geo, mark_all_frames, fitter, stream)


@contextlib.contextmanager
def opencv_single_thread():
    """Run the block with OpenCV's thread pool off (one thread), restored after.

    The remaps and resizes of a C1 video's analysis are small: OpenCV's pool costs more than it gives,
    and while a :class:`FrameStream` decodes, the decoder's threads have the other cores (a pool's
    workers would only take CPU from them, about a quarter of :func:`locate_rotor`'s).
    """
    cv_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(cv_threads)


def _track(path: Path, geo: Geometry, mark_all_frames: bool, fitter: LatticeTracker | None,
           stream: FrameStream | None = None) -> Track:
    """The body of :func:`track_video`: layout of the samples, then one loop over the frames."""
    x0, y0, w, h = geo.crop
    offs = []
    for ring in geo.rings:
        th, dx, dy = circle_offsets(ring.rho, ring.n)
        offs.append((th, dx, dy))
    if geo.mark_ref_spec is not None:  # circles on the rotor's plane, as on the still frames
        m_dx, m_dy = plane_offsets(geo.mark_radii[:, None], np.arange(geo.mark_n) / geo.mark_n, geo.ellipse_eps,
                                   geo.ellipse_tilt_rev)
        offs.append((None, m_dx.ravel(), m_dy.ravel()))
    all_dx = np.concatenate([o[1] for o in offs]).astype(np.float32)
    all_dy = np.concatenate([o[2] for o in offs]).astype(np.float32)
    map_x, map_y, n_map = _remap_block(all_dx, all_dy)
    # the rim's rays: long ones for a frame's first fit (a shaking camera's step), then the precise ones
    passes = []
    for half in (rim_reach_px(geo), None):
        phi_rim, r_rim, rdx, rdy = rim_rays(geo, half)
        rim_ellipse = ellipse_radius_term(phi_rim, geo.ellipse_eps, geo.ellipse_tilt_rev, geo.r_disc)
        passes.append((RimTracker(phi_rim, r_rim, geo.thr, rim_ellipse), rdx.astype(np.float32),
                       rdy.astype(np.float32), float(r_rim[-1] - geo.r_disc)))
    wide, precise = passes
    if wide[3] <= precise[3]:  # no room for longer rays: the precise ones only
        wide = None
    cos_rim, sin_rim = np.cos(TWO_PI * phi_rim), np.sin(TWO_PI * phi_rim)
    if geo.r_tip > 0:  # the blade tips: the centre's motion across the rotor's columns (solvers.lib.c1_motion)
        phi_tip, r_tip, tdx, tdy = c1_motion.tip_rays(geo.r_tip)
        tip_x, tip_y = tdx.astype(np.float32), tdy.astype(np.float32)
        tip_tracker = RimTracker(phi_tip, r_tip, geo.thr,
                                 ellipse_radius_term(phi_tip, geo.ellipse_eps, geo.ellipse_tilt_rev, geo.r_tip))
    lay = RingLayout([r.n for r in geo.rings], [r.thr for r in geo.rings])
    n_ring_samples = lay.ring.size
    # the blade rings alone, for the frames whose singular feature is not tracked
    ring_x, ring_y, _ = _remap_block(all_dx[:n_ring_samples], all_dy[:n_ring_samples])
    rho = np.array([r.rho for r in geo.rings])
    off_rise = np.array([r.offset_rise for r in geo.rings])
    off_fall = np.array([r.offset_fall for r in geo.rings])
    counts = (geo.n_blades, geo.n_holes or 0)
    marker = None if geo.mark_ref_spec is None else MarkTracker(geo.mark_ref_spec, geo.mark_n, counts)
    prev_c = (geo.cx - x0, geo.cy - y0)
    step = (0.0, 0.0)
    rim_counts: list[int] = []  # rays through a gap of each frame whose rim was found
    js, ts, centres, e_f, e_t, e_x, e_r, m_s, m_q = [], [], [], [], [], [], [], [], []
    e_p, r_p, r_r, r_k = [], [], [], []  # r_k: each frame's count of rays of each kind
    started, mark_until = None, geo.n_frames
    if stream is None:
        frames = ((j, t_s, img, None) for j, t_s, img in io.read_ahead(io.iter_frames(path, gray=True, crop=geo.crop),
                                                                        16))
    else:  # full frames: the crop is a view (remap reads through its row stride)
        frames = ((j, t_s, full[y0:y0 + h, x0:x0 + w], full) for j, t_s, full in stream)
    strips = geo.strips if stream is not None else None  # the background is outside the crop
    if strips is not None:
        reach = 0.3 * float(np.min(np.diff(np.sort(strips[0].edge_x))))
    g_top, g_bottom = [], []
    motion = c1_motion.MotionStream(geo.r_tip) if geo.r_tip > 0 else None  # the centre's offsets within frames
    pending: list[tuple[int, np.ndarray]] = []  # (frame's place, singular feature's rings) measured after the loop
    for j, t_s, img, full in frames:
        # the precise rays from the last centre: a steady camera's frame ends there (as one centre per
        # frame always did); a larger step (a shaking camera) is looked for from the centre the last step
        # predicts, then from the last centre, with the wide rays first, then the precise ones while a fit
        # moves the centre
        least = rim_least_rays(rim_counts)
        found, ccx, ccy, ox, oy, rows, rad = _rim_search(img, prev_c, (precise,), least, steady=True)
        starts = [(prev_c[0] + step[0], prev_c[1] + step[1])] + ([prev_c] if step != (0.0, 0.0) else [])
        for start in starts if not found else ():
            found, ccx, ccy, ox, oy, rows, rad = _rim_search(img, start, (precise if wide is None else wide, precise),
                                                            least)
            if found:
                break
        if found:
            rim_counts.append(rows.size)
        else:  # no rim seen: the last centre, no step
            ccx, ccy = ox, oy = prev_c
            rows, rad = rows[:0], rad[:0]
        step = (ccx - prev_c[0], ccy - prev_c[1]) if j and found else (0.0, 0.0)
        prev_c = (ccx, ccy)
        # the rim's radii about the frame's centre, and the tips'
        r_p.append(phi_rim[rows])
        r_r.append(rad - (ccx - ox) * cos_rim[rows] + (ccy - oy) * sin_rim[rows])
        r_k.append(rows.size)
        if geo.r_tip > 0:
            tip = cv2.remap(img, tip_x + np.float32(ccx), tip_y + np.float32(ccy), interpolation=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE)
            t_rows, t_rad = tip_tracker.radii(tip)
            r_p.append(phi_tip[t_rows])
            r_r.append(t_rad)
            r_k.append(t_rows.size)
            motion.add((r_p[-2], r_r[-2], c1_motion.RIM), (r_p[-1], r_r[-1], c1_motion.TIP))
        with_mark = geo.mark_ref_spec is not None and (mark_all_frames or j < mark_until)
        mx, my, nm = (map_x, map_y, n_map) if with_mark else (ring_x, ring_y, n_ring_samples)
        vals = cv2.remap(img, mx + np.float32(ccx), my + np.float32(ccy), interpolation=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE).ravel()[:nm].astype(np.float32)
        ring, th, rising = layout_edges(vals[:n_ring_samples], lay)
        e_f.append(th.size)
        e_p.append(th)
        if strips is not None:  # the background's profiles: their edges are found once all frames are read
            top, bottom = strips
            g_top.append(full[top.y0:top.y1].mean(axis=0))
            g_bottom.append(full[bottom.y0:bottom.y1].mean(axis=0))
        e_t.append(rectify_angles(th, geo.ellipse_eps, geo.ellipse_tilt_rev)
                   - np.where(rising, off_rise[ring], off_fall[ring]))
        e_x.append(x0 + ccx + rho[ring] * np.cos(TWO_PI * th))
        if fitter is not None:
            fitter.add(e_t[-1], e_x[-1])
        e_r.append(ring)
        if with_mark:
            patch = vals[n_ring_samples:].reshape(len(geo.mark_radii), geo.mark_n)
            if mark_all_frames or started is not None:  # nothing waits on it: measured with the others at the end
                pending.append((len(m_s), patch))
                s, q = np.nan, 0.0
            else:  # until the feature first moves, each frame's shift says whether it has
                s, q = marker.shift(patch)
                if abs(s) > 0.02 and q > 0.5:
                    started = j
                    mark_until = j + int(MARK_AFTER_START_S * geo.fps_hz)
            m_s.append(s)
            m_q.append(q)
        else:
            m_s.append(np.nan)
            m_q.append(0.0)
        js.append(j)
        ts.append(t_s)
        centres.append((x0 + ccx, y0 + ccy))
    centre = np.array(centres, float).reshape(-1, 2)
    mark_shift = np.array(m_s, float)
    mark_quality = np.array(m_q, float)
    if pending:
        at = np.array([i for i, _ in pending])
        mark_shift[at], mark_quality[at] = marker.shifts(np.stack([p for _, p in pending]))
    # the column where the singular feature was seen (the rotation centre's where it was not tracked)
    tracked = np.isfinite(mark_shift)
    mark_x = centre[:, 0].copy()
    mark_x[tracked] += plane_offsets(geo.mark_rho, geo.mark_angle_rev + mark_shift[tracked], geo.ellipse_eps,
                                     geo.ellipse_tilt_rev)[0]
    edge_frame = np.repeat(np.array(js, np.int32), np.array(e_f, int))
    # each frame's rim rays, then its tip rays
    kinds = np.array([c1_motion.RIM, c1_motion.TIP] if geo.r_tip > 0 else [c1_motion.RIM], np.int8)
    per_kind = np.array(r_k, int).reshape(-1, kinds.size)
    ray_frame = np.repeat(np.array(js, np.int32), per_kind.sum(axis=1))
    ray_kind = np.repeat(np.tile(kinds, per_kind.shape[0]), per_kind.ravel())
    roll = (None,) * 3
    if g_top:
        roll = background_roll(np.array(g_top), np.array(g_bottom), strips, centre[:, 0] - geo.cx,
                               np.array(js, np.int32), reach)
    return Track(np.array(ts), centre, edge_frame, np.concatenate(e_t), np.concatenate(e_x),
                 np.concatenate(e_r).astype(np.int16), mark_shift, mark_quality, mark_x,
                 None if fitter is None else fitter.result(), np.concatenate(e_p), ray_frame,
                 np.concatenate(r_p), np.concatenate(r_r), ray_kind,
                 *roll, None if motion is None else motion.result())


def background_roll(top: np.ndarray, bottom: np.ndarray, strips: tuple, shift_px: np.ndarray, frames: np.ndarray,
                    reach_px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The camera's roll samples of every frame from the static background's strips (:mod:`solvers.lib.c1_motion`).

    ``top``, ``bottom``: each frame's mean profile of the strips above and below the rotor (n_frames,
    width); each strip's edges are looked for where the still frames had them, shifted as the rotor's
    centre (``shift_px``, columns, per frame), and only the edges found in both strips count.

    Returns
    -------
    roll_frame, roll_x, roll_rad : ndarray
        The frame of each sample, its column (the mean of the two edges') and the roll there (rad), by
        frame then edge.
    """
    s_top, s_bottom = strips
    shift = np.asarray(shift_px, float)[:, None]
    xt = c1_motion.frames_strip_edges(top, s_top, s_top.edge_x[None, :] + shift, reach_px)
    xb = c1_motion.frames_strip_edges(bottom, s_bottom, s_bottom.edge_x[None, :] + shift, reach_px)
    both = np.isfinite(xt) & np.isfinite(xb)
    rows = np.broadcast_to(np.asarray(frames, np.int32)[:, None], both.shape)
    return rows[both], 0.5 * (xt[both] + xb[both]), c1_motion.roll_samples(xt, xb, s_top, s_bottom)[both]
