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

from harness import atomic, io
from harness.errors import HarnessError
from harness.solver_api import standalone_main
from solvers.lib import c1_motion
from solvers.lib.c1_core import LatticeFits, rectify_angles
from solvers.lib.c1_speed import estimate_direction, estimate_f_sh, lattice_fits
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


def analyse(video: str | Path, *, n_rings: int, mark_all_frames: bool = True, quadratic: bool = False,
            stop: int | None = None) -> Analysis:
    """Locate, calibrate, stream, fit each frame, estimate the scan direction and ``f_sh``.

    ``quadratic`` fits each frame's lattice with a curvature (speed change within the frame);
    ``stop``: read the first ``stop`` frames only.
    """
    video = Path(video)
    with FrameStream(video, stop=stop) as stream:  # one decoding for both passes, running on while the rotor is located
        geo = locate_rotor(video, n_rings=n_rings, stream=stream)
        track = track_video(video, geo, mark_all_frames=mark_all_frames, stream=stream)
    track, m_info = compensated(track, geo, quadratic)
    if track.fits is None:  # the lattice fitted once, on the edges as the camera's motion leaves them
        track = dataclasses.replace(track, fits=lattice_fits(track, geo, quadratic=quadratic))
    fits = track.fits
    with np.errstate(all="ignore"):
        direction, d_info = estimate_direction(track, fits)
        f_sh, f_info = estimate_f_sh(track, geo, fits, direction)
    diag = {**geo.summary(), **m_info, **d_info, **f_info,
            "fit_rms_median_rev": float(np.median(fits.rms[np.isfinite(fits.rms)])) if np.isfinite(fits.rms).any() else None,
            "frames_without_fit": int(np.sum(fits.n_used == 0)),
            "centre_lost_share": centre_lost_share(track),
            "mark_found": geo.mark_ref_spec is not None}
    return Analysis(video, geo, track, fits, direction, f_sh, diag)


def centre_lost_share(track: Track) -> float | None:
    """The share of frames whose hub rim was not found (their centre is the last frame's): None if not recorded.

    Such a frame's edges are read about a centre off by the camera's step; on the shaken tiny videos
    the frames so lost are where E's errors are (``solvers.lib.c1_sigma.CENTRE_LOST_SHARE``).
    """
    if track.ray_frame is None or track.t_s.size == 0:
        return None
    rim = np.bincount(track.ray_frame[track.ray_kind == c1_motion.RIM], minlength=track.t_s.size)
    return round(float(np.mean(rim == 0)), 4)


def compensated(track: Track, geo: Geometry, quadratic: bool) -> tuple[Track, dict]:
    """The track with the centre's motion within frames removed (:mod:`solvers.lib.c1_motion`), when it shows.

    The centre's offset is fitted per frame from the hub rim and the blade tips; when it stands out
    of its noise, every edge and the singular feature are taken about the centre at their own
    column's time and each frame's lattice is fitted on the moved edges. Otherwise the track is returned
    as it is (:func:`analyse` then fits it: its fits are made once, after this, since the shaken and
    rolled videos' edges move here).
    """
    if track.ray_frame is None or geo.r_tip <= 0:
        return track, {"camera_motion": "not measured"}
    motion = c1_motion.centre_motion(track.ray_frame, track.ray_phi, track.ray_radius, track.ray_kind,
                                     track.centre, geo.r_tip, fits=track.motion_fits)
    info = {"centre_motion_in_frame_rms_px": round(motion.intra_frame_rms_px(), 4),
            "centre_motion_noise_px": round(motion.noise_px(), 4),
            "centre_motion_compensated": motion.significant()}
    moved = track
    if motion.significant():
        moved = c1_motion.compensate_track(track, geo, motion,
                                           lambda th: rectify_angles(th, geo.ellipse_eps, geo.ellipse_tilt_rev))
    if track.roll_frame is not None:  # a static background shows the camera's roll
        roll_rad = c1_motion.without_reference_roll(track.roll_frame, track.roll_x, track.roll_rad)
        rolls, rms, noise = c1_motion.roll_significant(track.roll_frame, roll_rad)
        info.update({"camera_roll_rms_deg": round(float(np.degrees(rms)), 4),
                     "camera_roll_noise_deg": round(float(np.degrees(noise)), 5), "camera_roll_compensated": rolls})
        if rolls:
            moved = c1_motion.derolled_track(dataclasses.replace(moved, roll_rad=roll_rad))
    if moved is track:
        return track, info
    return dataclasses.replace(moved, fits=lattice_fits(moved, geo, quadratic=quadratic)), info


#: Seconds of a C1 video :func:`camera` reads: the still start, the start-up (the scan direction's vote) and
#: the first set point (the f_sh regression): readout70 at scale 0.5, readout fraction 0.69988 from 4 s, 0.70019
#: from 8 s (true 0.70); ``docs/benchmarks.md``.
CAMERA_S = 4.0
#: Blade rings :func:`camera` measures: one (the f_sh regression needs no more).
CAMERA_RINGS = 1


@dataclasses.dataclass(frozen=True)
class Camera:
    """The rolling shutter a C1 video shows: what a video of another challenge filmed by the same phone can use.

    ``readout_s = n_columns / f_sh_hz`` is the time the scan of a frame lasts (the sensor's, whatever the
    image's size); ``readout_fraction = f_fr_hz * readout_s`` (``docs/conventions.md``).
    """

    direction: str
    f_sh_hz: float
    f_fr_hz: float
    n_columns: int
    estimated: bool
    seconds_read: float

    @property
    def readout_s(self) -> float:
        return self.n_columns / self.f_sh_hz

    @property
    def readout_fraction(self) -> float:
        return self.f_fr_hz * self.readout_s

    def as_dict(self) -> dict:
        return {"f_sh_hz": round(self.f_sh_hz, 2), "scan_direction": self.direction,
                "readout_fraction": round(self.readout_fraction, 5), "f_sh_estimated": self.estimated,
                "seconds_read": round(self.seconds_read, 3)}


def camera(video: str | Path, *, seconds: float = CAMERA_S, n_rings: int = CAMERA_RINGS) -> Camera:
    """The scan direction and ``f_sh`` of a C1 video, from its first ``seconds`` (paper Sec. 3.4).

    :func:`analyse` on the first frames, one blade ring, the singular feature tracked through the
    start-up only: what the estimates need, at a fraction of a C1 solver's cost.

    Raises
    ------
    HarnessError
        No rotor, or it never moves clearly in those seconds.
    """
    info = io.probe(video)
    stop = max(1, int(round(seconds * info.fps_hz)))
    a = analyse(video, n_rings=n_rings, mark_all_frames=False, stop=stop)
    n = int(a.track.t_s.size)
    return Camera(a.direction, float(a.f_sh_hz), float(a.geo.fps_hz), int(a.geo.width),
                  bool(a.diagnostics.get("f_sh_estimated", False)), n / a.geo.fps_hz)


def write_outputs(out_dir: str | Path, a: Analysis, ias_hz: np.ndarray, *, name: str, method: str,
                  paper_section: str, extra: dict | None = None, confidence=None) -> None:
    """Write ``C1.csv``, ``C1_centre.csv`` and ``C1.json`` into ``out_dir``.

    ``confidence``: a :class:`solvers.lib.c1_sigma.Confidence`, whose ``ias_sigma_hz`` becomes
    ``C1.csv``'s third column and whose figures go into ``C1.json``.
    """
    out_dir = Path(out_dir)
    ias_hz = np.asarray(ias_hz, float)
    if ias_hz.shape != a.track.t_s.shape or not np.all(np.isfinite(ias_hz)):
        raise HarnessError("internal error: the speed has not one finite value per frame", path=a.video)
    if confidence is None:
        rows = "".join(f"{t:.6f},{w:.6f}\n" for t, w in zip(a.track.t_s, ias_hz))
        atomic.write_text(out_dir / "C1.csv", "t,ias_hz\n" + rows)
    else:
        rows = "".join(f"{t:.6f},{w:.6f},{s:.6g}\n" for t, w, s in zip(a.track.t_s, ias_hz, confidence.ias_sigma_hz))
        atomic.write_text(out_dir / "C1.csv", "t,ias_hz,ias_sigma_hz\n" + rows)
    rows = "".join(f"{t:.6f},{x:.3f},{y:.3f}\n" for t, (x, y) in zip(a.track.t_s, a.track.centre))
    atomic.write_text(out_dir / "C1_centre.csv", "t,x_px,y_px\n" + rows)
    c = a.track.centre
    mag = np.abs(ias_hz)
    sign = float(np.sign(np.sum(ias_hz)))
    meta = {
        "solver": name, "method": method, "paper_section": paper_section,
        "fps_hz": a.geo.fps_hz, "n_frames": int(a.track.t_s.size), "width": a.geo.width, "height": a.geo.height,
        "f_sh_hz": round(a.f_sh_hz, 3), "scan_direction": a.direction,
        **(confidence.as_json() if confidence is not None else {}),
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
