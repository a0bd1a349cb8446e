"""Baseline C2 solver: unfold the aliased beam motion with the rolling shutter (paper, Sec. 4.2).

Pipeline
    1. *Beam position* (paper step 1). The first 2 s of frames are buffered
       and the two dark horizontal bands (the beam and its fainter shadow)
       are found automatically on their minimum image (:func:`find_bands`);
       the darker one is the direct view. Every frame is decoded once (gray,
       in a read-ahead thread, :func:`harness.io.read_ahead`) and, in each band's narrow crop, the position of
       each beam column is its *darkness centroid* (sub-pixel; the paper
       takes the row of the minimum) -- :func:`column_positions`; a second
       pass with wider crops follows if the beam outgrew them. Columns are
       binned to at most 240 per view and their mean over the frames removed.
    2. *Unfold* (paper step 2): :mod:`solvers.lib.c2_core` -- Hilbert transform,
       ``phi_SN = S phi + 2 pi N j``, interpolation to ``t_1j``, the power
       ratio ``rho_j``; ``{S, N}`` per view, the scan direction and ``f_sh``
       shared, chosen by the energy-weighted mean of ``rho_j``. ``f_sh`` is
       searched from its lower bound ``f_fr N_C`` to ``f_fr N_C / 0.85`` or,
       when the contest holds the same phone's C1 video, within 5 % of the
       ``f_sh`` C1 shows, in its scan direction (the paper's "eventually its
       value estimated through C1"; :func:`solvers.lib.c1_pipeline.camera`
       on the C1 video's first seconds). The best other ``{S, N}`` is
       reported, and warned about when it fits better than the answer.
    3. *Natural frequencies* (paper step 3): instantaneous frequency per
       frame and view; each mode from the frames around the maximal
       space-averaged envelope of its view (the paper reads ``f`` at the
       peak; here a resonance fit, below).

Beyond the paper (each measured on simulated data in ``tests/test_solver_c2*.py``
and ``benchmarks/solvers_c2.py --paper``; figures in ``docs/benchmarks.md``):

- the modes come from a constant-drive resonance fit
  (:func:`solvers.lib.c2_core.fit_resonance`) instead of the envelope peak, which
  lags the resonance during a sweep (tiny synthetic video: errors +0.03 /
  -0.02 Hz instead of -0.14 / -0.09 Hz);
- ``rho`` is made blind to a rigid translation of the beam (the shaker's base
  motion) and frames whose aliased frequency is near 0 or ``f_fr / 2`` (the
  apparently still start) are left out of the scores: ``f_sh`` error 0.74 %
  -> 0.12 % on the demo-scale synthetic video;
- the scan direction is searched, not assumed. A single frequency cannot tell
  ``rtl`` at ``f`` from ``ltr`` at ``2 N f_fr - f`` with another ``f_sh``; one
  ``f_sh`` must however serve both modes, which breaks the tie
  (``direction_scores`` in ``C2.json``);
- the real frame times (a phone's wander around ``j / f_fr``) wherever time enters, and the analytic
  signal corrected for them per ``{S, N}`` (:meth:`solvers.lib.c2_core.View.corrected`, a local least-squares
  fit of each column's phase at the real times): on the tiny video with 0.5 ms RMS jitter ``f_sh`` error
  +0.97 % -> +0.31 %; modes at their no-jitter accuracy at 30 and 60 fps (ltr60-tiny, 0.7 ms: within 0.04 Hz);
- closed-form ``alpha_j`` / ``rho_j``; energy-weighted mean ``rho``; sub-pixel
  darkness centroids; smoothed envelope with a sub-frame peak; adjacent
  columns binned beyond 240 per view;
- speed: one decoding pass, in a read-ahead thread that overlaps the per-frame
  centroids (one matrix product per band and frame); the bands found from a
  running minimum and sum of the first frames; the candidate search in float32
  on angles reduced modulo 2 pi, coarse to fine (``docs/solvers-c2.md``).

Nothing about the video is assumed: frame rate, size, where the beam and
its shadow lie, the scan direction, ``f_sh`` and the frequencies are all
read or estimated.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from harness import atomic, io
from harness.errors import HarnessError
from harness.io.threads import pool_size
from harness.solver_api import ContestVideos, standalone_main
from solvers.lib import c2_core as lib
from solvers.lib.c1_pipeline import Camera, camera as c1_camera
from solvers.lib.c2_sigma import mode_sigma_hz
from solvers.lib.filters import moving_mean

NAME = "c2_unfold"
METHOD = ("beam and shadow positions per column, Hilbert phase unfolded by the rolling shutter: {S, N}, "
          "scan direction and f_sh maximising the ODS in-phase power ratio rho; modes by a constant-drive resonance fit "
          "around each view's envelope peak")
PAPER_SECTION = "4.2"

#: Shortest video accepted: the Hilbert transform and the sweep need seconds of motion.
MIN_DURATION_S = 3.0
#: Frames buffered (at most) to find the bands.
BAND_FRAMES_S = 2.0
#: Smallest darkness (gray levels below the background) of a band.
MIN_CONTRAST = 12.0
#: Smallest beam length, as a fraction of the image width.
MIN_BEAM_FRACTION = 0.15
VIEWS = ("direct", "shadow")
#: Frames decoded ahead (read-ahead thread), handed over by batches of ``DECODE_BATCH``.
DECODE_AHEAD, DECODE_BATCH = 16, 4
#: Darkness (fraction of the band's contrast) below which a pixel has no weight in the centroid.
DARKNESS_THRESHOLD = 0.3
#: Largest fraction of (frame, column) where the beam may touch the narrow crop's edge before a second pass.
EDGE_TOLERANCE = 1e-3
#: Window of the moving average of the per-frame frequency written to C2.csv (s).
CSV_SMOOTH_S = 0.3
#: Most columns per view analysed (adjacent columns are averaged beyond, :func:`bin_columns`).
MAX_COLUMNS = 240
#: Smallest mean power ratio of a view: random phases give about 0.5 + 1 / (2 sqrt(columns)), a mode about 1.
MIN_RHO = 0.8
#: Smallest peak of a view's space-averaged envelope (px, smoothed over 0.5 s).
MIN_ENVELOPE_PX = 0.1

#: RMS jitter phase ``beta = 2 pi f e_j`` (rad) above which C2.json carries a ``jitter_warning`` (ltr60-tiny,
#: 2 seeds each: modes within 0.035 Hz up to 1.24 rad (1.5 ms); at 1.6 rad (2 ms) one seed's direct mode 0.69 Hz
#: off; 1.9 rad (2.5 ms) up to 0.22 Hz and f_sh +1.7 %; 2.1 rad (3 ms requested) a wrong {S, N}, 59 Hz off).
JITTER_WARN_RAD = 1.3

#: C2 alone: another {S, N} (at a readout in the phone's range 0.5-1) scoring this much above the answer in mean
#: rho makes C2.json carry an ``sn_warning``: the readout prior [0.85, 1] is then likely wrong for this phone. On
#: the presets with a readout in the prior the best other {S, N} scores -6e-4 to +1.8e-4 from the answer (C2
#: alone cannot tell them apart: the prior does); at a true readout of 0.70, +0.028.
AMBIGUITY_MARGIN = 0.005


@dataclass
class Band:
    """A dark horizontal band: a view of the beam.

    Rows ``y0 <= y < y1`` are the crop where the beam may be (half-way to
    the other band), ``fy0 <= y < fy1`` the narrower crop tried first (the
    band seen in the first frames, widened by three times its height);
    columns ``x0 <= x < x1`` are the beam's extent; ``bg`` (per column of the
    beam) the background level, ``thr`` the darkness counted in the centroid.
    """

    name: str
    y0: int
    y1: int
    fy0: int
    fy1: int
    x0: int
    x1: int
    center: float
    contrast: float
    bg: np.ndarray
    thr: float
    passes: int = 1
    edge_fraction: float = 0.0

    def as_dict(self) -> dict:
        return {"rows": [self.y0, self.y1], "fast_rows": [self.fy0, self.fy1], "columns": [self.x0, self.x1],
                "center_row": round(self.center, 2), "contrast": round(self.contrast, 2), "passes": self.passes,
                "edge_fraction": round(self.edge_fraction, 5)}


def find_bands(stack: np.ndarray, path=None) -> list[Band]:
    """Find the beam and its shadow: the two darkest horizontal bands of the frames' minimum image.

    Parameters
    ----------
    stack : ndarray of uint8, shape (K, H, W)
        The first frames, gray.
    path : optional
        The video, for error messages.

    Returns
    -------
    list of Band
        ``[direct, shadow]``: the darker band is the direct view.

    Raises
    ------
    HarnessError
        Fewer than two dark bands long enough to be a beam.
    """
    return bands_from_images(stack.min(axis=0), stack.mean(axis=0, dtype=np.float32), path)


class _BandImages:
    """Running minimum and sum of the first frames, fed one frame at a time (what :func:`find_bands` needs).

    Cheaper than stacking the frames (a copy of all of them, 124 MB at 1080p over 2 s) and fed while the
    decoder goes on; ``mean`` equals ``stack.mean(axis=0, dtype=float32)`` exactly (integer sums).
    """

    def __init__(self, n_max: int):
        self.dtype = np.uint16 if n_max * 255 < 2 ** 16 else np.uint32
        self.n = 0
        self.min = self.sum = None

    def add(self, img: np.ndarray) -> None:
        if self.n == 0:
            self.min, self.sum = img.copy(), img.astype(self.dtype)
        else:
            np.minimum(self.min, img, out=self.min)
            np.add(self.sum, img, out=self.sum)
        self.n += 1

    def bands(self, path=None) -> list[Band]:
        return bands_from_images(self.min, self.sum.astype(np.float32) / np.float32(self.n), path)


def bands_from_images(mn: np.ndarray, mean: np.ndarray, path=None) -> list[Band]:
    """:func:`find_bands` from the frames' minimum image ``mn`` and mean image ``mean`` (float32)."""
    mn = mn.astype(np.float32)
    h, w = mn.shape
    bg_col = np.percentile(mean, 70, axis=0)  # background per column: the image is mostly bright background
    dark = np.clip(bg_col[None, :] - mn, 0, None)
    dark = moving_mean(dark, 3, axis=0, mode="reflect")  # a little vertical smoothing
    k = int(w * (1 - MIN_BEAM_FRACTION))
    score = np.partition(dark, k, axis=1)[:, k]  # the darkness a row reaches over a beam's length
    bands = []
    taken = np.zeros(h, bool)
    for _ in range(2):
        s = np.where(taken, 0, score)
        y = int(np.argmax(s))
        if s[y] < MIN_CONTRAST:
            break
        rows = lib.true_runs(s >= 0.35 * s[y])
        ya, yb = next((a, b) for a, b in rows if a <= y < b)
        band_dark = dark[ya:yb].max(axis=0)
        cols = max(lib.true_runs(band_dark >= 0.5 * s[y]), key=lambda r: r[1] - r[0])
        thick = yb - ya
        taken[max(0, ya - 2 * thick):min(h, yb + 2 * thick)] = True
        prof = dark[ya:yb, cols[0]:cols[1]].mean(axis=1)
        center = ya + float((prof * np.arange(yb - ya)).sum() / max(prof.sum(), 1e-9))
        bands.append(dict(ya=ya, yb=yb, x0=int(cols[0]), x1=int(cols[1]), contrast=float(s[y]), center=center))
    if len(bands) < 2:
        found = "no dark band" if not bands else "only one dark band"
        raise HarnessError(f"no beam found: {found} (at least {MIN_CONTRAST:g} gray levels darker than the background "
                           f"over {MIN_BEAM_FRACTION:.0%} of the width) in the first frames", path=path,
                           hint="C2 needs a video of a dark beam and its shadow lying along the image rows")
    bands.sort(key=lambda b: -b["contrast"])
    bands_sorted = sorted(bands, key=lambda b: b["center"])
    mid = 0.5 * (bands_sorted[0]["center"] + bands_sorted[1]["center"])
    out = []
    half_gap = (bands_sorted[1]["center"] - bands_sorted[0]["center"]) / 2
    for name, b in zip(VIEWS, bands):  # each crop reaches half-way to the other band, as far on the other side
        if b is bands_sorted[1]:  # the lower band
            y0, y1 = int(np.ceil(mid)), int(min(h, b["center"] + half_gap))
        else:
            y0, y1 = int(max(0, b["center"] - half_gap)), int(np.floor(mid))
        bg = np.percentile(mean[y0:y1, b["x0"]:b["x1"]], 70, axis=0).astype(np.float32)
        margin = max(3 * (b["yb"] - b["ya"]), 8)
        fy0, fy1 = max(y0, b["ya"] - margin), min(y1, b["yb"] + margin)
        out.append(Band(name, y0, y1, fy0, fy1, b["x0"], b["x1"], b["center"], b["contrast"], bg,
                        DARKNESS_THRESHOLD * b["contrast"]))
    return out


def column_positions(crop: np.ndarray, band: Band, buf: np.ndarray | None = None) -> np.ndarray:
    """Darkness centroid (row, in the band's crop) of each beam column of one frame; NaN where nothing is dark.

    The weight of a pixel is its darkness beyond the column's level, ``max(0, L - I)`` with
    ``L = bg - thr`` rounded to a whole gray level (:func:`darkness_levels`), so that the weights are one
    saturating 8-bit subtraction.

    Parameters
    ----------
    crop : ndarray of uint8, shape (band.y1 - band.y0, band.x1 - band.x0)
        The frame's pixels of the band (gray).
    buf : ndarray of uint8, same shape, optional
        Work space: receives the weights (saves an allocation per frame).
    """
    level = np.ascontiguousarray(np.broadcast_to(darkness_levels(band), crop.shape))
    with np.errstate(invalid="ignore", divide="ignore"):
        return _centroids(crop, level, _moment_rows(crop.shape[0]),
                          np.empty(crop.shape, np.uint8) if buf is None else buf, np.empty(crop.shape, np.float32))


def darkness_levels(band: Band) -> np.ndarray:
    """The gray level ``bg - thr`` of each beam column below which a pixel counts as dark, rounded to a whole
    level in 0..255 (uint8): the weights are then exact small integers."""
    return np.clip(np.rint(band.bg - band.thr), 0, 255).astype(np.uint8)


def _moment_rows(n_rows: int) -> np.ndarray:
    """``[1, ..., 1]`` and ``[0, 1, ..., n_rows - 1]`` (float32): one product gives a column's weight and moment."""
    return np.stack([np.ones(n_rows, np.float32), np.arange(n_rows, dtype=np.float32)])


def _centroids(crop: np.ndarray, level: np.ndarray, moments: np.ndarray, weights: np.ndarray, buf: np.ndarray,
               out: np.ndarray | None = None) -> np.ndarray:
    """:func:`column_positions` with its per-band constants given: ``level`` (uint8, the crop's shape), ``moments``.

    ``weights`` (uint8) receives ``max(0, level - crop)``, ``buf`` (float32) the same as floats for the product.
    A column with no dark pixel has weight and moment 0: 0 / 0 gives its NaN (call under ``np.errstate``
    ignoring invalid values).
    """
    cv2.subtract(level, crop, dst=weights)  # saturating: max(0, level - I), one pass over 8-bit pixels
    np.copyto(buf, weights)
    s0, s1 = moments @ buf  # one pass over the weights (BLAS) instead of a sum and a product
    return np.divide(s1, s0, out=out)


def column_argmin(crop: np.ndarray, band: Band, buf: np.ndarray | None = None) -> np.ndarray:
    """The paper's position: the row (in the crop) of each column's darkest pixel, as float.

    Same signature as :func:`column_positions` (``buf``, if given, receives the darkness weights, so that
    the crop-edge check still works).
    """
    if buf is not None:
        np.subtract((band.bg - band.thr)[None, :], crop, out=buf)
        np.maximum(buf, 0, out=buf)
    return np.argmin(crop, axis=0).astype(np.float32)


POSITIONS = {"centroid": column_positions, "argmin": column_argmin}


def _measure_all(decoder, info: io.VideoInfo, video: Path, progress, bands: list[Band] | None = None,
                 position: str = "centroid"):
    """One pass over the frames: positions ``(frame, column)`` per band, frame times, bands, frames seen, and the
    fraction of (frame, column) where the beam touched the crop's top or bottom row.

    Without ``bands``: the first frames are buffered, the bands found, and every frame measured in the bands'
    narrow crops (``fy0:fy1``). With ``bands``: the full crops (``y0:y1``).
    """
    frames = decoder if progress is None else progress(decoder, total=info.n_frames, desc="C2 frames", unit="frame")
    times = np.full(info.n_frames, np.nan)
    buf = []
    if bands is None:
        n_buf = int(min(info.n_frames, max(16, round(BAND_FRAMES_S * info.fps_hz))))
        images = _BandImages(n_buf)
        for j, t_s, img in frames:
            buf.append(img)
            images.add(img)
            times[j] = t_s
            if len(buf) == n_buf:
                break
        bands = images.bands(path=video)
        rows = {b.name: (b.fy0, b.fy1) for b in bands}
    else:
        rows = {b.name: (b.y0, b.y1) for b in bands}
    pos = {b.name: np.full((info.n_frames, b.x1 - b.x0), np.nan, np.float32) for b in bands}
    shapes = {b.name: (rows[b.name][1] - rows[b.name][0], b.x1 - b.x0) for b in bands}
    if position == "centroid":  # the per-band constants and the float work space made once
        work = {b.name: np.empty(shapes[b.name], np.uint8) for b in bands}
        consts = {b.name: (np.ascontiguousarray(np.broadcast_to(darkness_levels(b), shapes[b.name])),
                           _moment_rows(shapes[b.name][0])) for b in bands}
        floats = {b.name: np.empty(shapes[b.name], np.float32) for b in bands}
        locators = {b.name: (lambda crop, b, w, p, c=consts[b.name], f=floats[b.name]: _centroids(crop, *c, w, f, p))
                    for b in bands}
    else:
        work = {b.name: np.empty(shapes[b.name], np.float32) for b in bands}
        locators = {b.name: (lambda crop, b, w, p: np.copyto(p, POSITIONS[position](crop, b, w))) for b in bands}
    jobs = [(b, k, *rows[b.name], pos[b.name], work[b.name], locators[b.name]) for k, b in enumerate(bands)]
    edges = np.zeros(len(bands), np.int64)  # weights > 0 in the crops' first and last rows, per band

    def measure(j, img):
        for b, k, r0, r1, p, w, locate in jobs:
            locate(img[r0:r1, b.x0:b.x1], b, w, p[j])
            edges[k] += np.count_nonzero(w[0]) + np.count_nonzero(w[-1])

    with np.errstate(invalid="ignore", divide="ignore"):  # a column with nothing dark: 0 / 0, NaN
        for j, img in enumerate(buf):
            measure(j, img)
        del buf
        n_seen = int(np.count_nonzero(np.isfinite(times)))
        for j, t_s, img in frames:  # the same decoder goes on: one pass over the video
            measure(j, img)
            times[j] = t_s
            n_seen = j + 1
    for b, touched in zip(bands, edges):
        b.edge_fraction = float(touched / max(1, n_seen * (b.x1 - b.x0)))
    return pos, times, bands, n_seen, max(b.edge_fraction for b in bands)


def read_views(video: Path, progress=None, position: str = "centroid",
               ) -> tuple[list[lib.View], io.VideoInfo, list[Band], np.ndarray]:
    """Stream the video once and build the direct and shadow position matrices (paper step 1).

    The beam is first measured in narrow crops around the bands seen in the first frames; if it touched a
    crop's edge in more than ``EDGE_TOLERANCE`` of (frame, column), the video is read a second time with
    the full crops (half-way to the other band).

    ``position``: ``"centroid"`` (sub-pixel darkness centroid, the default) or ``"argmin"`` (the paper's
    row of the darkest pixel, for comparison).

    Returns the views, the video's description, the bands found and the frame times (s).

    Raises
    ------
    HarnessError
        The video is too short, or has no beam.
    """
    info = io.probe(video)
    if info.n_frames < 16 or info.duration_s < MIN_DURATION_S:
        raise HarnessError(f"video too short for C2: {info.n_frames} frames ({info.duration_s:.2f} s); "
                           f"at least {MIN_DURATION_S:g} s are needed", path=video,
                           hint="the shaker sweep must be filmed for several seconds")
    with contextlib.closing(io.read_ahead(io.iter_frames(video, gray=True), DECODE_AHEAD, batch=DECODE_BATCH)) as decoder:
        pos, times, bands, n_seen, edge = _measure_all(decoder, info, video, progress, position=position)
    if edge > EDGE_TOLERANCE and any((b.fy0, b.fy1) != (b.y0, b.y1) for b in bands):
        with contextlib.closing(io.read_ahead(io.iter_frames(video, gray=True), DECODE_AHEAD, batch=DECODE_BATCH)) as decoder:
            pos, times, bands, n_seen, edge = _measure_all(decoder, info, video, progress, bands, position)
        for b in bands:
            b.passes = 2

    t_s = times[:n_seen]
    if not (np.isfinite(t_s).all() and np.all(np.diff(t_s) > 0)):  # not expected from harness.io: fall back
        t_s = np.arange(n_seen) / info.fps_hz

    def view(b: Band) -> lib.View:
        w, x = bin_columns(pos[b.name][:n_seen].T, np.arange(b.x0, b.x1, dtype=float), MAX_COLUMNS)
        mean = np.nanmean(w, axis=1, keepdims=True) if np.isfinite(w).any() else 0
        w = np.nan_to_num(w - mean, nan=0.0)
        return lib.View(b.name, w, x, info.width, info.fps_hz, t_s=t_s)

    with ThreadPoolExecutor(len(bands)) as pool:  # numpy and the FFT release the GIL: one core per view
        views = list(pool.map(view, bands))
    return views, info, bands, t_s


def bin_columns(w: np.ndarray, x: np.ndarray, max_columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Average adjacent columns by the smallest whole factor leaving at most ``max_columns`` (NaN-aware).

    Adjacent columns are exposed ``1 / f_sh`` apart (0.02 rad at 60 Hz on the SURVISHNO phone), so a bin is
    the beam at its mean column ``x`` and time; binning lowers the noise and the cost of what follows.
    Returns ``(w, x)`` as float64.
    """
    k = max(1, -(-len(x) // max_columns))
    n = len(x) // k
    if k == 1:
        return w.astype(float), x
    blocks = w[:n * k].reshape(n, k, -1)
    if np.isfinite(blocks).all():
        wb = blocks.mean(axis=1, dtype=float)
    else:
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bins stay NaN
            wb = np.nanmean(blocks, axis=1, dtype=float)
    return wb, x[:n * k].reshape(n, k).mean(axis=1)


def analyse(views: list[lib.View], f_fr_hz: float, n_max: int = 4, paper: bool = False,
            camera: Camera | None = None) -> dict:
    """Steps 2 and 3 on position matrices: the result of :func:`solve` without the video part.

    ``camera``: the phone as the contest's C1 video shows it (:func:`solvers.lib.c1_pipeline.camera`):
    the readout is searched within :func:`solvers.lib.c2_core.prior_readouts` of its readout time
    (``readout_s * f_fr``, whatever the two videos' sizes), in its scan direction; the other ``{S, N}``
    (``rival``) is looked for there. Without it: the readouts ``[C_MIN, C_MAX]``, both directions, and the
    rival over the phone's range ``[PHONE_C_MIN, PHONE_C_MAX]``.

    ``paper=True`` runs the paper's steps 2 and 3 as written (for comparison): the paper's ``rho``
    (no rigid-motion removal), every frame counted (no aliased-frequency gate), and each mode read at
    the frame of maximal (unsmoothed) envelope, without the resonance fit; envelope and instantaneous
    frequency of the ODS as it is (not :func:`solvers.lib.c2_core.rigid_envelope_frequency`).

    Returns
    -------
    dict
        ``modes_hz``, ``shutter_hz``, ``scan_direction``, ``readout_fraction``, ``views`` (per view: ``S``,
        ``N``, ``rho`` (weighted mean), ``peak_frame``), ``direction_scores`` (best total per direction and the
        ``{S, N}`` each gives), ``score`` (the mean over views), ``readout_bounds`` (the readouts searched),
        ``rival`` (:class:`solvers.lib.c2_core.Rival` or None; not computed with ``paper``), and the arrays
        ``f_hz`` (per view) and ``envelope`` (per view) per frame.
    """
    if paper:  # the paper's frame times j / f_fr too
        views = [lib.View(v.name, v.w, v.x, v.n_image_columns, v.f_fr_hz, min_alias_hz=0.0) for v in views]
    if camera is None:
        grid, directions, bounds = None, lib.SCAN_DIRECTIONS, (lib.C_MIN, lib.C_MAX)
        rival_grid = np.arange(lib.PHONE_C_MIN, lib.PHONE_C_MAX + 1e-9, lib.RIVAL_STEP)
    else:
        grid, directions = lib.prior_readouts(f_fr_hz * camera.readout_s), (camera.direction,)
        bounds, rival_grid = (float(grid[0]), float(grid[-1])), grid
    cand = lib.search(views, n_max=n_max, rigid=not paper, readouts=grid, directions=directions, bounds=bounds)
    n_c = views[0].n_image_columns
    out = {"modes_hz": {}, "shutter_hz": f_fr_hz * n_c / cand.readout, "scan_direction": cand.direction,
           "readout_fraction": cand.readout, "views": {}, "f_hz": {}, "envelope": {}, "score": cand.score,
           "readout_bounds": bounds,
           "rival": None if paper else lib.rival(views, cand, rival_grid, directions=directions, n_max=n_max)}

    def final(v: lib.View):
        S, N = cand.SN[v.name]
        v = cand.views.get(v.name, v)  # corrected for the frame times with its {S, N}
        rho, energy, At, pt = v.rho(S, N, cand.direction, cand.readout, rigid=not paper)
        if paper:
            f, env = lib.instantaneous_frequency(At, pt, f_fr_hz), At.mean(axis=0)
        else:
            env, f = lib.rigid_envelope_frequency(At, pt, f_fr_hz, v.common_dt_s)
        f_peak, jp = lib.mode_frequency(env, f, f_fr_hz, smooth_s=0.0 if paper else 0.5)
        fit = (lib.Resonance(f_peak, float("nan"), False, (jp, jp + 1)) if paper
               else lib.fit_resonance(env, f, f_fr_hz, f_peak, t_s=v.t_s[1:]))
        return v, S, N, rho, energy, f, env, f_peak, jp, fit

    with ThreadPoolExecutor(pool_size(len(views))) as pool:
        finals = list(pool.map(final, views))
    for v, S, N, rho, energy, f, env, f_peak, jp, fit in finals:
        # arrays indexed by frame j = 0..J-1 (the unfolded ones start at j = 1)
        out["f_hz"][v.name] = np.concatenate([f[:1], f])
        out["envelope"][v.name] = np.concatenate([env[:1], env])
        out["modes_hz"][v.name] = fit.f0_hz
        out["views"][v.name] = {"S": S, "N": N, "rho": lib.score(rho, energy), "peak_frame": jp + 1,
                                "peak_hz": f_peak, "fit_ok": fit.ok, "zeta": fit.zeta if fit.ok else None}
        if v.jitter_phase_rms_rad is not None:  # irregular frame times only: regular results stay as they were
            out["views"][v.name]["jitter_phase_rms_rad"] = v.jitter_phase_rms_rad
    out["direction_scores"] = {
        d: {n: {"S": b["SN"][n][0], "N": b["SN"][n][1], "rho": b["scores"][n]} for n in b["SN"]}
        | {"readout_fraction": b["readout"]} for d, b in sorted(cand.by_direction.items())}
    return out


def solve(video: Path, progress=None, camera: Camera | None = None) -> tuple[dict, list[tuple[float, float, str]]]:
    """Run the solver on a video: the C2.json content and the C2.csv rows ``(t, f_hz, view)``.

    ``camera``: the same phone's C1 camera (:func:`camera_of`), which then fixes the readout prior.
    """
    views, info, bands, t = read_views(Path(video), progress)
    res = analyse(views, info.fps_hz, camera=camera)
    n_smooth = max(1, int(round(0.5 * info.fps_hz)))
    peak_px = {n: float(lib.smooth(res["envelope"][n], n_smooth).max()) for n in VIEWS}
    jitter = max(res["views"][n].get("jitter_phase_rms_rad", 0.0) for n in VIEWS)
    # beyond the jitter limit a low rho may be the jitter's: warn (below), refuse only a beam that does not move
    min_rho = MIN_RHO if jitter <= JITTER_WARN_RAD else 0.5
    weak = [n for n in VIEWS if res["views"][n]["rho"] < min_rho or peak_px[n] < MIN_ENVELOPE_PX]
    if weak:
        found = ", ".join(f"{n}: rho {res['views'][n]['rho']:.2f}, peak envelope {peak_px[n]:.3f} px" for n in weak)
        raise HarnessError(f"no beam vibration found: the dark bands do not move as a bending mode ({found}; "
                           f"a vibrating beam has rho >= {MIN_RHO} and an envelope >= {MIN_ENVELOPE_PX} px)",
                           path=video, hint="C2 needs a vibrating beam filmed along the image rows")
    if not all(np.isfinite(res["modes_hz"][n]) for n in VIEWS) or not np.isfinite(res["shutter_hz"]):
        raise HarnessError("the beam's frequencies could not be estimated (non-finite result)", path=video,
                           hint="check that the video shows the beam vibrating for several seconds")
    env = np.stack([lib.smooth(res["envelope"][n], n_smooth) for n in VIEWS])
    f_frames = np.stack([np.nan_to_num(res["f_hz"][n], nan=0.0) for n in VIEWS])
    # beyond the paper: f_j smoothed over 0.3 s, which lowers the track's mean error (docs/solvers-c2.md)
    f = np.stack([lib.smooth(fv, int(round(CSV_SMOOTH_S * info.fps_hz))) for fv in f_frames])
    pick = np.argmax(env, axis=0)
    rows = [(float(tj), float(f[k, j]), VIEWS[k]) for j, (tj, k) in enumerate(zip(t, pick))]
    doc = {
        "modes_hz": {n: round(res["modes_hz"][n], 4) for n in VIEWS},
        "shutter_hz": round(res["shutter_hz"], 2),
        "scan_direction": res["scan_direction"],
        "readout_fraction": round(res["readout_fraction"], 5),
        # which video fixed the readouts searched: C2 alone ([0.85, 1]) or C1's camera (within 5 % of it)
        "f_sh_source": "c2" if camera is None else "c1",
        "readout_prior": [round(c, 5) for c in res["readout_bounds"]],
        # at a bound of the prior the true f_sh may lie beyond it
        "readout_at_bound": bool(min(abs(res["readout_fraction"] - c) for c in res["readout_bounds"]) < 1e-3),
        "frame_rate_hz": info.fps_hz,
        "views": {n: {**{k: (round(x, 4) if isinstance(x, float) else x) for k, x in res["views"][n].items()},
                      "peak_time_s": float(t[res["views"][n]["peak_frame"]]),
                      **next(b for b in bands if b.name == n).as_dict()} for n in VIEWS},
        "direction_scores": {d: {n: (round(s, 5) if n == "readout_fraction" else
                                     {"S": s["S"], "N": s["N"], "rho": round(s["rho"], 4)}) for n, s in per.items()}
                             for d, per in res["direction_scores"].items()},
        "solver": NAME,
    }
    doc["modes_sigma_hz"] = {n: round(mode_sigma_hz(res["f_hz"][n], res["views"][n]["peak_frame"], info.fps_hz,
                                                     n_smooth, res["views"][n]["peak_hz"], res["modes_hz"][n]), 4)
                              for n in VIEWS}
    if camera is not None:
        doc["c1_camera"] = camera.as_dict()
    doc.update(sn_rival(res, camera is None))
    if all("jitter_phase_rms_rad" in res["views"][n] for n in VIEWS):  # irregular frame times (corrected)
        doc["jitter_phase_rms_rad"] = round(jitter, 4)
        doc["jitter_warning"] = None
    if jitter > JITTER_WARN_RAD:
        e_ms = 1e3 * float(np.std(views[0].offset_s))  # the frame times' offsets from their grid (lib.frame_grid)
        doc["jitter_warning"] = (
            f"frame times wander by {e_ms:.2f} ms RMS, a jitter phase 2 pi f e_j of "
            f"{doc['jitter_phase_rms_rad']:.2f} rad RMS at these modes (above {JITTER_WARN_RAD} rad): the jitter "
            f"correction is not trusted there; the modes may be off by 1 Hz or more, or {{S, N}} wrong")
    return doc, rows


def sn_rival(res: dict, alone: bool) -> dict:
    """``sn_rival`` (the best other ``{S, N}``: direction, readout, ``{S, N}`` per view, mean rho and its gap below
    the answer) and ``sn_warning`` (C2 alone, a rival better by more than :data:`AMBIGUITY_MARGIN`; else None)."""
    r = res["rival"]
    if r is None:
        return {"sn_rival": None, "sn_warning": None}
    gap = res["score"] - r.score
    rival = {"scan_direction": r.direction, "readout_fraction": round(r.readout, 5),
             "views": {n: {"S": r.SN[n][0], "N": r.SN[n][1]} for n in r.SN}, "rho": round(r.score, 5),
             "rho_below_answer": round(gap, 5)}
    warning = None
    if alone and -gap > AMBIGUITY_MARGIN:
        sn = ", ".join(f"{n} ({s[0]:+d}, {s[1]})" for n, s in r.SN.items())
        warning = (f"another {{S, N}} fits better: {sn} at readout {r.readout:.3f} ({r.direction}) scores rho "
                   f"{r.score:.4f} against {res['score']:.4f} for the answer, found with the readout prior "
                   f"[{lib.C_MIN}, {lib.C_MAX}]: this phone likely reads out outside it and the modes may be wrong; "
                   f"give the solver the contest's C1 video (the same phone) to fix f_sh")
    return {"sn_rival": rival, "sn_warning": warning}


def camera_of(contest: ContestVideos | None) -> tuple[Camera | None, dict]:
    """The camera of the contest's C1 video (None without one, or if C1 cannot tell it) and a note for C2.json."""
    video = None if contest is None else contest.video("c1")
    if video is None:
        return None, {}
    try:
        cam = c1_camera(video)
    except HarnessError as exc:
        return None, {"c1_camera": {"error": exc.one_line()}}
    if not cam.estimated:
        return None, {"c1_camera": {**cam.as_dict(), "error": "C1 could not estimate f_sh: not used"}}
    return cam, {}


def solve_c2(video: Path, out_dir: Path, contest: ContestVideos | None = None) -> None:
    """Solve C2 on ``video``: write ``out_dir/C2.json`` and ``out_dir/C2.csv`` (``t,f_hz,view``).

    ``contest``: the contest's videos; with a C1 video, its camera fixes the readout prior (:func:`solve`).
    """
    cam, note = camera_of(contest)
    doc, rows = solve(Path(video), camera=cam)
    doc.update(note)
    out_dir = Path(out_dir)
    atomic.write_json(out_dir / "C2.json", doc)
    atomic.write_text(out_dir / "C2.csv", "t,f_hz,view\n" + "".join(f"{t:.6f},{f:.4f},{v}\n" for t, f, v in rows))


def main(argv: list[str] | None = None) -> int:
    """``python -m solvers.c2_unfold --video V --out DIR``; prints the C2.json it writes."""
    out: list[Path] = []

    def solve_and_keep(video: Path, out_dir: Path, contest: ContestVideos | None = None) -> None:
        solve_c2(video, out_dir, contest)
        out.append(out_dir / "C2.json")

    code = standalone_main(argv, solve_and_keep, "python -m solvers.c2_unfold", __doc__.splitlines()[0])
    if out:
        print(out[0].read_text(), end="")
    return code


if __name__ == "__main__":
    sys.exit(main())
