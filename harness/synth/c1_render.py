"""Rendering the hypnotic fan: an anti-aliased polar texture of the rotor, sampled column by column.

The rotor (blades, inner disc with holes, hexagonal screw with its hardness
index M1, a stain M2; paper Sec. 3.3.1 and Fig. 4) is drawn once as a colour
texture over ``(r, alpha)``: radius in pixels of the rotor plane (rows, 0.5 px
apart) by angle in the rotor frame (columns, one revolution, with column 0
repeated at the end so that bilinear sampling wraps). Every shape edge is drawn
with a 1-px linear ramp computed from its signed distance in pixels, so the
texture is already anti-aliased at the pixel scale everywhere, at the rim as
near the screw.

A frame is then rendered pixel by pixel inverse-mapped: each pixel of the
rotor's bounding box, at its column's exposure time ``t_ij`` (rolling shutter,
``docs/conventions.md``), is taken to the rotor plane about the rotation
centre at that time (undoing the perspective ellipse), its angle is reduced by
``theta(t_ij)`` and the texture is sampled there with :func:`cv2.remap`.
``t_ij`` is the middle of the column's exposure. An exposure smears the texture
along the angle (a box of ``|omega| * exposure_s`` rev, the camera's roll rate
included); a long one is cut into sub-exposures (one per 2 ms unless
``exposure_subsamples`` says), each rendered at its own time with its own
smear and averaged, so that the rotation centre's and the camera's motion and
a changing speed within the exposure are integrated too (a short exposure is
one sub-exposure: the camera's shift during 1/4000 s, below 0.2 px for 10 px
RMS at 8 Hz, is not smeared). A hand-held camera (:mod:`harness.synth.camera`)
moves the whole scene at each column's time: the rotation centre and, with the checker
background, the static strips above and below the rotor; its roll turns the
rotor's apparent angle as well. Lighting, autofocus blur, sensor noise and
8-bit quantisation are applied last. A lens distortion
(:mod:`harness.synth.lens`) is applied by inverse mapping: every output pixel
is rendered at its undistorted position, at its own (output) column's time.
"""

from __future__ import annotations

from collections import OrderedDict

import cv2
import numpy as np

from harness.conventions import scan_index
from harness.synth.lighting import flicker_gain

#: Texture radial step, px of the rotor plane.
TEXTURE_DR_PX = 0.5
#: Width of the anti-aliasing ramp of every edge, px.
AA_PX = 1.0
#: The checker background's grey (8-bit DN, RGB).
GREY_RGB = (120.0, 120.0, 118.0)
#: Longest sub-exposure when ``exposure_subsamples`` is 0 (auto), s: at most 0.03 rev at 14 rev/s.
SUB_EXPOSURE_S = 0.002


def exposure_subsamples(p) -> int:
    """Sub-exposures a column's exposure is integrated with: ``p.exposure_subsamples``, or one per 2 ms."""
    if p.exposure_subsamples > 0:
        return int(p.exposure_subsamples)
    return max(1, int(np.ceil(p.exposure_s / SUB_EXPOSURE_S - 1e-9)))


def sub_exposure_offsets_s(exposure_s: float, n: int) -> np.ndarray:
    """Middles of ``n`` equal sub-exposures relative to the exposure's middle, s (``[0.0]`` for one)."""
    return exposure_s * ((np.arange(n) + 0.5) / n - 0.5)


def _coverage(sd_px: np.ndarray) -> np.ndarray:
    """Fraction of a pixel inside a shape whose signed distance (negative inside) is ``sd_px``."""
    return np.clip(0.5 - sd_px / AA_PX, 0.0, 1.0, dtype=np.float32)


def _blend(img: np.ndarray, cover: np.ndarray, rgb) -> None:
    """Paint colour ``rgb`` over ``img`` (n, m, 3) with the coverage ``cover`` (n, m), in place."""
    rgb = np.asarray(rgb, dtype=np.float32)
    img += cover[..., None] * (rgb - img)


def blade_centre_rev(p, r_px: np.ndarray) -> np.ndarray:
    """Rotor-frame angle of blade 0's centre line at radius ``r_px`` (a swept blade curves with radius)."""
    radius = p.rotor_radius_px
    u = np.clip((np.asarray(r_px) / radius - p.hub_radius_rel) / (1.0 - p.hub_radius_rel), 0.0, 1.0)
    return p.blade_phase_rev + p.blade_sweep_rev * u * u


def blade_edges_rev(p, r_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotor-frame angles of the blades' two edges at radius ``r_px``.

    Returns
    -------
    ccw_edge, cw_edge : ndarray, shape (n_blades,)
        Angles (rev, in [0, 1)) of each blade's counter-clockwise and clockwise edge.
    """
    c = blade_centre_rev(p, r_px) + np.arange(p.n_blades) / p.n_blades
    half = 0.5 * p.blade_duty / p.n_blades
    return np.mod(c + half, 1.0), np.mod(c - half, 1.0)


def rotor_texture(p) -> np.ndarray:
    """The rotor's colour texture, float32 (n_rad, n_ang + 1, 3).

    Row ``k`` is the radius ``k * 0.5`` px, column ``m`` the rotor-frame angle ``m / n_ang`` rev
    (the last column repeats the first).
    """
    radius = p.rotor_radius_px
    n_rad = int(np.ceil((radius + 4.0) / TEXTURE_DR_PX)) + 2
    n_ang = texture_columns(p)
    r = (np.arange(n_rad, dtype=np.float32) * TEXTURE_DR_PX)[:, None]
    a = (np.arange(n_ang, dtype=np.float32) / n_ang)[None, :]
    x = r * np.cos(2 * np.pi * a)
    y = r * np.sin(2 * np.pi * a)
    img = np.empty((n_rad, n_ang, 3), dtype=np.float32)
    img[...] = np.asarray(p.black_rgb, dtype=np.float32)

    # blades: angular distance to the nearest blade centre line, as an arc length
    period = 1.0 / p.n_blades
    d = np.mod(a - blade_centre_rev(p, r) + 0.5 * period, period) - 0.5 * period
    sd_ang = (np.abs(d) - 0.5 * p.blade_duty * period) * 2 * np.pi * np.maximum(r, 1.0)
    _blend(img, _coverage(np.maximum(sd_ang, r - radius)), p.blade_rgb)
    # inner disc
    _blend(img, _coverage(np.broadcast_to(r - p.hub_radius_rel * radius, img.shape[:2])), p.hub_rgb)
    # holes (the black background shows through)
    for h in range(p.n_holes):
        ang = 2 * np.pi * (p.hole_phase_rev + h / p.n_holes)
        hc = p.holes_radius_rel * radius
        dist = np.hypot(x - hc * np.cos(ang), y - hc * np.sin(ang))
        _blend(img, _coverage(dist - p.hole_radius_rel * radius), p.black_rgb)
    # stain M2: a soft elliptic blot
    ang = 2 * np.pi * p.stain_angle_rev
    sc = p.stain_radius_rel * radius
    ex, ey = x - sc * np.cos(ang), y - sc * np.sin(ang)
    along = (ex * np.cos(ang) + ey * np.sin(ang)) / (p.stain_size_rel[0] * radius)
    across = (-ex * np.sin(ang) + ey * np.cos(ang)) / (p.stain_size_rel[1] * radius)
    soft = np.sqrt(np.clip(1.0 - (along * along + across * across), 0.0, 1.0)).astype(np.float32)
    _blend(img, soft * p.stain_alpha, p.stain_rgb)
    # hexagonal screw head (apothem = circumradius cos 30 deg)
    screw = p.screw_radius_rel * radius
    sd_hex = np.full(img.shape[:2], -np.inf, dtype=np.float32)
    for k in range(6):
        nrm = 2 * np.pi * (p.screw_phase_rev + (k + 0.5) / 6)
        sd_hex = np.maximum(sd_hex, x * np.cos(nrm) + y * np.sin(nrm))
    _blend(img, _coverage(sd_hex - screw * np.cos(np.pi / 6)), p.screw_rgb)
    # hardness index M1: a small dark dot on the screw head
    ang = 2 * np.pi * p.mark_angle_rev
    mc = p.mark_radius_rel * radius
    dist = np.hypot(x - mc * np.cos(ang), y - mc * np.sin(ang))
    _blend(img, _coverage(dist - max(p.mark_size_rel * radius, 0.75)), p.mark_rgb)
    return np.concatenate([img, img[:, :1]], axis=1)


def ellipse_matrix(p) -> np.ndarray:
    """The perspective ellipse: image offset (px, y up) = ``M @`` rotor-plane offset (px).

    ``M = R(tilt) diag(1, 1 + ellipse_rel) R(-tilt)``: the span along the tilted axis is longer by ``ellipse_rel``.
    """
    c, s = np.cos(np.radians(p.ellipse_tilt_deg)), np.sin(np.radians(p.ellipse_tilt_deg))
    rot = np.array([[c, -s], [s, c]])
    return rot @ np.diag([1.0, 1.0 + p.ellipse_rel]) @ rot.T


def texture_columns(p) -> int:
    """Angular samples of the texture: 0.5 px apart at the rotor's rim."""
    return int(8 * np.ceil(2 * np.pi * p.rotor_radius_px / TEXTURE_DR_PX / 8))


class FanRenderer:
    """Renders frame ``j`` of the C1 video for parameters ``p`` (a :class:`harness.synth.c1.C1Params`).

    Parameters
    ----------
    p : C1Params
        Parameters.
    theta_rev : callable
        The angle law.
    speed_hz : callable
        The exact instantaneous speed (for the motion blur).
    centre_px : callable
        ``centre_px(t_s) -> (x, y)``: the rotation centre in image pixels (y down) at times ``t_s``.
    seed : int
        Noise seed; frame ``j`` draws from ``default_rng([seed, 0xC1, j])``.
    frame_times_s : ndarray, optional
        The frame times ``t_j``; ``j / f_fr_hz`` if None.
    camera : harness.synth.camera.CameraMotion, optional
        The camera's motion; a still camera if None.
    lens : harness.synth.lens.Lens, optional
        The lens' radial distortion; a perfect lens if None.
    """

    def __init__(self, p, theta_rev, speed_hz, centre_px, seed: int, frame_times_s: np.ndarray | None = None,
                 camera=None, lens=None):
        self.p = p
        #: frame times t_j (s): j / f_fr unless the phone's are irregular
        self.t_frames = (np.arange(p.n_frames) / p.f_fr_hz if frame_times_s is None
                         else np.asarray(frame_times_s, dtype=float))
        self.theta_rev = theta_rev
        self.speed_hz = speed_hz
        self.centre_px = centre_px
        self.camera = camera if camera is not None and camera.moves else None
        self._poses: dict[float, object] = {}  # frame _poses_frame's camera poses by sub-exposure offset
        self._poses_frame = None
        self.lens = lens if lens is not None and lens.distorts else None
        self.n_sub = exposure_subsamples(p)
        self.seed = int(seed)
        texture = rotor_texture(p)
        self.n_ang = texture.shape[1] - 1
        #: the rotor texture over one turn, 8-bit (a 1-px edge ramp keeps ~1/200 px of position)
        self.texture_u8 = np.clip(np.rint(texture[:, :-1]), 0, 255).astype(np.uint8)
        self._blurred: OrderedDict[int, np.ndarray] = OrderedDict()
        # bounding box of the rotor over the whole video (centre excursion + ellipse + margin)
        reach = p.rotor_radius_px * (1.0 + abs(p.ellipse_rel)) + p.orbit_px + abs(p.shift_x_px_per_hz) * 20 + 4
        cx0, cy0 = p.centre_x_px, p.centre_y_px
        #: how far the camera moves any point of the frame, px (0 for a still camera)
        self.camera_reach_px = 0.0
        if self.camera is not None:
            t_all = np.arange(0.0, self.t_frames[-1] + 2.0 / p.f_fr_hz, 1e-3)
            ox, oy = self.camera.centre_px
            self.camera_reach_px = self.camera.reach_px(t_all, np.hypot(ox, oy)) + 1.0
            reach += self.camera.reach_px(t_all, np.hypot(cx0 - ox, cy0 - oy) + reach) + 1.0
        if self.lens is not None:
            corner = max(np.hypot(x - self.lens.centre_px[0], y - self.lens.centre_px[1])
                         for x in (0, p.width_px) for y in (0, p.height_px))
            self.lens.check_monotonic(corner)
            lx, ly = self.lens.centre_px
            reach += self.lens.reach_px(np.hypot(abs(cx0 - lx) + reach, abs(cy0 - ly) + reach +
                                                 abs(p.drift_y_px_per_s) * p.duration_s)) + 1.0
        y_lo = cy0 - reach - max(0.0, -p.drift_y_px_per_s * p.duration_s)
        y_hi = cy0 + reach + max(0.0, p.drift_y_px_per_s * p.duration_s)
        self.x0, self.x1 = max(0, int(np.floor(cx0 - reach))), min(p.width_px, int(np.ceil(cx0 + reach)) + 1)
        self.y0, self.y1 = max(0, int(np.floor(y_lo))), min(p.height_px, int(np.ceil(y_hi)) + 1)
        self.xs = np.arange(self.x0, self.x1, dtype=np.float64)
        self.ys = np.arange(self.y0, self.y1, dtype=np.float32)[:, None]
        self.scan = scan_index(p.width_px, p.scan_direction)[self.x0:self.x1]
        self.m_inv = np.linalg.inv(ellipse_matrix(p)).astype(np.float32)
        if self.lens is not None:  # every output pixel's undistorted position (the frame's, and the box's)
            gx, gy = np.meshgrid(np.arange(p.width_px, dtype=float), np.arange(p.height_px, dtype=float))
            ux, uy = self.lens.undistort(gx, gy)
            self.lens_x, self.lens_y = ux.astype(np.float32), uy.astype(np.float32)
            self.box_ux = self.lens_x[self.y0:self.y1, self.x0:self.x1]
            self.box_uy = self.lens_y[self.y0:self.y1, self.x0:self.x1]
        # fixed lighting over the box: a gentle gradient
        gx = (self.xs - cx0)[None, :] / p.rotor_radius_px
        gy = (self.ys - cy0) / p.rotor_radius_px
        self.light = (1.0 + p.light_gradient_rel[0] * gx + p.light_gradient_rel[1] * gy).astype(np.float32)
        # sensor noise: Gaussian quantiles of 256 equiprobable levels, indexed by random bytes
        from scipy.special import ndtri  # the normal quantile; here: importing the synthesis need not pay for scipy

        self._noise_lut = (p.noise_std_dn * ndtri((np.arange(256) + 0.5) / 256)).astype(np.float32)
        bg = np.asarray(p.black_rgb, dtype=np.float32)[None, :] + self._noise_lut[:, None]
        self._background_lut = np.clip(np.rint(bg), 0, 255).astype(np.uint8).reshape(256, 1, 3)
        #: the static scene behind the rotor (float32 RGB, frame-sized), None for plain black
        self.scene = checker_scene(p, self.y0, self.y1) if p.background == "checker" else None
        #: the bands of rows the scene's pattern can reach through the camera (the rest is uniform black);
        #: under a flickering light the whole frame, whose columns are lit differently
        self.flickers = p.flicker_depth > 0 and p.flicker_hz > 0
        whole = self.flickers or (self.lens is not None and self.scene is not None)
        self.scene_bands: list[slice] = [slice(0, p.height_px)] if whole else []
        if self.scene is not None and not whole:
            marked = np.any(self.scene != self.scene[0, 0], axis=(1, 2))
            pad = int(np.ceil(self.camera_reach_px)) + 2 + int(np.ceil(3 * p.autofocus_sigma_px))
            grown = np.convolve(marked, np.ones(2 * pad + 1), mode="same") > 0
            edges = np.flatnonzero(np.diff(np.concatenate([[0], grown.astype(int), [0]])))
            self.scene_bands = [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]

    def camera_pose(self, j: int, offset_s: float = 0.0):
        """The camera's pose at the exposure time of every column of frame ``j``, plus ``offset_s`` (a
        sub-exposure's), computed once per frame and offset."""
        if self._poses_frame != j:
            self._poses, self._poses_frame = {}, j
        if offset_s not in self._poses:
            p = self.p
            t = self.t_frames[j] + scan_index(p.width_px, p.scan_direction) / p.f_sh_hz
            self._poses[offset_s] = self.camera.pose(t + offset_s if offset_s else t)
        return self._poses[offset_s]

    def column_times_s(self, j: int) -> np.ndarray:
        """Exposure times of the box's columns in frame ``j``."""
        return self.t_frames[j] + self.scan / self.p.f_sh_hz

    def _texture_for(self, speed_hz: float, exposure_s: float) -> np.ndarray:
        """The 8-bit texture over two turns, smeared along the angle by an exposure (odd box, cached)."""
        k = int(round(abs(speed_hz) * exposure_s * self.n_ang))
        k = k + 1 - k % 2
        if k not in self._blurred:
            body = self.texture_u8
            if k > 1:
                pad = k // 2 + 1
                wrapped = np.concatenate([body[:, -pad:], body, body[:, :pad]], axis=1)
                body = cv2.blur(wrapped, (k, 1))[:, pad:-pad]
            self._blurred[k] = np.ascontiguousarray(np.concatenate([body, body, body[:, :1]], axis=1))
            while len(self._blurred) > 4:
                self._blurred.popitem(last=False)
        return self._blurred[k]

    def autofocus_sigma_px(self, t_s: float) -> float:
        """Blur of the autofocus episode at ``t_s``: a trapezoid (ramps of ``autofocus_ramp_s``)."""
        p = self.p
        if p.autofocus_duration_s <= 0 or p.autofocus_sigma_px <= 0:
            return 0.0
        u = t_s - p.autofocus_start_s
        ramp = max(p.autofocus_ramp_s, 1e-9)
        level = np.clip(min(u, p.autofocus_duration_s - u) / ramp, 0.0, 1.0)
        return float(level * p.autofocus_sigma_px)

    def rotor_box(self, j: int) -> np.ndarray:
        """The rotor's bounding box in frame ``j`` before lighting, blur and noise: (h, w, 3), uint8 for one
        sub-exposure, float32 (their mean) for several."""
        if self.n_sub == 1:
            return self.rotor_box_at(j, 0.0, self.p.exposure_s)
        offsets = sub_exposure_offsets_s(self.p.exposure_s, self.n_sub)
        acc = np.zeros((self.y1 - self.y0, self.x1 - self.x0, 3), np.float32)
        for offset in offsets:
            acc += self.rotor_box_at(j, float(offset), self.p.exposure_s / self.n_sub)
        acc *= np.float32(1.0 / self.n_sub)
        return acc

    def rotor_box_at(self, j: int, offset_s: float, exposure_s: float) -> np.ndarray:
        """The rotor's bounding box in frame ``j`` seen by an exposure of ``exposure_s`` centred ``offset_s``
        after each column's time: uint8 (h, w, 3).

        The pixel angle comes from :func:`cv2.cartToPolar` (error below 1e-2 degree, i.e. below
        0.08 px at the rim of the full-scale rotor).
        """
        t = self.column_times_s(j)
        if offset_s:
            t = t + offset_s
        theta = self.theta_rev(t)
        cx, cy = self.centre_px(t)
        mi = self.m_inv
        if self.camera is not None:  # rotor plane = M^-1 R(-roll) (image offset): per column
            pose = self.camera_pose(j, offset_s)
            pose = type(pose)(pose.shift_x_px[self.x0:self.x1], pose.shift_y_px[self.x0:self.x1],
                              pose.roll_rad[self.x0:self.x1], pose.centre_px)
            cx, cy = pose.to_image(cx, cy)
            psi = pose.roll_rad
            c, s = np.cos(psi).astype(np.float32), np.sin(psi).astype(np.float32)
            mi = [[(mi[0, 0] * c - mi[0, 1] * s)[None, :], (mi[0, 0] * s + mi[0, 1] * c)[None, :]],
                  [(mi[1, 0] * c - mi[1, 1] * s)[None, :], (mi[1, 0] * s + mi[1, 1] * c)[None, :]]]
        if self.lens is None:
            dx = (self.xs - cx).astype(np.float32)[None, :]
            dy = (cy.astype(np.float32)[None, :] - self.ys)  # y up
        else:  # each pixel at its undistorted position, at its own column's time
            dx = self.box_ux - cx.astype(np.float32)[None, :]
            dy = cy.astype(np.float32)[None, :] - self.box_uy
        vx = mi[0][0] * dx + mi[0][1] * dy
        vy = mi[1][0] * dx + mi[1][1] * dy
        r, phi = cv2.cartToPolar(vx, vy)
        n = self.n_ang
        # texture column of alpha = phi / 2 pi - theta, kept in [0, 2 n] by the two-turn texture
        map_x = phi * np.float32(n / (2 * np.pi))
        map_x += (n * (1.0 - np.mod(theta, 1.0))).astype(np.float32)[None, :]
        map_y = r * np.float32(1.0 / TEXTURE_DR_PX)
        t_mid = t[len(t) // 2]
        apparent_hz = self.speed_hz(t_mid) + (0.0 if self.camera is None else
                                              self.camera.roll_rad.rate(t_mid) / (2 * np.pi))
        tex = self._texture_for(float(apparent_hz), exposure_s)
        black = tuple(float(c) for c in self.p.black_rgb)
        return cv2.remap(tex, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=black)

    def frame(self, j: int) -> np.ndarray:
        """Frame ``j``: uint8 RGB (height_px, width_px, 3)."""
        p = self.p
        black = np.asarray(p.black_rgb, dtype=np.float32)
        box = self.rotor_box(j).astype(np.float32)
        box -= black
        box *= self.light[..., None]
        box += black
        sigma = self.autofocus_sigma_px(self.t_frames[j])
        if sigma > 0.05:
            box = cv2.GaussianBlur(box, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
        if self.flickers:  # each column lit as the lamp is at its exposure (after the optics' blur)
            box *= self.light_gain(j)[self.x0:self.x1].astype(np.float32)[None, :, None]
        box_slice = (slice(self.y0, self.y1), slice(self.x0, self.x1))
        rng = np.random.default_rng([self.seed, 0xC1, int(j)])
        shape = (p.height_px, p.width_px, 3)
        u = np.frombuffer(rng.bytes(int(np.prod(shape))), dtype=np.uint8).reshape(shape)
        # the background is black + noise: one look-up per pixel, straight to 8 bits; the scene's bands on top
        img = cv2.LUT(u, self._background_lut)
        for rows in self.scene_bands:
            band = self.scene_rows(j, rows, sigma)
            band += cv2.LUT(np.ascontiguousarray(u[rows]), self._noise_lut)
            np.maximum(band, 0.0, out=band)
            img[rows] = cv2.convertScaleAbs(band)
        box += cv2.LUT(np.ascontiguousarray(u[box_slice]), self._noise_lut)
        np.maximum(box, 0.0, out=box)
        img[box_slice] = cv2.convertScaleAbs(box)  # rounds and saturates to 0..255 (box >= 0 here)
        return img

    def scene_rows(self, j: int, rows: slice, sigma_px: float) -> np.ndarray:
        """Rows ``rows`` of the static scene as frame ``j`` sees them (each column at its time): float32 RGB."""
        p = self.p
        if self.scene is None:
            band = np.empty((rows.stop - rows.start, p.width_px, 3), np.float32)
            band[:] = np.asarray(p.black_rgb, np.float32)
        elif self.camera is None and self.lens is None:
            band = self.scene[rows].copy()
        elif self.camera is None:
            band = cv2.remap(self.scene, self.lens_x[rows], self.lens_y[rows], cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REPLICATE)
        else:  # seen through the moving camera, averaged over the sub-exposures
            if self.lens is None:
                xs = np.arange(p.width_px, dtype=np.float64)[None, :]
                ys = np.arange(rows.start, rows.stop, dtype=np.float64)[:, None]
            else:
                xs, ys = self.lens_x[rows].astype(np.float64), self.lens_y[rows].astype(np.float64)
            offsets = sub_exposure_offsets_s(p.exposure_s, self.n_sub) if self.n_sub > 1 else [0.0]
            band = None
            for offset in offsets:
                sx, sy = self.camera_pose(j, float(offset)).to_scene(xs, ys)
                seen = cv2.remap(self.scene, sx.astype(np.float32), sy.astype(np.float32), cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REPLICATE)
                band = seen if band is None else band + seen
            if len(offsets) > 1:
                band *= np.float32(1.0 / len(offsets))
        if sigma_px > 0.05 and self.scene is not None:  # the band is padded with black beyond the blur's reach
            band = cv2.GaussianBlur(band, (0, 0), sigma_px, borderType=cv2.BORDER_REPLICATE)
        if self.flickers:
            band *= self.light_gain(j).astype(np.float32)[None, :, None]
        return band

    def light_gain(self, j: int) -> np.ndarray:
        """The lamp's relative light at the exposure of every column of frame ``j`` (mains flicker)."""
        p = self.p
        t = self.t_frames[j] + scan_index(p.width_px, p.scan_direction) / p.f_sh_hz
        return flicker_gain(t, p.flicker_hz, p.flicker_depth, p.flicker_phase_rev, p.exposure_s)


def checker_scene(p, box_y0: int, box_y1: int) -> np.ndarray:
    """A static background: black with a strip of grey checkers above and below the rotor's box.

    Each strip is a row of squares (a twelfth of the frame width) alternating
    black and mid grey (the grey ones start at x = 0, pixel centres at integer
    coordinates), with 1-px anti-aliased edges, a square's height away
    from the frame's edge and from the rotor's box (so that no checker is
    hidden by the rotor whatever the camera's motion): horizontal edges show
    the vertical shift and the roll per column, vertical edges the horizontal
    shift. A strip is left out where there is no room for it.

    Returns
    -------
    ndarray, float32 (height_px, width_px, 3)
    """
    side = p.width_px / 12.0
    img = np.empty((p.height_px, p.width_px, 3), np.float32)
    img[:] = np.asarray(p.black_rgb, np.float32)
    u = np.mod(np.arange(p.width_px, dtype=np.float64) / side, 2.0)[None, :]  # grey where u < 1
    sd_x = np.where(u < 1.0, np.minimum(u, 1.0 - u), -np.minimum(u - 1.0, 2.0 - u)) * side
    ys = np.arange(p.height_px, dtype=np.float64)[:, None]
    for top in (side, box_y1 + side):
        room = top + side + side <= box_y0 if top < box_y0 else top + 2 * side <= p.height_px
        if room:
            sd = np.minimum(sd_x, np.minimum(ys - top, top + side - ys))
            _blend(img, np.clip(sd / AA_PX + 0.5, 0.0, 1.0).astype(np.float32), GREY_RGB)
    return img
