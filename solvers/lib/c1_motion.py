"""The rotation centre's motion within each frame, column by column: a hand-held camera seen through the rolling shutter.

Beyond the paper. The paper's fan sat on a hand-held drill filmed with a phone,
yet its methods find one centre per frame (Sec. 3.2.3: the largest inscribed
circle; here a circle fit of the hub rim per frame, ``solvers.lib.c1_track``).
Under the rolling shutter each column is exposed at its own time
``t_j + i(x) / f_sh`` (``docs/conventions.md``), so when the camera shakes the
rotation centre moves *across the columns of one frame*: a centre fitted per
frame is wrong for most columns, and a centre error ``d`` moves an edge seen on a
ring of radius ``rho`` by ``(d . u_perp) / (2 pi rho)`` rev, which biases the
angles, the single-frame slopes and so ``f_sh``.

What the rotor itself shows, without any static background: every point of a
rotor turning about a centre is seen at its true *radius* whatever the rotation
(the rolling shutter only moves it along its circle), so the radius of two round
outlines, read along rays from the frame's centre, gives the centre's offset at
the time of each ray's column:

* the hub rim (the white disc's edge, seen through the gaps between the blades),
* the blade tips (the rotor's outer outline, seen on the blades), which reach the
  rotor's outermost columns, so the whole rotor's scan is covered.

Along a ray at angle ``phi`` (rev, counter-clockwise, y up) from the frame's
centre ``o``, an outline of radius ``R`` about the centre ``o + d`` is crossed at
``R + d . u(phi)`` (to first order; the second order is iterated away). Per
frame, ``d`` is a polynomial in the ray's column offset
``tau = (x - o_x) / r_ref``, one per image axis (:data:`DEGREE`: the 2-8 Hz shake
turns by at most about 1.5 rad over a frame's scan), fitted by least squares
with one radius per outline (:func:`fit_frame_motion`). :func:`moved_edges`
then takes every edge and the singular feature back to the centre at its own
column's time (:func:`centre_offset`): their angle and radius about the moving
centre.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from solvers.lib.c1_core import TWO_PI, n_samples_for, outward_edges, plane_offsets, ray_offsets, sample_bilinear

#: Degree of the centre's offset per frame as a polynomial of the column (per image axis).
DEGREE = 2
#: Fewest rays a frame's fit needs (beyond its unknowns) for its offset to be used.
MIN_SPARE_RAYS = 8
#: Outlier rays (a blade's smeared corner, noise) are dropped beyond this many residual rms ...
REJECT_RMS = 3.0
#: ... but never below this (px): a sharp outline is no outlier of its own sub-pixel noise.
REJECT_FLOOR_PX = 0.15
#: The centre's motion within frames is compensated when its rms at the rotor's ends exceeds both
#: this many times its own noise (the fits' standard errors) ...
SIGNIFICANT_NOISE = 3.0
#: ... and this (px): below a tenth of a pixel the compensation changes nothing that matters.
SIGNIFICANT_FLOOR_PX = 0.1
#: Frames fitted together by :func:`fit_motions` (memory: their rays' outer products).
CHUNK_FRAMES = 128
#: A frame's fit whose standard error exceeds the median one by this factor is not used.
UNSURE_SIGMAS = 5.0
#: Ray indices of the outlines: 0 the hub rim (through the gaps), 1 the blade tips (on the blades).
RIM, TIP = 0, 1


def tip_rays(r_tip_px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rays across the blade tips: angles (rev), radii, (dx, dy) image offsets (n_rays, n_r).

    Half as wide again as the hub rim's (the tips are further out, where the shake shows as much
    but the rotor's columns run furthest from the centre's).
    """
    return ray_offsets(r_tip_px, max(4.0, 0.05 * r_tip_px), min(192, max(64, int(round(TWO_PI * r_tip_px / 4)))),
                       dr=1.0)


def tip_radius(mean: np.ndarray, cx: float, cy: float, r_out_px: float, thr: float) -> float:
    """Radius (px) of the blade tips on the still frames: the median outward crossing of the rays through a blade.

    ``r_out_px``: the first radius where the rotor is no longer seen (``Geometry.r_out``), a little beyond
    the tips. 0.0 when too few rays go through a blade (no tip to track).
    """
    phi, r, dx, dy = ray_offsets(r_out_px - 2.0, max(4.0, 0.06 * r_out_px), 256, dr=0.5)
    valid, rad = outward_edges(sample_bilinear(mean, cx + dx, cy + dy), r, thr)
    return float(np.median(rad[valid])) if valid.sum() >= 16 else 0.0


@dataclasses.dataclass(frozen=True)
class FrameMotion:
    """One frame's centre offset from the frame's centre: ``d(tau) = sum_m coef[:, m] tau^m`` (px, x right, y down).

    ``tau = (x - origin_x) / r_ref`` for the column ``x``; ``sigma_px`` the standard error of ``d`` at
    ``tau = +-1`` (largest over the axes and both ends), ``rms_px`` the rays' residual rms, ``n_rays``
    the rays kept (0: no fit, ``coef`` zero).
    """

    coef: np.ndarray
    sigma_px: float
    rms_px: float
    n_rays: int


def fit_frame_motion(phi_rev: np.ndarray, radius_px: np.ndarray, kind: np.ndarray, r_ref_px: float,
                     degree: int = DEGREE) -> FrameMotion:
    """The centre's offset within one frame from outline radii along rays from the frame's centre.

    Parameters
    ----------
    phi_rev : (n,) array
        Ray angles (rev, counter-clockwise, y up).
    radius_px : (n,) array
        Radius where each ray crosses its outline, the view's ellipse term removed (px).
    kind : (n,) int array
        :data:`RIM` or :data:`TIP`: each outline has its own radius.
    r_ref_px : float
        Column scale of ``tau`` (the tip radius: ``tau`` within [-1, 1] over the rotor).
    degree : int
        Degree of the offset in ``tau``.

    Returns
    -------
    FrameMotion
        Fitted by least squares on ``radius = R_kind + d(tau) . u(phi) - |d x u|^2 / (2 R)`` (the second-order
        term from the previous fit), ``tau`` the column offset of each ray's crossing; outliers dropped at
        :data:`REJECT_RMS` rms (at least :data:`REJECT_FLOOR_PX`), twice. :func:`fit_motions` for many frames.
    """
    phi = np.asarray(phi_rev, float)
    coef, sigma, rms, n_rays = fit_motions(np.zeros(phi.size, int), phi, radius_px, kind, 1, r_ref_px, degree)
    return FrameMotion(coef[0], float(sigma[0]), float(rms[0]), int(n_rays[0]))


def fit_motions(ray_frame: np.ndarray, phi_rev: np.ndarray, radius_px: np.ndarray, kind: np.ndarray, n_frames: int,
                r_ref_px: float, degree: int = DEGREE) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`fit_frame_motion` for every frame at once (``ray_frame`` sorted, values in ``0..n_frames-1``).

    Returns
    -------
    coef : (n_frames, 2, degree + 1) array
        The offsets (px, x right, y down), zero where a frame has too few rays or they leave it undetermined.
    sigma_px : (n_frames,) array
        The standard error of each offset at ``tau = +-1`` (largest over the axes and ends; inf: no fit).
    rms_px : (n_frames,) array
        The kept rays' residual rms (inf: no fit).
    n_rays : (n_frames,) int array
        The rays kept (0: no fit).
    """
    frame = np.asarray(ray_frame, int)
    if n_frames > CHUNK_FRAMES:  # in blocks of frames: the rays' outer products stay small
        parts = []
        for f0 in range(0, n_frames, CHUNK_FRAMES):
            f1 = min(n_frames, f0 + CHUNK_FRAMES)
            r0, r1 = np.searchsorted(frame, [f0, f1])
            parts.append(fit_motions(frame[r0:r1] - f0, phi_rev[r0:r1], radius_px[r0:r1], kind[r0:r1], f1 - f0,
                                     r_ref_px, degree))
        return tuple(np.concatenate(p) for p in zip(*parts))
    m = degree + 1
    n_par = 2 + 2 * m
    phi, rad, kind = np.asarray(phi_rev, float), np.asarray(radius_px, float), np.asarray(kind)
    coef = np.zeros((n_frames, 2, m))
    sigma, rms_out, n_out = np.full(n_frames, np.inf), np.full(n_frames, np.inf), np.zeros(n_frames, int)
    if phi.size == 0:
        return coef, sigma, rms_out, n_out
    w = TWO_PI * phi
    cos, sin = np.cos(w), np.sin(w)
    tau = rad * cos / r_ref_px
    powers = tau[:, None] ** np.arange(m)
    a = np.column_stack([(kind == RIM).astype(float), (kind == TIP).astype(float), cos[:, None] * powers,
                         sin[:, None] * powers])
    keep = np.isfinite(rad)
    y = np.where(keep, rad, 0.0)
    starts = np.searchsorted(frame, np.arange(n_frames))
    slot = np.arange(frame.size) - starts[frame]  # each ray's place in its frame: frames padded to one size
    pad = np.zeros((n_frames, int(slot.max()) + 1, n_par))
    pad[frame, slot] = a
    sol = np.zeros((n_frames, n_par))
    ok = np.zeros(n_frames, bool)
    for it in range(3):
        wk = keep.astype(float)
        n_k = np.bincount(frame, wk, minlength=n_frames)
        w_pad = np.zeros(pad.shape[:2])
        w_pad[frame, slot] = wk
        y_pad = np.zeros(pad.shape[:2])
        y_pad[frame, slot] = wk * y
        pad_t = (pad * w_pad[..., None]).transpose(0, 2, 1)
        ata = pad_t @ pad
        atb = (pad.transpose(0, 2, 1) @ y_pad[..., None])[..., 0]
        ok = n_k >= n_par + 2 + MIN_SPARE_RAYS
        # an undetermined frame (rays on too few sides) would make the batch singular: its own identity instead
        det_ok = np.linalg.cond(np.where(ok[:, None, None], ata, np.eye(n_par))) < 1e12
        ok &= det_ok
        sol = np.linalg.solve(np.where(ok[:, None, None], ata, np.eye(n_par)), atb[..., None])[..., 0]
        res = y - np.sum(a * sol[frame], axis=1)
        ss = np.bincount(frame, np.where(keep, res ** 2, 0.0), minlength=n_frames)
        rms = np.sqrt(ss / np.maximum(n_k, 1))
        if it < 2:
            keep &= np.abs(res) < np.maximum(REJECT_RMS * rms[frame], REJECT_FLOOR_PX)
            # second order: a ray off the moving centre crosses the outline a little short of R + d . u
            s = sol[frame]
            dx, dy_up = np.sum(powers * s[:, 2:2 + m], axis=1), np.sum(powers * s[:, 2 + m:], axis=1)
            r_kind = np.where(kind == RIM, s[:, 0], s[:, 1])
            y = np.where(np.isfinite(rad), rad, 0.0) + (dx * sin - dy_up * cos) ** 2 / (2 * np.maximum(r_kind, 1.0))
    if not ok.any():
        return coef, sigma, rms_out, n_out
    coef[ok] = np.stack([sol[ok, 2:2 + m], -sol[ok, 2 + m:]], axis=1)  # y up to image rows (y down)
    cov = np.linalg.inv(ata[ok]) * (rms[ok] ** 2)[:, None, None]
    ends = np.array([[1.0] * m, (-1.0) ** np.arange(m)])
    var = [np.einsum("ki,fij,kj->fk", ends, cov[:, sl, sl], ends) for sl in (slice(2, 2 + m), slice(2 + m, None))]
    sigma[ok] = np.sqrt(np.maximum(var[0].max(axis=1), var[1].max(axis=1)))
    rms_out[ok] = rms[ok]
    n_out[ok] = n_k[ok].astype(int)
    return coef, sigma, rms_out, n_out


class MotionStream:
    """:func:`fit_motions` of a video's rays made block by block while its frames stream in.

    The blocks are :func:`fit_motions`'s own (:data:`CHUNK_FRAMES` frames), each fitted once its
    frames are in, so the fits overlap the decoding instead of waiting for the whole video;
    :meth:`result` gives what :func:`fit_motions` gives on all the rays at once, to the last bit.
    """

    def __init__(self, r_ref_px: float, degree: int = DEGREE):
        self.r_ref_px, self.degree = float(r_ref_px), degree
        self._phi: list[np.ndarray] = []
        self._radius: list[np.ndarray] = []
        self._kinds: list[tuple[int, int]] = []  # (kind, rays) of each outline added
        self._counts: list[int] = []  # rays of each frame of the block
        self._blocks: list[tuple] = []

    def add(self, *outlines: tuple[np.ndarray, np.ndarray, int]) -> None:
        """One frame's rays: for each outline, its rays' angles (rev), radii (px) and kind (:data:`RIM`, :data:`TIP`)."""
        n = 0
        for phi, radius, kind in outlines:
            self._phi.append(phi)
            self._radius.append(radius)
            self._kinds.append((kind, phi.size))
            n += phi.size
        self._counts.append(n)
        if len(self._counts) == CHUNK_FRAMES:
            self._fit_block()

    def _fit_block(self) -> None:
        counts = np.array(self._counts, int)
        kind = np.repeat(np.array([k for k, _ in self._kinds], np.int8), [m for _, m in self._kinds])
        self._blocks.append(fit_motions(np.repeat(np.arange(counts.size), counts), np.concatenate(self._phi),
                                        np.concatenate(self._radius), kind, counts.size, self.r_ref_px,
                                        self.degree))
        self._phi, self._radius, self._kinds, self._counts = [], [], [], []

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:func:`fit_motions`'s ``coef, sigma_px, rms_px, n_rays`` for every frame added."""
        if self._counts:
            self._fit_block()
        if not self._blocks:
            return fit_motions(np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros(0, np.int8), 0, self.r_ref_px,
                               self.degree)
        return tuple(np.concatenate(p) for p in zip(*self._blocks))


@dataclasses.dataclass(frozen=True)
class CentreMotion:
    """The rotation centre's offset within every frame: ``coef`` (n_frames, 2, degree + 1), about ``origin``.

    ``origin`` (n_frames, 2): the frame's centre the rays were cast from (``Track.centre``); ``r_ref_px``
    the column scale of ``tau``; ``sigma_px`` (n_frames,) each fit's standard error (inf: no fit).
    """

    coef: np.ndarray
    origin: np.ndarray
    r_ref_px: float
    sigma_px: np.ndarray

    def offset(self, frame: np.ndarray, x_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The centre's offset (dx, dy) px from the frame's centre at the time of column ``x_px`` of ``frame``."""
        frame = np.asarray(frame, int)
        tau = (np.asarray(x_px, float) - self.origin[frame, 0]) / self.r_ref_px
        powers = tau[..., None] ** np.arange(self.coef.shape[2])
        c = self.coef[frame]
        return np.sum(c[..., 0, :] * powers, axis=-1), np.sum(c[..., 1, :] * powers, axis=-1)

    def intra_frame_rms_px(self) -> float:
        """RMS over the fitted frames of the offset's change between the rotor's centre column and its ends."""
        ok = np.isfinite(self.sigma_px)
        if not ok.any():
            return 0.0
        c = self.coef[ok]
        ends = [np.sum(c * s ** np.arange(c.shape[2]), axis=-1) - c[..., 0] for s in (-1.0, 1.0)]
        return float(np.sqrt(np.mean(np.concatenate(ends) ** 2)))

    def noise_px(self) -> float:
        """The median standard error of the fitted offsets at the rotor's ends."""
        ok = np.isfinite(self.sigma_px)
        return float(np.median(self.sigma_px[ok])) if ok.any() else np.inf

    def significant(self) -> bool:
        """Whether the motion within frames stands out of its noise (:data:`SIGNIFICANT_NOISE`, :data:`SIGNIFICANT_FLOOR_PX`)."""
        rms = self.intra_frame_rms_px()
        return rms > SIGNIFICANT_NOISE * self.noise_px() and rms > SIGNIFICANT_FLOOR_PX


def centre_motion(ray_frame: np.ndarray, ray_phi_rev: np.ndarray, ray_radius_px: np.ndarray, ray_kind: np.ndarray,
                  origin: np.ndarray, r_ref_px: float, degree: int = DEGREE, fits: tuple | None = None) -> CentreMotion:
    """:func:`fit_motions` on every frame's rays (``ray_frame`` sorted; frames without rays get no offset).

    ``fits``: :func:`fit_motions`'s result on these rays when already made (:class:`MotionStream`).
    """
    if fits is None:
        fits = fit_motions(ray_frame, ray_phi_rev, ray_radius_px, ray_kind, origin.shape[0], r_ref_px, degree)
    coef, sigma = fits[0].copy(), fits[1].copy()
    # a fit far less sure than the others' (rays on too few sides) is not used: that frame keeps its centre
    fitted = np.isfinite(sigma)
    if fitted.any():
        unsure = fitted & (sigma > UNSURE_SIGMAS * np.median(sigma[fitted]))
        coef[unsure], sigma[unsure] = 0.0, np.inf
    # the constant term of a frame is the frame's own centre's error: kept, it moves the centre too
    return CentreMotion(coef, np.asarray(origin, float), float(r_ref_px), sigma)


def moved_edges(phi_rev: np.ndarray, rho_px: np.ndarray, dx_px: np.ndarray,
                dy_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle change (rev) and radius (px) of ring points about a centre offset by ``(dx, dy)`` (image, y down).

    A point seen at angle ``phi`` on a ring of radius ``rho`` about the frame's centre lies at
    ``rho u(phi) - d`` from the moved centre (y up: ``d = (dx, -dy)``).

    Returns
    -------
    dphi_rev : array
        Its angle about the moved centre minus ``phi``, in [-0.5, 0.5).
    radius_px : array
        Its radius about the moved centre.
    """
    w = TWO_PI * np.asarray(phi_rev, float)
    px, py = rho_px * np.cos(w) - dx_px, rho_px * np.sin(w) + dy_px
    d = np.arctan2(py, px) / TWO_PI - np.asarray(phi_rev, float)
    return d - np.floor(d + 0.5), np.hypot(px, py)


def sweep_rev_per_px(rho_px: np.ndarray, offset_rev: np.ndarray, period_rev: float) -> float:
    """How the blade edges' angle changes with the radius (rev/px): the slope of the rings' calibrated offsets.

    ``offset_rev`` (n_rings,): each ring's edge offset (the mean of its two polarities), modulo
    ``period_rev``; unwrapped from the innermost ring outward. 0.0 with fewer than two rings.
    """
    rho, off = np.asarray(rho_px, float), np.asarray(offset_rev, float)
    if rho.size < 2:
        return 0.0
    order = np.argsort(rho)
    rho, off = rho[order], off[order]
    d = np.diff(off)
    off = off[0] + np.concatenate([[0.0], np.cumsum(d - period_rev * np.round(d / period_rev))])
    return float(np.polyfit(rho, off, 1)[0])


def ring_offset_rev(offset_rise: float, offset_fall: float, period_rev: float) -> float:
    """The mean of a ring's two edge offsets (rev), modulo ``period_rev``: where its blades are centred."""
    d = offset_fall - offset_rise
    return offset_rise + 0.5 * (d - period_rev * np.round(d / period_rev))


def compensate_track(track, geo, motion: CentreMotion, rectify) -> object:
    """The track with every edge and the singular feature taken about the centre at its own column's time.

    Parameters
    ----------
    track : solvers.lib.c1_track.Track
        With ``edge_phi`` (the edges' image angles about the frame's centre).
    geo : solvers.lib.c1_track.Geometry
        The rings' radii and offsets, the singular feature's radius, the view's ellipse.
    motion : CentreMotion
        The centre's offset within each frame.
    rectify : callable
        ``rectify(theta_rev)``: image angles to the rotor plane's (the view's ellipse).

    Returns
    -------
    Track
        ``edge_theta`` moved by the angle change of each edge about the moved centre (rectified) and by
        the blades' sweep times its radius change; ``centre`` the centre at its own column's time. The
        singular feature is left as measured: it lies a few pixels from the centre, where a fraction of
        a pixel of the offset's noise would turn it by a good part of a turn. The lattice fits (``fits``) are dropped:
        they must be made again on the moved edges.
    """
    period = 1.0 / geo.n_blades
    rho_ring = np.array([r.rho for r in geo.rings])
    sweep = sweep_rev_per_px(rho_ring, [ring_offset_rev(r.offset_rise, r.offset_fall, period) for r in geo.rings],
                             period)
    rho = rho_ring[track.edge_ring]
    dx, dy = motion.offset(track.edge_frame, track.edge_x)
    dphi, radius = moved_edges(track.edge_phi, rho, dx, dy)
    theta = track.edge_theta + (rectify(track.edge_phi + dphi) - rectify(track.edge_phi)) - sweep * (radius - rho)
    centre = track.centre + motion.coef[:, :, 0]
    return dataclasses.replace(track, edge_theta=theta, centre=centre, fits=None)


def white_annulus_inner_px(mean: np.ndarray, cx: float, cy: float, r_disc_px: float, thr: float,
                           eps: float = 0.0, tilt_rev: float = 0.0) -> float:
    """Inner radius (px) of the white annulus inside the hub's rim on the still frames, 1 px of margin kept.

    Going inward from the rim, the first ring (a circle of the rotor's plane) that is not white all
    round meets a hole, the screw or a mark; the rim rays may start just outside it, so that they
    still find the rim after a large step of the centre. 0.0 if no ring inside the rim is white.
    """
    radii = np.arange(r_disc_px - 1.0, 0.5 * r_disc_px, -0.5)
    if radii.size == 0:
        return 0.0
    n = n_samples_for(r_disc_px)
    dx, dy = plane_offsets(radii[:, None], np.arange(n)[None, :] / n, eps, tilt_rev)
    white = sample_bilinear(mean, cx + dx, cy + dy).min(axis=1) > thr
    k = int(np.argmin(white)) if not white.all() else radii.size
    return float(radii[k - 1]) + 1.0 if k > 0 else 0.0


# ------------------------------------------------------------------------------------------------- the roll

#: Fewest matched vertical edges (above and below the rotor) for the background to reveal the roll.
MIN_BACKGROUND_EDGES = 4
#: Least contrast (DN) of a background strip's edges.
MIN_BACKGROUND_CONTRAST = 30.0
#: The roll is compensated when its rms over the video exceeds this many times its noise ...
ROLL_SIGNIFICANT_NOISE = 5.0
#: ... and this (rad, 0.05 degree): an 8 px RMS shake alone reads as 0.024 degree RMS of roll (the strips move
#: across their rows), 4.9 times its noise; a real roll of 0.05 degree RMS would cost E ~ 1e-7 (0.5 degree: 4e-5).
ROLL_SIGNIFICANT_FLOOR_RAD = 8.7e-4


@dataclasses.dataclass(frozen=True)
class Strip:
    """A band of rows of the static background with vertical edges: rows ``y0:y1``, edges' columns and signs."""

    y0: int
    y1: int
    edge_x: np.ndarray
    rising: np.ndarray
    level: float

    @property
    def y_mid(self) -> float:
        return 0.5 * (self.y0 + self.y1 - 1)


def profile_crossings(profile: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Sub-pixel columns where a row profile crosses ``level``, and whether it rises there (left to right)."""
    _, x, rising = frames_crossings(np.asarray(profile, float)[None], level)
    return x, rising


def frames_crossings(profiles: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`profile_crossings` of every row of ``profiles`` (n_frames, width) at once.

    Returns
    -------
    frame, x, rising : ndarray
        Row of each crossing, its sub-pixel column and its sign, by row then column.
    """
    v = np.asarray(profiles, float)
    above = v > level
    f, k = np.nonzero(above[:, 1:] != above[:, :-1])
    p0, p1 = v[f, k], v[f, k + 1]
    return f, k + (level - p0) / (p1 - p0), above[f, k + 1]


def background_strip(mean: np.ndarray, rows: slice) -> Strip | None:
    """The band of rows within ``rows`` of the still frames with the most vertical edges (None: none clear).

    The rows whose summed horizontal gradient exceeds half the largest one's, the longest run of them,
    its middle half; its edges are the crossings of its mean profile at the mid level.
    """
    block = np.asarray(mean[rows], float)
    if block.shape[0] < 4:
        return None
    edginess = np.abs(np.diff(block, axis=1)).sum(axis=1)
    strong = edginess > 0.5 * edginess.max()
    pad = np.concatenate([[False], strong, [False]])
    starts, ends = np.flatnonzero(np.diff(pad.astype(int)) == 1), np.flatnonzero(np.diff(pad.astype(int)) == -1)
    if starts.size == 0:
        return None
    longest = int(np.argmax(ends - starts))
    a, b = int(starts[longest]), int(ends[longest])
    q = (b - a) // 4
    a, b = a + q, b - q
    if b - a < 2:
        return None
    prof = block[a:b].mean(axis=0)
    lo, hi = np.percentile(prof, [5, 95])
    if hi - lo < MIN_BACKGROUND_CONTRAST:
        return None
    level = 0.5 * (lo + hi)
    x, rising = profile_crossings(prof, level)
    y_start = rows.start or 0
    return Strip(y_start + a, y_start + b, x, rising, float(level))


def matched_strips(mean: np.ndarray, cx: float, cy: float, r_out_px: float) -> tuple[Strip, Strip] | None:
    """Background strips above and below the rotor whose vertical edges line up (the same columns).

    Only edges found in both, at the same column to a quarter of their spacing and of the same sign, are kept: each pair is seen
    at one column's time, so the difference of their shifts is the roll times the strips' distance.
    """
    margin = 0.2 * r_out_px
    top = background_strip(mean, slice(0, max(0, int(cy - r_out_px - margin))))
    bottom = background_strip(mean, slice(min(mean.shape[0], int(cy + r_out_px + margin)), mean.shape[0]))
    if top is None or bottom is None:
        return None
    d = np.abs(top.edge_x[:, None] - bottom.edge_x[None, :])
    k = np.argmin(d, axis=1)
    # a roll on the still frames shifts the strips apart by its angle times their distance: a quarter of
    # the edges' spacing of tolerance
    tol = 0.25 * float(np.min(np.diff(np.sort(top.edge_x)))) if top.edge_x.size > 1 else 2.0
    ok = (d[np.arange(k.size), k] < max(2.0, tol)) & (top.rising == bottom.rising[k])
    if ok.sum() < MIN_BACKGROUND_EDGES:
        return None
    top = dataclasses.replace(top, edge_x=top.edge_x[ok], rising=top.rising[ok])
    bottom = dataclasses.replace(bottom, edge_x=bottom.edge_x[k[ok]], rising=bottom.rising[k[ok]])
    return top, bottom


def strip_edges(profile: np.ndarray, strip: Strip, predicted_x: np.ndarray, reach_px: float) -> np.ndarray:
    """Each of a strip's edges found in one frame's profile: the crossing of its sign nearest its prediction.

    NaN where none lies within ``reach_px``.
    """
    return frames_strip_edges(np.asarray(profile, float)[None], strip, np.asarray(predicted_x, float)[None],
                              reach_px)[0]


def frames_strip_edges(profiles: np.ndarray, strip: Strip, predicted_x: np.ndarray, reach_px: float) -> np.ndarray:
    """:func:`strip_edges` of every frame at once: ``profiles`` (n_frames, width), ``predicted_x`` (n_frames, n_edges).

    One pass over all the frames' crossings instead of a dozen small array operations per frame
    (which would sit on the per-frame path); each edge takes the crossing of its sign, in its own
    frame, nearest its prediction (the left one on a tie), NaN beyond ``reach_px`` or where its frame
    has no crossing of that sign.
    """
    predicted_x = np.asarray(predicted_x, float)
    n_frames = predicted_x.shape[0]
    frame, x, rising = frames_crossings(profiles, strip.level)
    out = np.full(predicted_x.shape, np.nan)
    for up in (True, False):
        sel = np.flatnonzero(strip.rising == up)
        cand = rising == up
        if sel.size == 0 or not cand.any():
            continue
        c_f, c_x = frame[cand], x[cand]  # by frame, then column
        q_f = np.repeat(np.arange(n_frames), sel.size)
        xp = predicted_x[:, sel].ravel()
        right, first, has = _frame_neighbours(c_f, c_x, q_f, xp, n_frames)
        left = np.maximum(right - 1, first)
        near = np.where(np.abs(c_x[left] - xp) <= np.abs(c_x[right] - xp), c_x[left], c_x[right])
        got = np.where(has & (np.abs(near - xp) < reach_px), near, np.nan)
        out[:, sel] = got.reshape(n_frames, sel.size)
    return out


def _frame_neighbours(c_f: np.ndarray, c_x: np.ndarray, q_f: np.ndarray, q_x: np.ndarray,
                      n_frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each query, the first candidate of its frame at or right of it (the frame's last if none), its
    frame's first candidate, and whether its frame has any: ``np.searchsorted(cand, x)`` within each
    frame, clipped as in one frame (indices kept valid where a frame has none).

    ``c_f``, ``c_x``: the candidates' frames and columns, sorted by frame then column. The queries are
    sorted among the candidates by (frame, column), each before the candidates equal to it (the
    ``side="left"`` of ``np.searchsorted``); the candidates before a query are its index.
    """
    n_c = c_x.size
    kind = np.concatenate([np.ones(n_c, np.int8), np.zeros(q_x.size, np.int8)])
    order = np.lexsort((kind, np.concatenate([c_x, q_x]), np.concatenate([c_f, q_f])))
    before = np.cumsum(order < n_c)
    at = np.empty(q_x.size, np.intp)
    is_q = order >= n_c
    at[order[is_q] - n_c] = before[is_q]
    start = np.searchsorted(c_f, np.arange(n_frames))
    end = np.searchsorted(c_f, np.arange(n_frames), side="right")
    lo, hi = np.minimum(start[q_f], n_c - 1), end[q_f]
    has = hi > start[q_f]
    return np.clip(at, lo, np.maximum(hi - 1, lo)), lo, has


def roll_samples(top_x: np.ndarray, bottom_x: np.ndarray, top: Strip, bottom: Strip) -> np.ndarray:
    """The camera's roll (rad, counter-clockwise as displayed) at each matched edge's column, from one frame.

    A roll ``r`` about any axis moves a static point at row ``y`` by ``-r (y_axis - y)`` columns (small
    angles), so two points of one column (one time) ``H`` rows apart move apart by ``r H``: the shifts
    of the bottom strip's edge minus the top's, over the strips' distance. Relative to the still frames
    (a constant roll there only adds a constant to every angle).
    """
    d_top, d_bottom = top_x - top.edge_x, bottom_x - bottom.edge_x
    return (d_bottom - d_top) / (bottom.y_mid - top.y_mid)


def roll_at(frame: np.ndarray, x_px: np.ndarray, roll_frame: np.ndarray, roll_x: np.ndarray,
            roll_rad: np.ndarray, n_frames: int) -> np.ndarray:
    """The roll at columns ``x_px`` of frames ``frame``: each frame's samples interpolated along the columns.

    Frames without samples take the nearest frame's mean roll.
    """
    out = np.zeros(np.shape(x_px))
    bounds = np.searchsorted(roll_frame, np.arange(n_frames + 1))
    means = np.full(n_frames, np.nan)
    for j in range(n_frames):
        s = slice(bounds[j], bounds[j + 1])
        if bounds[j + 1] > bounds[j]:
            means[j] = roll_rad[s].mean()
    have = np.flatnonzero(np.isfinite(means))
    if have.size == 0:
        return out
    frame = np.asarray(frame, int)
    order = np.argsort(frame, kind="stable")
    fb = np.searchsorted(frame[order], np.arange(n_frames + 1))
    for j in range(n_frames):
        sel = order[fb[j]:fb[j + 1]]
        if sel.size == 0:
            continue
        s = slice(bounds[j], bounds[j + 1])
        if bounds[j + 1] - bounds[j] >= 2:
            o = np.argsort(roll_x[s])
            out[sel] = np.interp(np.asarray(x_px)[sel], roll_x[s][o], roll_rad[s][o])
        else:
            out[sel] = means[have[np.argmin(np.abs(have - j))]]
    return out


def without_reference_roll(roll_frame: np.ndarray, roll_x: np.ndarray, roll_rad: np.ndarray) -> np.ndarray:
    """The roll samples with the still frames' own roll along the columns taken off (rad).

    The still frames the strips' edges are measured against were exposed column by column too, so
    when the camera already rolled there each sample carries their roll at its column: a line along
    the columns (the roll's rate times the scan), the same in every frame, which would tilt every
    frame's single-frame slope alike and so bias ``f_sh``. Over a video the roll's rate averages out
    (a hand returns), so the pooled slope along the columns of the frames' samples about their own
    means is that line's; it is removed about the samples' mean column.
    """
    frame, x, r = np.asarray(roll_frame, int), np.asarray(roll_x, float), np.asarray(roll_rad, float)
    if r.size < 3:
        return r.copy()
    n = np.maximum(np.bincount(frame), 1)
    xc = x - (np.bincount(frame, x) / n)[frame]
    rc = r - (np.bincount(frame, r) / n)[frame]
    sxx = float(np.sum(xc * xc))
    slope = float(np.sum(xc * rc)) / sxx if sxx > 0 else 0.0
    return r - slope * (x - x.mean())


def roll_significant(roll_frame: np.ndarray, roll_rad: np.ndarray) -> tuple[bool, float, float]:
    """Whether the measured roll stands out of its noise: (significant, rms over the video, noise).

    The noise is the median spread of one frame's samples about their line along the columns (the
    roll changes little within a frame at a hand's few hertz); the rms is about the video's mean.
    """
    if roll_rad.size < 10:
        return False, 0.0, np.inf
    rms = float(np.std(roll_rad))
    spreads = line_spreads(roll_frame, roll_rad)
    noise = float(np.median(spreads)) if spreads.size else np.inf
    return bool(rms > ROLL_SIGNIFICANT_NOISE * noise and rms > ROLL_SIGNIFICANT_FLOOR_RAD), rms, noise


def line_spreads(group: np.ndarray, y: np.ndarray, least: int = 4) -> np.ndarray:
    """The rms about its least-squares line of each group's values against their order in it.

    ``group`` (n,) sorted (a frame's samples together, in their order); groups of fewer than ``least``
    values are left out. The line of each group in closed form (its values' place ``k = 0, 1, ...``
    as abscissa), all groups at once, instead of a ``polyfit`` per group.

    Returns
    -------
    ndarray
        One spread per group kept, in the groups' order.
    """
    g = np.asarray(group)
    y = np.asarray(y, float)
    if y.size == 0:
        return np.empty(0)
    _, g = np.unique(g, return_inverse=True)
    n = np.bincount(g).astype(float)
    k = np.arange(g.size) - np.concatenate([[0], np.cumsum(n[:-1])]).astype(int)[g]
    kc = k - ((n - 1) / 2)[g]
    yc = y - (np.bincount(g, y) / n)[g]
    sxx = np.bincount(g, kc * kc)
    slope = np.bincount(g, kc * yc) / np.where(sxx > 0, sxx, 1.0)
    res = yc - slope[g] * kc
    res -= (np.bincount(g, res) / n)[g]
    spread = np.sqrt(np.bincount(g, res * res) / n)
    return spread[n >= least]


def derolled_track(track) -> object:
    """The track with the camera's roll at each edge's column, and at the singular feature's, taken off their angles.

    A roll ``r`` (counter-clockwise as displayed) adds ``r / (2 pi)`` rev to every angle read about the
    rotor's centre, whatever its radius (so the singular feature, near the centre, too);
    ``track.roll_frame``, ``roll_x``, ``roll_rad`` are its samples (:func:`roll_samples`). The lattice
    fits are dropped (they must be made again).
    """
    n = track.t_s.size
    args = (track.roll_frame, track.roll_x, track.roll_rad, n)
    theta = track.edge_theta - roll_at(track.edge_frame, track.edge_x, *args) / TWO_PI
    mark = track.mark_shift - roll_at(np.arange(n), track.mark_x, *args) / TWO_PI
    return dataclasses.replace(track, edge_theta=theta, mark_shift=mark, fits=None)
