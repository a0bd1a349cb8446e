"""C1, the hypnotic fan: a rolling-shutter video of a drill-driven fan, its zebra-tape soundtrack, exact truth.

Paper (SURVISHNO 2019 contest), Sec. 3: a white fan rotor with 10 blades and an
inner disc with 6 holes, a hexagonal screw with a hardness index (M1) and a
stain (M2), filmed at 30 fps by a phone whose rolling shutter scans the 1080
columns right to left in 0.923 of a frame period (``f_sh = f_fr N_C / 0.923``,
Sec. 3.4); the fan is still for about a second, then turns at negative speed
through hand-held drill set points up to about 14 rev/s (Fig. 1); the rotation
centre orbits once per revolution and drifts slowly (Fig. 3); the fan is seen
slightly elliptic (Sec. 3.2.2); the autofocus blurs the video for a moment
(Sec. 3.1). The soundtrack is the optical probe's TTL on a 36-mark zebra tape
with one odd mark at the splice (Sec. 3.5), through the phone's audio input,
lagging the video by 127 ms.

Every knob is a field of :class:`C1Params` (described with its paper source in
``docs/synthetic-c1.md``); :func:`generate` writes the video and the truth files
(``docs/contest-format.md``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness import atomic
from harness.conventions import (SCAN_DIRECTIONS, SURVISHNO_AUDIO_LAG_S, SURVISHNO_READOUT_FRACTION,
                                 check_stored_rotation, mean_speed_over_frames_hz)
from harness.synth import camera, phone, zebra
from harness.synth.c1_render import FanRenderer, blade_edges_rev
from harness.synth.lens import Lens, frame_lens
from harness.synth.speed_profile import AngleLaw, drill_knots, trigger_knots

#: The paper's frame: 1080 columns (scanned) by 1920 rows, portrait.
FULL_WIDTH_PX, FULL_HEIGHT_PX = 1080, 1920
#: What is behind the fan: ``plain`` black (the paper's video), or ``checker`` strips above and below the
#: rotor, static in the scene, that show the camera's own motion.
BACKGROUNDS = ("plain", "checker")


@dataclass(frozen=True)
class C1Params:
    """Every knob of the synthetic C1 video (units in the names; pixel sizes at the output scale).

    See ``docs/synthetic-c1.md`` for each knob's default and paper source.
    """

    preset: str = "survishno2019"
    scale: float = 1.0
    # camera
    f_fr_hz: float = 30.0
    width_px: int = FULL_WIDTH_PX
    height_px: int = FULL_HEIGHT_PX
    shutter_ratio: float = SURVISHNO_READOUT_FRACTION
    f_sh_hz: float = 30.0 * FULL_WIDTH_PX / SURVISHNO_READOUT_FRACTION
    scan_direction: str = "rtl"
    duration_s: float = 40.5
    exposure_s: float = 0.00025
    exposure_subsamples: int = 0  # sub-exposures integrating a column's exposure; 0: one per 2 ms (c1_render)
    video_crf: int = 18
    video_preset: str = "faster"
    video_bitrate_bps: int = 0  # constant bit-rate cap at 1080x1920 (harness.io.bitrate_at_size); 0: video_crf
    # rotor geometry (radii relative to the rotor radius)
    n_blades: int = 10
    n_holes: int = 6
    rotor_radius_px: float = 0.42 * FULL_WIDTH_PX
    centre_x_px: float = 0.5 * FULL_WIDTH_PX
    centre_y_px: float = 0.47 * FULL_HEIGHT_PX
    hub_radius_rel: float = 0.45
    blade_duty: float = 0.5
    blade_sweep_rev: float = 0.03
    blade_phase_rev: float = 0.02
    holes_radius_rel: float = 0.28
    hole_radius_rel: float = 0.065
    hole_phase_rev: float = 0.04
    screw_radius_rel: float = 0.09
    screw_phase_rev: float = 0.01
    mark_radius_rel: float = 0.045
    mark_size_rel: float = 0.018
    mark_angle_rev: float = 0.3
    stain_radius_rel: float = 0.37
    stain_angle_rev: float = 0.62
    stain_size_rel: tuple[float, float] = (0.05, 0.032)
    stain_alpha: float = 0.85
    # colours (8-bit DN, RGB)
    black_rgb: tuple[float, float, float] = (19.0, 20.0, 23.0)
    blade_rgb: tuple[float, float, float] = (222.0, 224.0, 220.0)
    hub_rgb: tuple[float, float, float] = (228.0, 228.0, 224.0)
    screw_rgb: tuple[float, float, float] = (150.0, 152.0, 158.0)
    mark_rgb: tuple[float, float, float] = (45.0, 42.0, 40.0)
    stain_rgb: tuple[float, float, float] = (196.0, 164.0, 120.0)
    light_gradient_rel: tuple[float, float] = (0.04, -0.03)
    noise_std_dn: float = 2.0
    # perspective: image = R(tilt) diag(1, 1 + ellipse_rel) R(-tilt) rotor plane
    ellipse_rel: float = 0.02
    ellipse_tilt_deg: float = 8.0
    # speed profile: knots (t_s, omega_hz) of a piecewise-linear speed, and the once-per-revolution ripple
    speed_knots: tuple[tuple[float, float], ...] = ()
    theta0_rev: float = 0.0
    ripple_rel: float = 0.007
    ripple_phase_rev: float = 0.15
    # the drill: a torque ripple at the motor's frequency (motor_ratio periods per rotor turn), and a hand's
    # trigger transients (a V-shaped dip of trigger_dip_rel of the speed at trigger_accel_hz_per_s, every
    # trigger_period_s from trigger_start_s; speed_profile.trigger_knots); 0: off
    motor_ripple_rel: float = 0.0
    motor_ratio: float = 12.0
    motor_phase_rev: float = 0.0
    trigger_accel_hz_per_s: float = 0.0
    trigger_dip_rel: float = 0.4
    trigger_period_s: float = 1.0
    trigger_start_s: float = 1.5
    # rotation centre: orbit phase-locked to theta, amplitude orbit_px (omega / orbit_ref_hz)^2, capped;
    # an x shift with the speed (torque reaction: steps at regime changes); a slow y drift (support sagging)
    orbit_px: float = 2.0
    orbit_ref_hz: float = 14.0
    orbit_phase_rev: float = 0.2
    orbit_aspect: float = 0.8
    shift_x_px_per_hz: float = -0.1
    drift_y_px_per_s: float = 0.08
    # hand-held camera (harness.synth.camera): each axis's shift and the roll about the optical axis are
    # band-limited random motions, evaluated at every column's time; the checker background shows them
    shake_rms_px: float = 0.0
    shake_band_hz: tuple[float, float] = (2.0, 8.0)
    roll_rms_deg: float = 0.0
    roll_band_hz: tuple[float, float] = (0.5, 5.0)
    background: str = "plain"
    # lens distortion (harness.synth.lens): Brown's radial k1, k2 about the principal point lens_centre_rel
    # (relative to the frame size), radii normalised by the frame's half-diagonal; 0: a perfect lens
    lens_k1: float = 0.0
    lens_k2: float = 0.0
    lens_centre_rel: tuple[float, float] = (0.5, 0.5)
    # mains flicker (harness.synth.lighting): the light pulses at flicker_hz by flicker_depth of its mean
    flicker_hz: float = 100.0
    flicker_depth: float = 0.0
    flicker_phase_rev: float = 0.0
    # autofocus episode: Gaussian blur ramping in and out
    autofocus_start_s: float = 21.3
    autofocus_duration_s: float = 1.1
    autofocus_ramp_s: float = 0.35
    autofocus_sigma_px: float = 4.0
    # zebra tape and probe
    zebra_marks: int = 36
    odd_mark: int = 17
    odd_ratio: float = 0.7
    mark_jitter_std: float = 0.003
    tape_duty: float = 0.5
    tape_phase_rev: float = 0.013
    # soundtrack
    audio_rate_hz: int = 48000
    audio_lag_s: float = SURVISHNO_AUDIO_LAG_S
    audio_highpass_hz: float = 20.0
    audio_gain: float = 0.6
    audio_clip: float = 0.9
    audio_snr_db: float = 40.0
    audio_polarity: int = 1
    # file
    stored_rotation_deg: int = 0
    frame_jitter_s: float = 0.0

    def __post_init__(self):
        if self.scan_direction not in SCAN_DIRECTIONS:
            raise ValueError(f"scan_direction must be one of {SCAN_DIRECTIONS}, not {self.scan_direction!r}")
        check_stored_rotation(self.stored_rotation_deg, self.scan_direction)
        if self.width_px % 2 or self.height_px % 2 or self.width_px < 2 or self.height_px < 2:
            raise ValueError(f"frame size must be even (H.264 4:2:0), not {self.width_px}x{self.height_px}")
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background must be one of {BACKGROUNDS}, not {self.background!r}")
        if not 0.0 <= self.flicker_depth <= 1.0:
            raise ValueError(f"flicker_depth must be within [0, 1], not {self.flicker_depth}")
        if not 0.0 <= self.trigger_dip_rel <= 1.0 or self.trigger_accel_hz_per_s < 0 or self.trigger_period_s <= 0:
            raise ValueError("need trigger_dip_rel within [0, 1], trigger_accel_hz_per_s >= 0, trigger_period_s > 0")
        if self.motor_ratio <= 0 or self.exposure_subsamples < 0 or self.exposure_s < 0 or self.video_bitrate_bps < 0:
            raise ValueError("need motor_ratio > 0 and exposure_s, exposure_subsamples, video_bitrate_bps >= 0")
        if self.n_blades < 1 or self.n_holes < 0 or self.zebra_marks < 2:
            raise ValueError("need n_blades >= 1, n_holes >= 0 and zebra_marks >= 2")
        if not (self.f_fr_hz > 0 and self.f_sh_hz > 0 and self.duration_s > 0):
            raise ValueError("f_fr_hz, f_sh_hz and duration_s must be positive")
        if self.width_px / self.f_sh_hz > 1.0 / self.f_fr_hz * (1 + 1e-9):
            raise ValueError("the scan of a frame cannot last longer than the frame period (f_sh >= f_fr * N_C)")

    @property
    def n_frames(self) -> int:
        """Frames in the video."""
        return int(round(self.duration_s * self.f_fr_hz))

    @property
    def n_audio_samples(self) -> int:
        """Audio samples: as long as the video."""
        return int(round(self.n_frames / self.f_fr_hz * self.audio_rate_hz))


def _even(x: float) -> int:
    return max(2, 2 * int(round(x / 2.0)))


def _survishno_knots() -> tuple[tuple[float, float], ...]:
    # Fig. 1: still ~1 s, then hand-held drill set points (a bit uneven), up to ~14 rev/s, negative
    return drill_knots(1.0, set_points_hz=(-2.7, -5.3, -7.6, -10.1, -12.4, -13.9, -9.2),
                       hold_s=(3.6, 4.2, 4.5, 4.3, 4.7, 5.4, 3.2), ramp_s=(0.9, 1.1, 0.8, 1.2, 1.0, 1.3, 1.5),
                       sag_rel=(0.02, -0.015, 0.01, 0.02, -0.01, 0.012, -0.02))


def _tiny_knots() -> tuple[tuple[float, float], ...]:
    return drill_knots(1.0, set_points_hz=(-3.1, -9.2), hold_s=(1.2, 1.1), ramp_s=(0.7, 1.0), sag_rel=(0.02, -0.01))


def _ltr60_knots() -> tuple[tuple[float, float], ...]:
    # a faster fan, turning counter-clockwise (positive), up to 26.7 rev/s = 0.445 f_fr at 60 fps
    return drill_knots(0.8, set_points_hz=(4.2, 9.5, 15.3, 21.0, 26.4, 17.8),
                       hold_s=(2.2, 2.6, 2.8, 2.8, 3.0, 2.0), ramp_s=(0.6, 0.8, 0.9, 1.0, 1.1, 1.4),
                       sag_rel=(0.02, -0.01, 0.015, -0.01, 0.01, -0.02))


def _ltr60_tiny_knots() -> tuple[tuple[float, float], ...]:
    return drill_knots(0.6, set_points_hz=(9.5, 26.0), hold_s=(1.0, 1.4), ramp_s=(0.8, 1.2), sag_rel=(0.02, 0.01))


def _noisy_knots() -> tuple[tuple[float, float], ...]:
    # up and down between set points, up to 13.5 rev/s (0.45 f_fr), negative
    return drill_knots(1.5, set_points_hz=(-5.8, -11.6, -8.3, -13.3, -10.4),
                       hold_s=(3.5, 3.8, 3.2, 4.0, 2.8), ramp_s=(1.0, 1.2, 0.7, 1.4, 0.9),
                       sag_rel=(-0.02, 0.015, -0.01, 0.012, 0.02))


def _noisy_tiny_knots() -> tuple[tuple[float, float], ...]:
    return drill_knots(0.8, set_points_hz=(-5.8, -13.0), hold_s=(1.0, 1.4), ramp_s=(0.8, 1.0), sag_rel=(-0.02, 0.01))


def _pal25_knots() -> tuple[tuple[float, float], ...]:
    # 25 fps: up to 10.7 rev/s (0.43 f_fr), a short still start, a slow-down in the middle
    return drill_knots(0.5, set_points_hz=(-3.6, -7.4, -10.6, -6.1, -9.8),
                       hold_s=(3.5, 3.8, 4.2, 3.0, 4.2), ramp_s=(0.8, 1.0, 1.3, 0.9, 0.8),
                       sag_rel=(0.015, -0.02, 0.01, 0.02, -0.01))


def _pal25_tiny_knots() -> tuple[tuple[float, float], ...]:
    return drill_knots(0.5, set_points_hz=(-4.0, -10.5), hold_s=(1.2, 1.4), ramp_s=(0.9, 1.0), sag_rel=(0.02, 0.01))


@dataclass(frozen=True)
class Preset:
    """How :func:`params_for` builds a preset (``docs/synthetic-c1.md``, ``docs/variants.md``).

    Attributes
    ----------
    scale : float
        Default image scale (relative to 1080x1920).
    duration_s : float
        Default duration.
    knots : callable
        The speed profile's knots.
    knobs : dict
        :class:`C1Params` fields set before scaling; the pixel sizes among them (:data:`SCALED_KNOBS`) are
        given at scale 1 and scaled like the defaults.
    floors : dict
        Set after scaling: for a pixel size, the larger of the scaled value and this floor (small frames keep
        the centre motion and the autofocus visible); any other field is set to this value.
    geometry : (radius, x, y)
        Rotor radius relative to the frame width, centre relative to the frame size (plus 0.3 px and
        0.2 px: off the pixel grid).
    """

    scale: float
    duration_s: float
    knots: Callable[[], tuple[tuple[float, float], ...]]
    knobs: dict[str, Any] = dataclasses.field(default_factory=dict)
    floors: dict[str, Any] = dataclasses.field(default_factory=dict)
    geometry: tuple[float, float, float] = (0.42, 0.5, 0.47)


#: Pixel sizes of :class:`C1Params` given at scale 1 and multiplied by the scale.
SCALED_KNOBS = ("orbit_px", "shift_x_px_per_hz", "drift_y_px_per_s", "autofocus_sigma_px", "shake_rms_px")
TINY_SCALE = 128.0 / FULL_WIDTH_PX
_TINY_FLOORS = {"autofocus_start_s": 2.4, "autofocus_duration_s": 0.5, "autofocus_ramp_s": 0.15,
                "orbit_ref_hz": 9.0, "orbit_px": 0.5, "drift_y_px_per_s": 0.1, "autofocus_sigma_px": 1.5}

# The variant contests (docs/variants.md): other cameras, fans, noise and tapes; each has a quick "-tiny" form.
_LTR60 = {"f_fr_hz": 60.0, "shutter_ratio": 0.88, "scan_direction": "ltr", "n_blades": 7, "n_holes": 5,
          "blade_duty": 0.42, "blade_sweep_rev": 0.05, "blade_phase_rev": 0.07, "hole_phase_rev": 0.11,
          "exposure_s": 0.00015, "theta0_rev": 0.3, "ripple_rel": 0.006, "ripple_phase_rev": 0.6,
          "orbit_ref_hz": 24.0, "shift_x_px_per_hz": -0.06, "autofocus_start_s": 11.0,
          "mark_angle_rev": 0.8, "stain_angle_rev": 0.15, "audio_lag_s": 0.094}
_NOISY = {"n_blades": 12, "n_holes": 4, "noise_std_dn": 6.0, "exposure_s": 0.0004, "ripple_rel": 0.012,
          "orbit_px": 5.0, "orbit_ref_hz": 12.0, "orbit_phase_rev": 0.55, "orbit_aspect": 0.6,
          "shift_x_px_per_hz": -0.25, "drift_y_px_per_s": 0.2, "ellipse_rel": 0.06, "ellipse_tilt_deg": -15.0,
          "light_gradient_rel": (0.07, -0.05), "autofocus_start_s": 12.7, "autofocus_duration_s": 1.4,
          "autofocus_sigma_px": 5.0, "zebra_marks": 30, "odd_mark": 5, "odd_ratio": 1.6, "mark_jitter_std": 0.005,
          "audio_snr_db": 32.0}
#: readout70: the SURVISHNO phone and fan but for a sensor reading out in 70 % of the frame period (shared with C2).
_READOUT70 = {"shutter_ratio": 0.70}
_PAL25 = {"f_fr_hz": 25.0, "shutter_ratio": 0.95, "scan_direction": "ltr", "n_blades": 8, "n_holes": 3,
          "noise_std_dn": 2.5, "ellipse_rel": 0.035, "ellipse_tilt_deg": 25.0, "blade_sweep_rev": 0.015,
          "hole_radius_rel": 0.08, "orbit_ref_hz": 10.0, "orbit_phase_rev": 0.9, "autofocus_start_s": 15.2,
          "zebra_marks": 40, "odd_mark": 30, "odd_ratio": 0.55, "audio_lag_s": 0.085}

#: Every C1 preset (the names of harness.synth.contest.PRESETS).
PRESETS: dict[str, Preset] = {
    "survishno2019": Preset(1.0, 40.5, _survishno_knots),
    "tiny": Preset(TINY_SCALE, 5.0, _tiny_knots, floors=_TINY_FLOORS),
    "ltr60": Preset(0.5, 22.0, _ltr60_knots, _LTR60),
    "ltr60-tiny": Preset(TINY_SCALE, 5.0, _ltr60_tiny_knots, _LTR60, {**_TINY_FLOORS, "orbit_ref_hz": 18.0}),
    "noisy": Preset(0.5, 24.0, _noisy_knots, _NOISY, geometry=(0.40, 0.52, 0.45)),
    "noisy-tiny": Preset(TINY_SCALE, 5.0, _noisy_tiny_knots, _NOISY,
                         {**_TINY_FLOORS, "autofocus_start_s": 2.6, "autofocus_duration_s": 0.6,
                          "orbit_px": 1.2, "drift_y_px_per_s": 0.25, "autofocus_sigma_px": 1.8},
                         geometry=(0.40, 0.52, 0.45)),
    "pal25": Preset(0.5, 24.0, _pal25_knots, _PAL25, geometry=(0.38, 0.48, 0.52)),
    "pal25-tiny": Preset(TINY_SCALE, 5.0, _pal25_tiny_knots, _PAL25, {**_TINY_FLOORS, "orbit_ref_hz": 7.0},
                         geometry=(0.38, 0.48, 0.52)),
    "readout70": Preset(0.5, 24.0, _survishno_knots, _READOUT70),
    "readout70-tiny": Preset(TINY_SCALE, 5.0, _tiny_knots, _READOUT70, floors=_TINY_FLOORS),
}


def params_for(preset: str = "survishno2019", *, scale: float | None = None,
               duration_s: float | None = None) -> C1Params:
    """The parameters of a preset.

    Parameters
    ----------
    preset : str
        A key of :data:`PRESETS`. ``survishno2019``: the paper's 1080x1920 portrait video at scale 1, 40.5 s;
        ``tiny``: 128x224, 5 s (still start, a ramp, speeds that alias the blades), for quick tests;
        ``ltr60``, ``noisy``, ``pal25`` (scale 0.5 by default) and their ``-tiny`` forms: the variant
        contests of ``docs/variants.md``.
    scale : float, optional
        Image scale relative to 1080x1920 (the preset's default if None).
        Pixel sizes (orbit, drift, blur) scale with it; ``f_sh`` keeps the scan at ``shutter_ratio`` of a frame.
    duration_s : float, optional
        Override the duration; the speed profile is kept (its last speed is held beyond its knots).

    Returns
    -------
    C1Params
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown C1 preset {preset!r}; choose one of {', '.join(PRESETS)}")
    spec = PRESETS[preset]
    scale = spec.scale if scale is None else float(scale)
    if not scale > 0:
        raise ValueError("scale must be positive")
    knobs = {"f_fr_hz": C1Params.f_fr_hz, "shutter_ratio": C1Params.shutter_ratio, **spec.knobs}
    base = dataclasses.replace(C1Params(), f_sh_hz=knobs["f_fr_hz"] * FULL_WIDTH_PX / knobs["shutter_ratio"], **knobs)
    width, height = _even(FULL_WIDTH_PX * scale), _even(FULL_HEIGHT_PX * scale)
    s = width / FULL_WIDTH_PX
    scaled = {name: getattr(base, name) * s for name in SCALED_KNOBS}
    for name, floor in spec.floors.items():
        scaled[name] = max(scaled[name], floor) if name in scaled else floor
    radius_rel, cx_rel, cy_rel = spec.geometry
    params = dataclasses.replace(
        base, preset=preset, scale=scale, width_px=width, height_px=height,
        f_sh_hz=base.f_fr_hz * width / base.shutter_ratio,
        duration_s=float(spec.duration_s if duration_s is None else duration_s),
        rotor_radius_px=radius_rel * width, centre_x_px=cx_rel * width + 0.3, centre_y_px=cy_rel * height + 0.2,
        speed_knots=spec.knots(), **scaled)
    return params


def speed_knots(params: C1Params) -> tuple[tuple[float, float], ...]:
    """The knots of the piecewise-linear speed: ``speed_knots`` with the trigger transients added."""
    knots = tuple(tuple(k) for k in params.speed_knots)
    if params.trigger_accel_hz_per_s <= 0:
        return knots
    return trigger_knots(knots, params.trigger_accel_hz_per_s, params.trigger_dip_rel, params.trigger_period_s,
                         params.trigger_start_s, params.n_frames / params.f_fr_hz)


def angle_law(params: C1Params) -> AngleLaw:
    """The exact angle law ``theta_rev(t_s)`` (vectorised, signed; ``.speed_hz(t)`` is its derivative)."""
    return AngleLaw(knots=speed_knots(params), theta0_rev=params.theta0_rev,
                    ripple_rel=params.ripple_rel, ripple_phase_rev=params.ripple_phase_rev,
                    motor_rel=params.motor_ripple_rel, motor_ratio=params.motor_ratio,
                    motor_phase_rev=params.motor_phase_rev)


def centre_law(params: C1Params) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The rotation centre in image pixels (x right, y down) as a function of time: ``(x_px, y_px)``."""
    law = angle_law(params)
    p = params

    def centre_px(t_s):
        t = np.asarray(t_s, dtype=float)
        w0 = law.base_speed_hz(t)
        amp = p.orbit_px * np.minimum(1.0, (w0 / p.orbit_ref_hz) ** 2)
        phase = 2 * np.pi * (law(t) + p.orbit_phase_rev)
        x = p.centre_x_px + p.shift_x_px_per_hz * w0 + amp * np.cos(phase)
        y = p.centre_y_px + p.drift_y_px_per_s * t - p.orbit_aspect * amp * np.sin(phase)
        return x, y

    return centre_px


def camera_law(params: C1Params, seed: int) -> camera.CameraMotion:
    """The hand-held camera's motion of ``params`` and ``seed`` (about the frame's centre)."""
    return camera.camera_motion(params.shake_rms_px, params.shake_band_hz, params.roll_rms_deg, params.roll_band_hz,
                                (params.width_px / 2.0, params.height_px / 2.0), seed)


def lens_law(params: C1Params) -> Lens:
    """The lens' radial distortion of ``params`` (``.distort(x, y)``: where an undistorted point is seen)."""
    return frame_lens(params.lens_k1, params.lens_k2, params.lens_centre_rel, params.width_px, params.height_px)


def renderer(params: C1Params, seed: int) -> FanRenderer:
    """The frame renderer of ``params`` (``.frame(j)`` gives frame ``j`` as uint8 RGB)."""
    law = angle_law(params)
    return FanRenderer(params, law, law.speed_hz, centre_law(params), seed,
                       phone.frame_times_s(params.n_frames, params.f_fr_hz, params.frame_jitter_s, seed),
                       camera=camera_law(params, seed), lens=lens_law(params))


def tape_widths_rev(params: C1Params, seed: int) -> np.ndarray:
    """The zebra tape's mark widths (rev), with its odd mark and random errors drawn from ``seed``."""
    rng = np.random.default_rng([int(seed), 0xC1, 0x7A9E])
    return zebra.mark_widths_rev(params.zebra_marks, odd_mark=params.odd_mark, odd_ratio=params.odd_ratio,
                                 jitter_std=params.mark_jitter_std, rng=rng)


def soundtrack(params: C1Params, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The C1 soundtrack: the probe's TTL through the phone input, lagging the video.

    Returns
    -------
    audio : ndarray of float32, shape (n_audio_samples,)
        Sample ``k`` at audio time ``k / audio_rate_hz``; it carries the probe at video time
        ``k / rate - audio_lag_s``.
    edge_times_s : ndarray
        Exact stripe-edge times on the **video** clock.
    widths_rev : ndarray
        The tape's mark widths.
    """
    law = angle_law(params)
    widths = tape_widths_rev(params, seed)
    lag = params.audio_lag_s
    ttl, edges_audio = zebra.probe_ttl(lambda t: law(np.asarray(t) - lag), widths, params.n_audio_samples,
                                       params.audio_rate_hz, duty=params.tape_duty, phase_rev=params.tape_phase_rev)
    rng = np.random.default_rng([int(seed), 0xC1, 0xA0D1])
    audio = phone.phone_input(ttl, params.audio_rate_hz, rng=rng, highpass_hz=params.audio_highpass_hz,
                              gain=params.audio_gain, clip=params.audio_clip, snr_db=params.audio_snr_db,
                              polarity=params.audio_polarity)
    return audio, edges_audio - lag, widths


def _csv(path: Path, header: str, columns: list[np.ndarray], fmts: list[str]) -> None:
    rows = "\n".join(",".join(f % v for f, v in zip(fmts, row)) for row in zip(*columns))
    atomic.write_text(path, header + "\n" + rows + ("\n" if rows else ""))


def write_truth(params: C1Params, seed: int, truth_dir: Path, *, edge_times_s: np.ndarray,
                widths_rev: np.ndarray) -> None:
    """Write ``C1_frames.csv``, ``C1_angle.csv``, ``C1_centre.csv``, ``C1_camera.csv``, ``C1_edges.csv`` and
    ``C1_params.json``."""
    truth_dir = Path(truth_dir)
    law = angle_law(params)
    j = np.arange(params.n_frames)
    t = phone.frame_times_s(params.n_frames, params.f_fr_hz, params.frame_jitter_s, seed)
    omega = mean_speed_over_frames_hz(law, t, params.f_fr_hz)
    _csv(truth_dir / "C1_frames.csv", "j,t,theta_rev,omega_hz,ias_hz", [j, t, law(t), omega, np.abs(omega)],
         ["%d", "%.9f", "%.12f", "%.9f", "%.9f"])
    t_ms = np.arange(int(np.floor(params.n_frames / params.f_fr_hz * 1000.0)) + 1) / 1000.0
    _csv(truth_dir / "C1_angle.csv", "t,theta_rev", [t_ms, law(t_ms)], ["%.3f", "%.12f"])
    motion = camera_law(params, seed)
    cx, cy = motion.to_image(*centre_law(params)(t), t)
    lens = lens_law(params)
    if lens.distorts:  # where the centre is seen, through the lens
        cx, cy = lens.distort(cx, cy)
    _csv(truth_dir / "C1_centre.csv", "j,t,x_px,y_px", [j, t, cx, cy], ["%d", "%.9f", "%.6f", "%.6f"])
    _csv(truth_dir / "C1_camera.csv", "j,t,shift_x_px,shift_y_px,roll_deg,roll_rate_hz",
         [j, t, motion.shift_x_px(t), motion.shift_y_px(t), np.degrees(motion.roll_rad(t)),
          motion.roll_rad.rate(t) / (2 * np.pi)], ["%d", "%.9f", "%.6f", "%.6f", "%.9f", "%.9f"])
    edges, white = zebra.edge_angles_rev(widths_rev, duty=params.tape_duty, phase_rev=params.tape_phase_rev)
    level = zebra.ttl_level_at(law(edge_times_s + 1e-9), edges, white)
    _csv(truth_dir / "C1_edges.csv", "t,level_after", [edge_times_s, level], ["%.12f", "%d"])
    ccw, cw = blade_edges_rev(params, 0.8 * params.rotor_radius_px)
    info = dataclasses.asdict(params)
    info.update({
        "seed": int(seed), "n_frames": params.n_frames, "n_audio_samples": params.n_audio_samples,
        "zebra_mark_widths_rev": [float(w) for w in widths_rev],
        "zebra_edge_count": int(edge_times_s.size),
        "zebra_rising_edge_count": int(np.count_nonzero(level == 1)),
        "blade_edges_rev_at_0.8R": {"ccw": [float(a) for a in ccw], "cw": [float(a) for a in cw]},
        "angle_law": "theta = theta0 + ripple_rel/(2 pi) sin(2 pi (theta0 + ripple_phase_rev)) "
                     "+ motor_ripple_rel/(2 pi motor_ratio) sin(2 pi (motor_ratio theta0 + motor_phase_rev)), "
                     "theta0 = integral of the piecewise-linear speed_knots with the trigger transients added",
        "speed_knots_with_triggers": [list(k) for k in speed_knots(params)],
        "centre_track": "truth/C1_centre.csv (centre at the frame time t_j, image px, y down, the camera's "
                        "motion and the lens distortion included: where it is seen)",
        "camera_track": "truth/C1_camera.csv (the camera's shift, px, and roll, degrees counter-clockwise as "
                        "displayed, about the frame's centre, at t_j; the roll adds roll_rate_hz to every "
                        "apparent angular speed; ias_hz is the fan's own)",
        "column_time": "t_ij = t_j + i / f_sh_hz, i counted in scan_direction, t_j the frame time of "
                       "C1_frames.csv (j / f_fr_hz unless frame_jitter_s > 0); t_ij is the middle of the column's "
                       "exposure",
    })
    atomic.write_json(truth_dir / "C1_params.json", info)


def frames(params: C1Params, seed: int, progress: Callable | None = None):
    """Iterate over the video's frames (uint8 RGB), rendered one at a time."""
    render = renderer(params, seed)
    indices = range(params.n_frames)
    if progress is not None:
        indices = progress(indices, total=params.n_frames, desc="C1 frames")
    for j in indices:
        yield render.frame(j)


def generate(params: C1Params, *, seed: int, video_path: Path, truth_dir: Path,
             progress: Callable | None = None) -> dict:
    """Render the C1 video with its soundtrack to ``video_path`` and write the truth files into ``truth_dir``.

    Frames are rendered and encoded one at a time (memory stays low at scale 1); frame ``j``'s noise
    is drawn from ``(seed, j)`` and the soundtrack's from ``seed``, so the same seed gives the same
    video.

    Returns
    -------
    dict
        The ``[c1]`` table of ``contest.toml``: ``f_fr_hz``, ``audio_lag_s``, ``zebra_marks``.
    """
    from harness import io

    audio, edge_times, widths = soundtrack(params, seed)
    times = phone.frame_times_s(params.n_frames, params.f_fr_hz, params.frame_jitter_s, seed)
    io.write_video(video_path, frames(params, seed, progress), params.f_fr_hz, audio=audio,
                   audio_rate_hz=params.audio_rate_hz, crf=params.video_crf, preset=params.video_preset,
                   rotation_deg=params.stored_rotation_deg, times_s=times if params.frame_jitter_s > 0 else None,
                   bitrate_bps=io.bitrate_at_size(params.video_bitrate_bps, params.width_px, params.height_px))
    write_truth(params, seed, truth_dir, edge_times_s=edge_times, widths_rev=widths)
    return {"f_fr_hz": float(params.f_fr_hz), "audio_lag_s": float(params.audio_lag_s),
            "zebra_marks": int(params.zebra_marks)}
