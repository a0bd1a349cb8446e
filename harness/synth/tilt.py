"""A C2 beam turned in the image: where its bent centre line crosses an image column.

The beam (or its shadow) is clamped at ``(clamp_x, row)`` and lies, at rest,
along the unit vector ``e_u = (sgn cos a, -sgn sin a)`` (image coordinates,
rows growing downward; ``sgn = +1`` when the tip is right of the clamp,
``a`` the angle, positive counter-clockwise as displayed,
``docs/conventions.md``). It bends along ``e_w = (sin a, cos a)`` (down the
image at ``a = 0``): the point at distance ``u`` from the clamp is at

    P(u) = (clamp_x, row) + u e_u + w(u) e_w,   w(u) = d phi(u / L) + b,

``d`` the tip deflection, ``phi`` the mode shape, ``b`` the base motion. A
rolling shutter exposes each image column at its own time, so what a column
shows is the point whose ``x`` is the column's: ``sgn cos(a) u + sin(a) w(u) =
x - clamp_x``, solved by Newton's method (a few iterations to 1e-10 px while
``|tan(a) w'| < 1``; beyond, a column crosses the bent beam more than once and
one crossing is drawn, ``u`` kept within half a length of the beam so that
the mode shape stays finite). At ``a = 0`` it is ``u = sgn (x - clamp_x)``,
the unturned beam of :class:`harness.synth.c2.C2Model`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Largest |angle| accepted (deg): beyond, a column crosses so much of the beam that it is no longer a bar.
MAX_ANGLE_DEG = 75.0
#: Newton's method stops when no position moved by more than this (px) or after ``MAX_ITER`` steps.
TOL_PX, MAX_ITER = 1e-10, 30


def crossing(x_px: np.ndarray, d_px: np.ndarray, base_px: np.ndarray, *, clamp_x_px: float, row_px: float,
             length_px: float, sgn: float, angle_deg: float, shape: Callable[[np.ndarray], np.ndarray],
             slope: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the bent centre line crosses image columns ``x_px`` (arrays broadcast together).

    Parameters
    ----------
    x_px : ndarray
        Image columns (pixel centres).
    d_px, base_px : ndarray
        Modal tip deflection and base motion (px, along ``e_w``) at each column's time.
    clamp_x_px, row_px : float
        The clamp (image column and row).
    length_px : float
        The beam's length (clamp to tip).
    sgn : float
        +1 if the tip lies right of the clamp at ``angle_deg = 0``, -1 if left.
    angle_deg : float
        The beam's angle to the image rows, counter-clockwise as displayed (deg).
    shape, slope : callable
        The mode shape ``phi(xi)`` (+1 at the tip) and its derivative ``d phi / d xi``.

    Returns
    -------
    row_px : ndarray
        Row of the centre line at each column.
    xi : ndarray
        Position along the beam seen there (0 clamp, 1 tip).
    half_factor : ndarray
        Vertical extent of a unit thickness at that point, ``sqrt(1 + w'^2) / |dx/du|``: the bar's vertical
        thickness is ``thickness_px * half_factor``.
    """
    a = np.deg2rad(angle_deg)
    ca, sa = np.cos(a), np.sin(a)
    x_rel = np.asarray(x_px, dtype=float) - clamp_x_px
    d = np.asarray(d_px, dtype=float)
    b = np.asarray(base_px, dtype=float)
    u = np.clip(np.broadcast_to(sgn * x_rel / ca, np.broadcast_shapes(x_rel.shape, d.shape, b.shape)),
                -0.5 * length_px, 1.5 * length_px)
    for _ in range(MAX_ITER):
        xi = u / length_px
        w_u = d * slope(xi) / length_px
        g = sgn * ca * u + sa * (d * shape(xi) + b) - x_rel
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.nan_to_num(g / (sgn * ca + sa * w_u), nan=0.0, posinf=0.0, neginf=0.0)
        u = np.clip(u - step, -0.5 * length_px, 1.5 * length_px)
        if not np.any(np.abs(step) > TOL_PX):
            break
    xi = u / length_px
    w = d * shape(xi) + b
    w_u = d * slope(xi) / length_px
    dx_du = np.maximum(np.abs(sgn * ca + sa * w_u), 0.05)  # a column along the bent beam: a tall bar, not infinite
    return row_px - sgn * sa * u + ca * w, xi, np.sqrt(1.0 + w_u * w_u) / dx_du


def rest_tip_px(clamp_x_px: float, row_px: float, length_px: float, sgn: float,
                angle_deg: float) -> tuple[float, float]:
    """``(x, y)`` of the tip of the beam at rest."""
    a = np.deg2rad(angle_deg)
    return float(clamp_x_px + sgn * length_px * np.cos(a)), float(row_px - sgn * length_px * np.sin(a))


def tip_x_px(d_px: np.ndarray, base_px: np.ndarray, *, clamp_x_px: float, length_px: float, sgn: float,
             angle_deg: float) -> np.ndarray:
    """Image column of the bent beam's tip (its ``x`` moves by ``sin(a)`` times the tip's deflection)."""
    a = np.deg2rad(angle_deg)
    return clamp_x_px + sgn * length_px * np.cos(a) + np.sin(a) * (np.asarray(d_px) + np.asarray(base_px))
