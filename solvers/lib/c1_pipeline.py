"""What the three C1 solvers share: reading the video once, the estimated camera parameters, the outputs.

:func:`analyse` runs the two passes of :mod:`solvers.lib.c1_track` and the
parameter estimations of :mod:`solvers.lib.c1_speed` (scan direction from the
start-up, ``f_sh`` from the single-frame / frame-to-frame ratio); each
solver then turns the result into a speed. :func:`write_outputs` writes
``C1.csv`` (``t,ias_hz``, one row per video frame), ``C1_centre.csv`` (the
rotation-centre track) and ``C1.json`` atomically. :func:`main` is the
``python -m solvers.c1_* --video V --out DIR`` entry point.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from harness import atomic
from harness.errors import HarnessError
from harness.solver_api import standalone_main
from solvers.lib.c1_core import LatticeFits, LatticeTracker
from solvers.lib.c1_speed import estimate_direction, estimate_f_sh
from solvers.lib.c1_track import FrameStream, Geometry, Track, locate_rotor, track_video


@dataclasses.dataclass
class Analysis:
    """A read C1 video with its estimated camera parameters."""

    video: Path
    geo: Geometry
    track: Track
    fits: LatticeFits
    direction: str
    f_sh_hz: float
    diagnostics: dict


def analyse(video: str | Path, *, n_rings: int, mark_all_frames: bool = True, quadratic: bool = False) -> Analysis:
    """Locate, calibrate, stream, fit each frame, estimate the scan direction and ``f_sh``.

    ``quadratic`` fits each frame's lattice with a curvature (speed change within the frame).
    """
    video = Path(video)
    with FrameStream(video) as stream:  # one decoding for both passes, running on while the rotor is located
        geo = locate_rotor(video, n_rings=n_rings, stream=stream)
        track = track_video(video, geo, mark_all_frames=mark_all_frames,
                            fitter=LatticeTracker(geo.n_blades, geo.cx, quadratic), stream=stream)
    fits = track.fits
    with np.errstate(all="ignore"):
        direction, d_info = estimate_direction(track, fits)
        f_sh, f_info = estimate_f_sh(track, geo, fits, direction)
    diag = {**geo.summary(), **d_info, **f_info,
            "fit_rms_median_rev": float(np.median(fits.rms[np.isfinite(fits.rms)])) if np.isfinite(fits.rms).any() else None,
            "frames_without_fit": int(np.sum(fits.n_used == 0)),
            "mark_found": geo.mark_ref_spec is not None}
    return Analysis(video, geo, track, fits, direction, f_sh, diag)


def write_outputs(out_dir: str | Path, a: Analysis, ias_hz: np.ndarray, *, name: str, method: str,
                  paper_section: str, extra: dict | None = None) -> None:
    """Write ``C1.csv``, ``C1_centre.csv`` and ``C1.json`` into ``out_dir``."""
    out_dir = Path(out_dir)
    ias_hz = np.asarray(ias_hz, float)
    if ias_hz.shape != a.track.t_s.shape or not np.all(np.isfinite(ias_hz)):
        raise HarnessError("internal error: the speed has not one finite value per frame", path=a.video)
    rows = "".join(f"{t:.6f},{w:.6f}\n" for t, w in zip(a.track.t_s, ias_hz))
    atomic.write_text(out_dir / "C1.csv", "t,ias_hz\n" + rows)
    rows = "".join(f"{t:.6f},{x:.3f},{y:.3f}\n" for t, (x, y) in zip(a.track.t_s, a.track.centre))
    atomic.write_text(out_dir / "C1_centre.csv", "t,x_px,y_px\n" + rows)
    c = a.track.centre
    mag = np.abs(ias_hz)
    sign = float(np.sign(np.sum(ias_hz)))
    meta = {
        "solver": name, "method": method, "paper_section": paper_section,
        "fps_hz": a.geo.fps_hz, "n_frames": int(a.track.t_s.size), "width": a.geo.width, "height": a.geo.height,
        "f_sh_hz": round(a.f_sh_hz, 3), "scan_direction": a.direction,
        "n_blades": a.geo.n_blades, "n_holes": a.geo.n_holes,
        "rotation_sign": "negative (clockwise)" if sign < 0 else "positive (counter-clockwise)",
        "ias_range_hz": [round(float(mag.min()), 4), round(float(mag.max()), 4)],
        "signed_speed_range_hz": [round(float(ias_hz.min()), 4), round(float(ias_hz.max()), 4)],
        "centre": {"file": "C1_centre.csv", "mean_px": np.round(c.mean(axis=0), 3).tolist(),
                   "min_px": np.round(c.min(axis=0), 3).tolist(), "max_px": np.round(c.max(axis=0), 3).tolist(),
                   "std_px": np.round(c.std(axis=0), 3).tolist()},
        "diagnostics": {**a.diagnostics, **(extra or {})},
    }
    atomic.write_text(out_dir / "C1.json", json.dumps(meta, indent=2, default=_jsonable, allow_nan=False) + "\n")


def _jsonable(x):
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x))


def main(argv, solve, name: str) -> int:
    """``python -m solvers.<name> --video V --out DIR`` (:func:`harness.solver_api.standalone_main`)."""
    return standalone_main(argv, solve, f"python -m solvers.{name}", f"C1 solver {name}")
