"""Radial lens distortion (Brown's model): where a pinhole image point lands through a real lens.

A phone's lens bends straight lines: barrel (``k1 < 0``, the usual wide-angle
case) or pincushion (``k1 > 0``). Brown's radial model maps an undistorted
point ``u`` (the ideal perspective image, pixels) to the distorted one

    d = c + (u - c) (1 + k1 r^2 + k2 r^4),    r = |u - c| / norm_px

about the principal point ``c``, the radius normalised by ``norm_px`` (here
the frame's half-diagonal, so that ``k1`` is the relative displacement of a
corner). A renderer needs the inverse, each output pixel's undistorted
position: the radial equation ``rho = r (1 + k1 r^2 + k2 r^4)`` is solved for
``r`` by Newton's method, exact to rounding wherever the map is monotonic
(its derivative stays positive over the frame, checked).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Lens:
    """A radial distortion ``(k1, k2)`` about ``centre_px`` (x right, y down), radii normalised by ``norm_px``."""

    k1: float
    k2: float
    centre_px: tuple[float, float]
    norm_px: float

    @property
    def distorts(self) -> bool:
        """False for a perfect lens (both coefficients 0)."""
        return self.k1 != 0 or self.k2 != 0

    def _gain(self, r2: np.ndarray) -> np.ndarray:
        return 1.0 + self.k1 * r2 + self.k2 * r2 * r2

    def distort(self, x_px, y_px, t_s=None) -> tuple[np.ndarray, np.ndarray]:
        """Where undistorted image points land in the image (``t_s`` is unused: a lens does not move)."""
        cx, cy = self.centre_px
        dx, dy = np.asarray(x_px, dtype=float) - cx, np.asarray(y_px, dtype=float) - cy
        g = self._gain((dx * dx + dy * dy) / self.norm_px ** 2)
        return cx + dx * g, cy + dy * g

    #: the camera-like name: an undistorted image point to the image
    to_image = distort

    def undistort(self, x_px, y_px) -> tuple[np.ndarray, np.ndarray]:
        """The undistorted points that land at image points ``(x_px, y_px)`` (the inverse of :meth:`distort`)."""
        cx, cy = self.centre_px
        dx, dy = np.asarray(x_px, dtype=float) - cx, np.asarray(y_px, dtype=float) - cy
        rho = np.hypot(dx, dy) / self.norm_px
        r = rho.copy()
        for _ in range(30):
            r2 = r * r
            step = (r * self._gain(r2) - rho) / (1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2)
            r -= step
            if np.all(np.abs(step) < 1e-13):
                break
        scale = np.divide(r, rho, out=np.ones_like(r), where=rho > 0)
        return cx + dx * scale, cy + dy * scale

    def _covering_radii(self, rho_max_px: float) -> np.ndarray:
        """Undistorted normalised radii from 0 to the one seen at ``rho_max_px`` (ValueError if the map folds
        before reaching it: not one-to-one)."""
        rho_max = rho_max_px / self.norm_px
        r = np.linspace(0.0, 3.0 * rho_max + 1e-9, 3072)
        r2 = r * r
        slope = 1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2
        reached = np.flatnonzero(r * self._gain(r2) >= rho_max)
        end = int(reached[0]) + 1 if reached.size else r.size
        if not reached.size or np.any(slope[:end] <= 0):
            raise ValueError(f"lens k1={self.k1}, k2={self.k2} folds the frame over itself (not one-to-one): "
                             "use smaller coefficients")
        return r[:end]

    def check_monotonic(self, rho_max_px: float) -> None:
        """Raise ``ValueError`` unless the map is one-to-one over the points seen within ``rho_max_px`` of the
        centre (the frame)."""
        self._covering_radii(rho_max_px)

    def reach_px(self, r_max_px: float) -> float:
        """The largest displacement of an undistorted point within ``r_max_px`` of the centre, px."""
        r = np.linspace(0.0, r_max_px / self.norm_px, 1024)
        return float(np.max(np.abs(r * (self._gain(r * r) - 1.0))) * self.norm_px)


def frame_lens(k1: float, k2: float, centre_rel: tuple[float, float], width_px: int, height_px: int) -> Lens:
    """The lens of a ``width_px`` x ``height_px`` frame: principal point at ``centre_rel`` of the frame size
    (``(0.5, 0.5)``: the frame's centre, as the camera's roll), radii normalised by the half-diagonal."""
    return Lens(float(k1), float(k2), (centre_rel[0] * width_px, centre_rel[1] * height_px),
                0.5 * float(np.hypot(width_px, height_px)))
