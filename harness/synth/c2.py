"""C2 "shake the snake": a cantilever beam on a shaker, filmed with a rolling shutter (paper, Sec. 4).

The scene (knobs, defaults and sources in ``docs/synthetic-c2.md``):

- a dark beam lying along the scan direction (horizontal in the portrait
  image, so that it spans many scanned columns, Sec. 5), clamped at one end on
  a shaker block, and its fainter, softer shadow on the bright background,
  offset in y (Fig. 9);
- two second bending modes (beta L = 4.694) in orthogonal planes, ``direct``
  (58.6 Hz) and ``shadow`` (55.0 Hz), each a lightly damped oscillator driven
  by the function generator's sine ``cos(2 pi phase(t))``
  (:mod:`harness.synth.beam`); the direct view shows mostly the first, the
  shadow mostly the second, each with a small share of the other (the modes
  are slightly coupled, Sec. 4.1); the shaker's base motion moves the whole
  beam by a fraction of a pixel;
- the shaker frequency starts at exactly ``2 f_fr`` (the beam looks still but
  snake-shaped), then is changed by hand in quick steps and slow sweeps across
  both resonances (Fig. 10 top);
- every image column ``x`` of frame ``j`` is exposed at its own time ``t_ij =
  j / f_fr + i / f_sh`` (``docs/conventions.md``), over an exposure window
  centred on ``t_ij``; the beam at that column is the area-integrated
  (anti-aliased) bar of its thickness, blurred by the lens, at the row
  ``row + w(x, t)``; colours are mixed in linear light and gamma-encoded; the
  sensor adds noise; H.264 does the rest;
- the soundtrack is the generator's sine through the phone's analog input
  (:func:`harness.synth.phone.phone_input`), lagging the video by 127 ms.
- conditions, each off by default: the generator's linear sweep at a given
  rate (:func:`sweep_knots`), the amplifier's gain, the shadow mode a given gap
  below the direct one, and the beam turned to the scan direction
  (:mod:`harness.synth.tilt`).

Rows grow downward: a positive deflection moves the beam down the image.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import special  # with the module: ndtr is called in the renderer's inner loop

from harness import atomic
from harness.conventions import SURVISHNO_AUDIO_LAG_S, SURVISHNO_READOUT_FRACTION, check_stored_rotation, column_times_s
from harness.synth import beam, tilt
from harness.synth.lighting import flicker_gain
from harness.synth.phone import frame_times_s, phone_input

#: The paper's image: 1080 x 1920 portrait, the 1080 columns scanned (f_sh = 30 * 1080 = 32 400 Hz at least, Sec. 4.2).
FULL_WIDTH_PX, FULL_HEIGHT_PX = 1080, 1920

#: Shaker profile of the 50 s SURVISHNO-like run, (t_s, f_hz) knots of a piecewise-linear frequency (Fig. 10 top):
#: 60 Hz still start, quick hand steps (0.25 s) and two slow sweeps crossing 58.6 Hz near 13 s and 55.0 Hz near 42 s.
PROFILE_TEMPLATE = ((0.0, 60.0), (4.0, 60.0), (4.25, 59.5), (20.75, 57.8), (21.0, 57.2), (24.0, 57.2),
                    (24.25, 56.6), (27.0, 56.6), (27.25, 56.2), (49.6, 54.4), (50.0, 54.4))
TEMPLATE_DURATION_S, TEMPLATE_STILL_S = 50.0, 4.0

VIEWS = ("direct", "shadow")


@dataclass(frozen=True)
class C2Params:
    """Every knob of the C2 video, units in the names (``docs/synthetic-c2.md``).

    Image coordinates: ``x`` column (0 at the left), ``y`` row (0 at the top,
    growing downward), pixel centres at integers. Amplitudes are in pixels at
    the beam's tip (its point of maximum deflection).
    """

    preset: str
    scale: float
    # camera
    f_fr_hz: float
    width_px: int
    height_px: int
    f_sh_hz: float
    scan_direction: str
    duration_s: float
    exposure_s: float
    exposure_subsamples: int
    gamma: float
    noise_std_dn: float
    video_crf: int
    video_preset: str
    # shaker
    shaker_knots: tuple[tuple[float, float], ...]
    base_amp_px: float
    # modes (direct = the mode the direct view favours, shadow = the one the shadow favours)
    mode_direct_hz: float
    zeta_direct: float
    mode_shadow_hz: float
    zeta_shadow: float
    amp_direct_px: float
    amp_shadow_px: float
    coupling_direct: float
    coupling_shadow: float
    ode_rate_hz: float
    # geometry
    clamp_x_px: float
    tip_x_px: float
    row_direct_px: float
    thickness_direct_px: float
    blur_direct_px: float
    shadow_dx_px: float
    shadow_dy_px: float
    thickness_shadow_px: float
    blur_shadow_px: float
    shadow_contrast: float
    shaker_width_px: float
    shaker_height_px: float
    # colours (linear light, 0..1)
    background_rgb: tuple[float, float, float]
    beam_rgb: tuple[float, float, float]
    shaker_rgb: tuple[float, float, float]
    vignetting: float
    light_gradient: float
    # soundtrack
    audio_rate_hz: int
    audio_lag_s: float
    audio_bitrate: int
    generator_amp: float
    audio_highpass_hz: float
    audio_gain: float
    audio_clip: float
    audio_snr_db: float
    audio_polarity: int
    # file
    stored_rotation_deg: int = 0
    frame_jitter_s: float = 0.0
    video_bitrate_bps: int = 0  # constant bit-rate cap at 1080x1920 (harness.io.bitrate_at_size); 0: video_crf
    # mains flicker (harness.synth.lighting): the light pulses at flicker_hz by flicker_depth of its mean
    flicker_hz: float = 100.0
    flicker_depth: float = 0.0
    flicker_phase_rev: float = 0.0
    # conditions (docs/synthetic-c2.md, "Conditions"), each off at its default
    #: > 0: the generator sweeps across both modes at this rate (Hz/s), replacing shaker_knots (sweep_knots)
    sweep_rate_hz_per_s: float = 0.0
    #: the power amplifier's gain: scales the base motion and both modes' response (the beam is linear)
    excitation_gain: float = 1.0
    #: > 0: the shadow mode at mode_direct_hz - mode_gap_hz, replacing mode_shadow_hz
    mode_gap_hz: float = 0.0
    #: the beam and its shadow turned about their clamps by this angle to the scan direction (deg, CCW as displayed)
    beam_angle_deg: float = 0.0

    def __post_init__(self):
        check_stored_rotation(self.stored_rotation_deg, self.scan_direction)
        if not (self.sweep_rate_hz_per_s >= 0 and self.excitation_gain >= 0 and self.mode_gap_hz >= 0):
            raise ValueError("sweep_rate_hz_per_s, excitation_gain and mode_gap_hz must be >= 0")
        if not abs(self.beam_angle_deg) <= tilt.MAX_ANGLE_DEG:
            raise ValueError(f"beam_angle_deg must be within +-{tilt.MAX_ANGLE_DEG:g} deg, not {self.beam_angle_deg}")
        if self.mode_gap_hz > 0 and not self.mode_direct_hz - self.mode_gap_hz > 0:
            raise ValueError(f"mode_gap_hz {self.mode_gap_hz} leaves no shadow mode below {self.mode_direct_hz} Hz")

    @property
    def n_frames(self) -> int:
        return int(round(self.duration_s * self.f_fr_hz))

    def mode(self, view: str) -> tuple[float, float]:
        """``(f_hz, zeta)`` of the mode a view favours (the shadow's at ``mode_direct_hz - mode_gap_hz`` if a gap is
        set)."""
        f_shadow = self.mode_direct_hz - self.mode_gap_hz if self.mode_gap_hz > 0 else self.mode_shadow_hz
        return {"direct": (self.mode_direct_hz, self.zeta_direct), "shadow": (f_shadow, self.zeta_shadow)}[view]


def _even(v: float) -> int:
    return max(2, 2 * int(round(v / 2.0)))


def profile_knots(duration_s: float, still_s: float, template: tuple[tuple[float, float], ...] = PROFILE_TEMPLATE,
                  template_still_s: float = TEMPLATE_STILL_S) -> tuple[tuple[float, float], ...]:
    """A shaker profile ``template`` (default: the SURVISHNO-like one) fitted to ``duration_s``, its still start
    (``template_still_s`` long in the template, ending at its last time) lasting ``still_s``."""
    if not 0 < still_s < duration_s:
        raise ValueError("the still start must be shorter than the video")
    template_duration_s = template[-1][0]
    out = []
    for t, f in template:
        if t <= template_still_s:
            t2 = t * still_s / template_still_s
        else:
            t2 = still_s + (t - template_still_s) * (duration_s - still_s) / (template_duration_s - template_still_s)
        out.append((round(t2, 9), f))
    return tuple(out)


def _survishno_geometry(s: float, w: int, h: int) -> dict[str, float]:
    """The SURVISHNO-like scene at scale ``s`` (frame ``w`` x ``h``): shaker on the right, shadow below."""
    return dict(clamp_x_px=0.86 * w, tip_x_px=0.12 * w, row_direct_px=0.40 * h,
                thickness_direct_px=max(14.0 * s, 3.0), blur_direct_px=max(0.8 * s, 0.5),
                shadow_dx_px=-0.02 * w, shadow_dy_px=0.15 * h, thickness_shadow_px=max(18.0 * s, 4.0),
                blur_shadow_px=max(5.0 * s, 1.0), shadow_contrast=0.45,
                shaker_width_px=0.10 * w, shaker_height_px=0.07 * h)


def _pal25_geometry(s: float, w: int, h: int) -> dict[str, float]:
    """Another set-up: shaker on the left, a longer and thicker beam lower in the image, its shadow above."""
    return dict(clamp_x_px=0.13 * w, tip_x_px=0.89 * w, row_direct_px=0.56 * h,
                thickness_direct_px=max(20.0 * s, 3.5), blur_direct_px=max(1.2 * s, 0.6),
                shadow_dx_px=0.03 * w, shadow_dy_px=-0.14 * h, thickness_shadow_px=max(26.0 * s, 5.0),
                blur_shadow_px=max(6.0 * s, 1.2), shadow_contrast=0.40,
                shaker_width_px=0.11 * w, shaker_height_px=0.08 * h)


@dataclass(frozen=True)
class Preset:
    """How :func:`params_for` builds a preset (``docs/synthetic-c2.md``, ``docs/variants.md``).

    Attributes
    ----------
    scale, duration_s, still_s : float
        Default image scale, duration, and length of the still start at ``2 f_fr`` (at most a quarter of
        the video).
    amp_px : (float, float)
        Settled resonant tip amplitudes (direct, shadow) at scale 1, scaled.
    amp_floor_px : (float, float)
        Their floors on small frames.
    template, template_still_s
        The shaker profile (``(t_s, f_hz)`` knots from 0, a still start of ``template_still_s`` at
        ``2 f_fr``), stretched by :func:`profile_knots`.
    geometry : callable
        ``geometry(s, w, h)`` -> beam, shadow and shaker-block knobs in pixels.
    knobs : dict
        Any other :class:`C2Params` field (camera, modes, noise...); ``shutter_ratio`` sets
        ``f_sh = f_fr N_C / shutter_ratio`` (default 0.923).
    """

    scale: float
    duration_s: float
    still_s: float
    amp_px: tuple[float, float] = (30.0, 38.0)
    amp_floor_px: tuple[float, float] = (0.0, 0.0)
    template: tuple[tuple[float, float], ...] = PROFILE_TEMPLATE
    template_still_s: float = TEMPLATE_STILL_S
    geometry: Callable[[float, int, int], dict[str, float]] = _survishno_geometry
    knobs: dict[str, Any] = dataclasses.field(default_factory=dict)


# The variant contests (docs/variants.md). ltr60: a 60 fps phone scanning left to right, modes above 2 f_fr
# (the shaker sweeps up from 120 Hz: S = +1); noisy: stronger noise, weaker and more coupled modes, a fainter
# shadow; pal25: 25 fps, left to right, modes 47.3 / 44.1 Hz (the shaker starts at 50 Hz), another beam.
_LTR60_TEMPLATE = ((0.0, 120.0), (3.0, 120.0), (3.25, 121.0), (15.5, 124.6), (15.75, 125.2), (18.0, 125.2),
                   (18.25, 125.8), (29.6, 127.8), (30.0, 127.8))
_LTR60 = {"f_fr_hz": 60.0, "shutter_ratio": 0.88, "scan_direction": "ltr", "exposure_s": 1.0 / 4000.0,
          "mode_direct_hz": 123.4, "zeta_direct": 0.004, "mode_shadow_hz": 126.9, "zeta_shadow": 0.0045,
          "coupling_direct": 0.06, "coupling_shadow": 0.09, "audio_lag_s": 0.094}
_NOISY_TEMPLATE = ((0.0, 60.0), (3.0, 60.0), (3.25, 59.0), (16.0, 56.4), (16.25, 55.6), (19.0, 55.6),
                   (19.25, 55.0), (35.6, 52.6), (36.0, 52.6))
_NOISY = {"noise_std_dn": 4.5, "mode_direct_hz": 57.4, "zeta_direct": 0.008, "mode_shadow_hz": 53.6,
          "zeta_shadow": 0.009, "coupling_direct": 0.15, "coupling_shadow": 0.18, "gamma": 2.4,
          "shadow_contrast": 0.30, "vignetting": 0.35, "light_gradient": 0.15}
_PAL25_TEMPLATE = ((0.0, 50.0), (3.0, 50.0), (3.25, 49.2), (19.0, 46.4), (19.25, 45.9), (22.0, 45.9),
                   (22.25, 45.3), (39.6, 43.2), (40.0, 43.2))
_PAL25 = {"f_fr_hz": 25.0, "shutter_ratio": 0.95, "scan_direction": "ltr", "exposure_s": 1.0 / 1500.0,
          "noise_std_dn": 1.6, "mode_direct_hz": 47.3, "zeta_direct": 0.006, "mode_shadow_hz": 44.1,
          "zeta_shadow": 0.007, "base_amp_px": 0.2, "audio_lag_s": 0.085,
          "background_rgb": (0.74, 0.76, 0.80), "beam_rgb": (0.06, 0.05, 0.05)}
_TINY_AMP_FLOOR_PX = (8.0, 9.0)
#: readout70: the SURVISHNO beam filmed by a phone reading out in 70 % of the frame period (shared with C1).
_READOUT70 = {"shutter_ratio": 0.70}

#: Every C2 preset (the names of harness.synth.contest.PRESETS).
PRESETS: dict[str, Preset] = {
    "survishno2019": Preset(1.0, TEMPLATE_DURATION_S, TEMPLATE_STILL_S),
    "tiny": Preset(0.12, 14.0, 2.0, amp_floor_px=_TINY_AMP_FLOOR_PX),
    "ltr60": Preset(0.5, 30.0, 3.0, (24.0, 30.0), template=_LTR60_TEMPLATE, template_still_s=3.0, knobs=_LTR60),
    "ltr60-tiny": Preset(0.12, 12.0, 2.0, (24.0, 30.0), _TINY_AMP_FLOOR_PX, _LTR60_TEMPLATE, 3.0, knobs=_LTR60),
    "noisy": Preset(0.5, 36.0, 3.0, (16.0, 20.0), template=_NOISY_TEMPLATE, template_still_s=3.0, knobs=_NOISY),
    "noisy-tiny": Preset(0.12, 14.0, 2.0, (16.0, 20.0), (6.0, 7.0), _NOISY_TEMPLATE, 3.0, knobs=_NOISY),
    "pal25": Preset(0.5, 40.0, 3.0, (34.0, 42.0), template=_PAL25_TEMPLATE, template_still_s=3.0,
                    geometry=_pal25_geometry, knobs=_PAL25),
    "pal25-tiny": Preset(0.12, 14.0, 2.0, (34.0, 42.0), _TINY_AMP_FLOOR_PX, _PAL25_TEMPLATE, 3.0, _pal25_geometry,
                         _PAL25),
    "readout70": Preset(0.5, 30.0, 3.0, knobs=_READOUT70),
    "readout70-tiny": Preset(0.12, 14.0, 2.0, amp_floor_px=_TINY_AMP_FLOOR_PX, knobs=_READOUT70),
}


def params_for(preset: str, *, scale: float | None = None, duration_s: float | None = None) -> C2Params:
    """The parameters of a preset.

    Parameters
    ----------
    preset : str
        A key of :data:`PRESETS`. ``survishno2019``: the paper's 1080x1920 portrait video (scale 1), 50 s,
        ``f_sh = f_fr N_C / 0.923``. ``tiny``: 130x230 (scale 0.12), 14 s with a
        2 s still start and both resonances, for quick solver tests. ``ltr60``, ``noisy``, ``pal25``
        (scale 0.5 by default) and their ``-tiny`` forms: the variant contests of ``docs/variants.md``.
    scale : float, optional
        Image scale relative to 1080x1920; lengths in pixels scale with it,
        ``f_sh`` too (the scan still lasts the same fraction of a frame period).
    duration_s : float, optional
        Override the duration; the shaker profile is stretched to fit (still start kept).
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    spec = PRESETS[preset]
    s = spec.scale if scale is None else float(scale)
    dur = spec.duration_s if duration_s is None else float(duration_s)
    # a few pixels of swing even on a small image (floors), so that a solver test sees the snake
    amp_d, amp_s = (max(a * s, floor) for a, floor in zip(spec.amp_px, spec.amp_floor_px))
    if s <= 0:
        raise ValueError("scale must be positive")
    still = min(spec.still_s, 0.25 * dur)
    w, h = _even(FULL_WIDTH_PX * s), _even(FULL_HEIGHT_PX * s)
    knobs = dict(spec.knobs)
    f_fr = knobs.pop("f_fr_hz", 30.0)
    shutter_ratio = knobs.pop("shutter_ratio", SURVISHNO_READOUT_FRACTION)
    base = C2Params(
        preset=preset, scale=s, f_fr_hz=f_fr, width_px=w, height_px=h,
        f_sh_hz=f_fr * w / shutter_ratio, scan_direction="rtl", duration_s=dur,
        exposure_s=1.0 / 2000.0, exposure_subsamples=4, gamma=2.2, noise_std_dn=1.2, video_crf=18,
        video_preset="faster",
        shaker_knots=profile_knots(dur, still, spec.template, spec.template_still_s), base_amp_px=0.3 * s,
        mode_direct_hz=58.6, zeta_direct=0.005, mode_shadow_hz=55.0, zeta_shadow=0.006,
        amp_direct_px=amp_d, amp_shadow_px=amp_s, coupling_direct=0.08, coupling_shadow=0.10,
        ode_rate_hz=24000.0,
        **spec.geometry(s, w, h),
        background_rgb=(0.80, 0.78, 0.74), beam_rgb=(0.05, 0.05, 0.06), shaker_rgb=(0.10, 0.11, 0.14),
        vignetting=0.25, light_gradient=0.08,
        audio_rate_hz=48000, audio_lag_s=SURVISHNO_AUDIO_LAG_S, audio_bitrate=128000, generator_amp=1.0,
        audio_highpass_hz=20.0, audio_gain=0.6, audio_clip=0.9, audio_snr_db=40.0, audio_polarity=1,
    )
    if "base_amp_px" in knobs:
        knobs["base_amp_px"] = knobs["base_amp_px"] * s
    return dataclasses.replace(base, **knobs)



# ---------------------------------------------------------------------------
# Shaker: exact phase of a piecewise-linear frequency
# ---------------------------------------------------------------------------

#: A swept profile (``sweep_rate_hz_per_s``) starts and ends this far beyond the outer modes (Hz): the beam is
#: settled off resonance before the first and after the last (two half-power bandwidths at 58.6 Hz, zeta 0.005).
SWEEP_MARGIN_HZ = 1.0
#: The hand step from the still start to the sweep's first frequency (s), as the presets' steps.
HAND_STEP_S = 0.25


def sweep_knots(params: C2Params) -> tuple[tuple[float, float], ...]:
    """The generator's ``(t_s, f_hz)`` knots: ``shaker_knots``, or a linear sweep if ``sweep_rate_hz_per_s > 0``.

    The sweep keeps the preset's still start (its first knots at one frequency, ``2 f_fr`` on the presets), then
    steps by hand in ``HAND_STEP_S`` to ``SWEEP_MARGIN_HZ`` beyond the mode nearer that frequency, and sweeps at
    the rate, away from it, to as far beyond the other mode, where it stays: a function generator's single
    linear sweep. A rate too slow to reach the end within the video leaves the far mode uncrossed.
    """
    knots = params.shaker_knots
    rate = params.sweep_rate_hz_per_s
    if rate <= 0:
        return knots
    f_still = knots[0][1]
    still_s = knots[1][0] if len(knots) > 1 and knots[1][1] == f_still else knots[0][0]
    lo, hi = sorted(params.mode(v)[0] for v in VIEWS)
    up = 0.5 * (lo + hi) > f_still
    f_a, f_b = (lo - SWEEP_MARGIN_HZ, hi + SWEEP_MARGIN_HZ) if up else (hi + SWEEP_MARGIN_HZ, lo - SWEEP_MARGIN_HZ)
    t_a = still_s + HAND_STEP_S
    t_b = t_a + abs(f_b - f_a) / rate
    out = [(knots[0][0], f_still), (still_s, f_still), (t_a, f_a), (t_b, f_b)]
    if t_b < params.duration_s:
        out.append((params.duration_s, f_b))
    return tuple((round(t, 9), round(f, 9)) for t, f in out)


def _knot_arrays(params: C2Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    knots = np.asarray(sweep_knots(params), dtype=float)
    t, f = knots[:, 0], knots[:, 1]
    if len(t) < 1 or np.any(np.diff(t) < 0):
        raise ValueError("shaker knots must be in non-decreasing time")
    cycles = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
    return t, f, cycles


def shaker_frequency_hz(params: C2Params, t_s) -> np.ndarray:
    """Instantaneous shaker frequency at video times ``t_s``: piecewise linear between knots, constant outside.

    Knots with equal times make a jump; at the jump the value after it is returned.
    """
    t, f, _ = _knot_arrays(params)
    ts, k, slope, inside = _segments(t, f, t_s)
    return np.where(inside, f[k] + slope * (ts - t[k]), np.where(ts < t[0], f[0], f[-1]))


def _segments(t: np.ndarray, f: np.ndarray, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For each time: the time array, the index of its knot segment, the segment's slope (Hz/s), inside the knots."""
    ts = np.asarray(t_s, dtype=float)
    k = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, len(t) - 1)
    k1 = np.minimum(k + 1, len(t) - 1)
    dt = t[k1] - t[k]
    slope = np.divide(f[k1] - f[k], dt, out=np.zeros_like(dt), where=dt > 0)
    return ts, k, slope, (ts >= t[0]) & (ts < t[-1])


def shaker_phase(params: C2Params) -> Callable[[np.ndarray], np.ndarray]:
    """The generator's phase law ``phase_cycles(t_s)`` (cycles, 0 at ``t = 0``), exact; its derivative is
    :func:`shaker_frequency_hz`. Before the first knot and after the last the frequency is held, so the
    law is defined at every time (the generator ran before and after the recording)."""
    t, f, cycles = _knot_arrays(params)
    c0 = cycles - cycles[0] - f[0] * t[0]  # phase at knot k, with phase(0) = 0 when t[0] = 0

    def phase_cycles(t_s):
        ts, k, slope, inside = _segments(t, f, t_s)
        tau_in = np.where(inside, ts - t[k], 0.0)
        ph = c0[k] + f[k] * tau_in + 0.5 * slope * tau_in * tau_in
        before = c0[0] + f[0] * (ts - t[0])
        after = c0[-1] + f[-1] * (ts - t[-1])
        return np.where(inside, ph, np.where(ts < t[0], before, after))

    return phase_cycles


def frame_frequencies_hz(params: C2Params, t_s) -> np.ndarray:
    """Reference shaker frequency of frames at ``t_s``: cycles over the frame period centred on ``t_s``, divided
    by the period (``docs/conventions.md``)."""
    phase = shaker_phase(params)
    half = 0.5 / params.f_fr_hz
    ts = np.asarray(t_s, dtype=float)
    return (phase(ts + half) - phase(ts - half)) * params.f_fr_hz


# ---------------------------------------------------------------------------
# The truth model: deflection of each view at any column and time
# ---------------------------------------------------------------------------

class C2Model:
    """The exact motion of the scene: modal responses, deflection of each view per column, envelopes.

    Parameters
    ----------
    params : C2Params
        The scene.
    t_start_s, t_stop_s : float, optional
        Span of the modal integration; by default the whole video with a margin.
    frame_times_s : ndarray, optional
        The frame times ``t_j`` (:func:`harness.synth.phone.frame_times_s`); default ``j / f_fr``.
    """

    def __init__(self, params: C2Params, t_start_s: float | None = None, t_stop_s: float | None = None,
                 frame_times_s: np.ndarray | None = None):
        self.params = p = params
        self.t_frames = (np.arange(p.n_frames) / p.f_fr_hz if frame_times_s is None
                         else np.asarray(frame_times_s, dtype=float))
        self.phase = shaker_phase(params)
        margin = 0.05 + p.exposure_s
        t0 = -margin if t_start_s is None else t_start_s
        t1 = p.n_frames / p.f_fr_hz + margin if t_stop_s is None else t_stop_s
        f_start = float(shaker_frequency_hz(params, t0))
        self.modes = {v: beam.ModalResponse(*p.mode(v), self.phase, t0, t1, p.ode_rate_hz, f_start) for v in VIEWS}
        g = p.excitation_gain  # the beam is linear: the amplifier's gain scales every motion
        self._mix = {"direct": (g * p.amp_direct_px, {"direct": 1.0, "shadow": p.coupling_direct}),
                     "shadow": (g * p.amp_shadow_px, {"shadow": 1.0, "direct": p.coupling_shadow})}
        self.geometry = {v: self._view_geometry(v) for v in VIEWS}

    def _view_geometry(self, view: str) -> dict[str, float]:
        p = self.params
        dx, dy = (0.0, 0.0) if view == "direct" else (p.shadow_dx_px, p.shadow_dy_px)
        return {"row_px": p.row_direct_px + dy, "clamp_x_px": p.clamp_x_px + dx, "tip_x_px": p.tip_x_px + dx,
                "thickness_px": p.thickness_direct_px if view == "direct" else p.thickness_shadow_px,
                "blur_px": p.blur_direct_px if view == "direct" else p.blur_shadow_px, "angle_deg": p.beam_angle_deg}

    def tilt_args(self, view: str) -> dict[str, Any]:
        """The keywords of :func:`harness.synth.tilt.crossing` for a view (its clamp, length, side, angle)."""
        g = self.geometry[view]
        return {"clamp_x_px": g["clamp_x_px"], "row_px": g["row_px"],
                "length_px": abs(g["clamp_x_px"] - g["tip_x_px"]),
                "sgn": 1.0 if g["tip_x_px"] > g["clamp_x_px"] else -1.0, "angle_deg": g["angle_deg"],
                "shape": beam.mode_shape, "slope": beam.mode_slope}

    def crossing(self, view: str, x_px, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A turned view (``beam_angle_deg``) at column(s) ``x_px``, time(s) ``t_s``: its centre row, ``xi`` and
        vertical thickness factor (:func:`harness.synth.tilt.crossing`)."""
        d, _ = self.tip_deflection_px(view, t_s)
        return tilt.crossing(x_px, d, self.base_px(t_s), **self.tilt_args(view))

    def rest_tip_px(self, view: str) -> tuple[float, float]:
        """``(x, y)`` of a view's tip at rest (its ``tip_x_px`` and ``row_px`` when the beam is not turned)."""
        a = self.tilt_args(view)
        if a["angle_deg"] == 0:
            return self.geometry[view]["tip_x_px"], self.geometry[view]["row_px"]
        return tilt.rest_tip_px(a["clamp_x_px"], a["row_px"], a["length_px"], a["sgn"], a["angle_deg"])

    def column_span_px(self, view: str) -> tuple[float, float]:
        """The image columns a view spans at rest, ``(low, high)``."""
        return tuple(sorted((self.rest_tip_px(view)[0], self.geometry[view]["clamp_x_px"])))

    def xi(self, view: str, x_px) -> np.ndarray:
        """Position along the beam (0 clamp, 1 tip) seen at image column ``x_px`` in a view (at rest if turned)."""
        g = self.geometry[view]
        xi = (g["clamp_x_px"] - np.asarray(x_px, dtype=float)) / (g["clamp_x_px"] - g["tip_x_px"])
        return xi if g["angle_deg"] == 0 else xi / np.cos(np.deg2rad(g["angle_deg"]))

    def tip_deflection_px(self, view: str, t_s) -> tuple[np.ndarray, np.ndarray]:
        """Modal deflection of a view at the tip, ``(d, d')`` in px and px/s (no base motion)."""
        responses = {mode: self.modes[mode](t_s) for mode in self._mix[view][1]}
        return (self.mix_px(view, {m: r[0] for m, r in responses.items()}),
                self.mix_px(view, {m: r[1] for m, r in responses.items()}))

    def mix_px(self, view: str, responses: dict[str, np.ndarray]) -> np.ndarray:
        """A view's tip deflection from the modes' normalised responses ``{mode: q_hat}`` (arrays of one shape;
        ``q_hat'`` gives the deflection's rate): the amplifier's gain times each mode's share in the view."""
        gain, shares = self._mix[view]
        d = 0.0
        for mode, share in shares.items():
            d = d + gain * share * responses[mode]
        return d

    def base_px(self, t_s) -> np.ndarray:
        """Rigid displacement of the shaker's table (px, rows): opposite to its acceleration, in phase with the force."""
        p = self.params
        return -(p.excitation_gain * p.base_amp_px) * np.cos(2.0 * np.pi * self.phase(t_s))

    def deflection_px(self, view: str, x_px, t_s) -> np.ndarray:
        """Row offset of a view's centre line at image column(s) ``x_px`` and time(s) ``t_s`` (broadcast), from
        its row at rest there."""
        if self.geometry[view]["angle_deg"] != 0:
            return self.centre_row_px(view, x_px, t_s) - self.rest_row_px(view, x_px)
        d, _ = self.tip_deflection_px(view, t_s)
        return d * beam.mode_shape(self.xi(view, x_px)) + self.base_px(t_s)

    def rest_row_px(self, view: str, x_px) -> np.ndarray:
        """Row of a view's centre line at rest at column(s) ``x_px`` (a straight line through the clamp)."""
        g = self.geometry[view]
        x = np.asarray(x_px, dtype=float)
        return g["row_px"] - (x - g["clamp_x_px"]) * np.tan(np.deg2rad(g["angle_deg"]))

    def centre_row_px(self, view: str, x_px, t_s) -> np.ndarray:
        """Row of a view's centre line at column(s) ``x_px``, time(s) ``t_s``: ``row + w(x, t)`` (the crossing of
        the turned beam with the column if ``beam_angle_deg`` is set)."""
        if self.geometry[view]["angle_deg"] != 0:
            return self.crossing(view, x_px, t_s)[0]
        return self.geometry[view]["row_px"] + self.deflection_px(view, x_px, t_s)

    def envelope_px(self, view: str, t_s) -> np.ndarray:
        """Amplitude of a view at the tip: ``sqrt(d^2 + (d' / (2 pi f))^2)``, ``f`` the shaker's frequency
        (the exact amplitude of the settled response; the beating envelope in transients)."""
        d, dd = self.tip_deflection_px(view, t_s)
        omega = 2.0 * np.pi * shaker_frequency_hz(self.params, t_s)
        return np.hypot(d, dd / omega)

    def column_times_s(self, j: int) -> np.ndarray:
        """Exposure time (centre) of each image column of frame ``j``."""
        p = self.params
        return self.t_frames[j] + column_times_s(0, p.width_px, p.f_fr_hz, p.f_sh_hz, p.scan_direction)

    def max_abs_px(self, view: str) -> tuple[float, float]:
        """Upper bounds of ``|d|`` (px) and ``|d'|`` (px/s) of a view over the integrated span."""
        gain, shares = self._mix[view]
        amp = sum(gain * abs(s) * self.modes[m].max_abs()[0] for m, s in shares.items())
        vel = sum(gain * abs(s) * self.modes[m].max_abs()[1] for m, s in shares.items())
        return float(amp), float(vel)


# ---------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------

def _smooth_ramp(u: np.ndarray, sigma: float) -> np.ndarray:
    """Antiderivative of the Gaussian CDF: ``F(u) = u Phi(u / s) + s phi(u / s)`` (``max(u, 0)`` for ``s = 0``)."""
    if sigma <= 0:
        return np.maximum(u, 0.0)
    v = u / sigma
    return u * special.ndtr(v) + sigma * np.exp(-0.5 * v * v) * (1.0 / math.sqrt(2.0 * math.pi))


def bar_coverage(rows: np.ndarray, top: np.ndarray, bottom: np.ndarray, sigma: float) -> np.ndarray:
    """Fraction of pixel rows covered by a bar ``[top, bottom]`` blurred by a Gaussian of ``sigma``.

    The bar's indicator convolved with the Gaussian, integrated over each
    pixel ``[r - 1/2, r + 1/2]`` (exact: differences of :func:`_smooth_ramp`).
    Arrays broadcast; ``rows`` in pixel-centre coordinates.
    """
    return _edge_profile(rows - top, sigma) - _edge_profile(rows - bottom, sigma)


def _edge_profile(u: np.ndarray, sigma: float) -> np.ndarray:
    """Fraction of the pixel centred at ``u`` beyond a blurred edge at 0: ``F(u + 1/2) - F(u - 1/2)``."""
    return _smooth_ramp(u + 0.5, sigma) - _smooth_ramp(u - 0.5, sigma)


class EdgeTable:
    """:func:`_edge_profile` tabulated for one ``sigma`` (step 1/512 px, linear interpolation: error < 1e-5).

    The renderer's inner loop: two table look-ups per pixel instead of four
    Gaussian integrals.
    """

    STEP_PX = 1.0 / 512.0

    def __init__(self, sigma: float):
        self.sigma = float(sigma)
        reach = 0.5 + 7.0 * self.sigma + 1.0
        self.u = np.arange(-reach, reach + self.STEP_PX, self.STEP_PX)
        self.v = _edge_profile(self.u, self.sigma)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return np.interp(u, self.u, self.v)  # 0 before, 1 beyond the table

    def bar(self, rows: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
        """:func:`bar_coverage` from the table."""
        return self(rows - top) - self(rows - bottom)


def _span_coverage(x: np.ndarray, lo, hi) -> np.ndarray:
    """Fraction of each pixel column ``[x - 1/2, x + 1/2]`` inside ``[lo, hi]`` (arrays broadcast)."""
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    return np.clip(np.minimum(x + 0.5, hi) - np.maximum(x - 0.5, lo), 0.0, 1.0)


class _Renderer:
    """Precomputed scene (background, column spans, row windows) rendering one frame at a time."""

    def __init__(self, model: C2Model):
        self.model = m = model
        p = m.params
        self.p = p
        h, w = p.height_px, p.width_px
        self.x = np.arange(w, dtype=float)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - (w - 1) / 2) / (w / 2)) ** 2 / 2 + ((yy - (h - 1) / 2) / (h / 2)) ** 2 / 2
        light = (1.0 - p.vignetting * r2) * (1.0 + p.light_gradient * (0.5 - yy / max(h - 1, 1)))
        self.bg_lin = light[..., None] * np.asarray(p.background_rgb, dtype=np.float32)  # (h, w, 3)
        self.bg_dn = self._encode(self.bg_lin)
        del yy, xx, r2, light
        k = max(1, int(p.exposure_subsamples))
        self.sub_s = ((np.arange(k) + 0.5) / k - 0.5) * p.exposure_s  # exposure window centred on t_ij
        self.views = {}
        for view in VIEWS:
            g = m.geometry[view]
            amp, vel = m.max_abs_px(view)
            reach_x = (amp + p.excitation_gain * p.base_amp_px) * abs(math.sin(math.radians(g["angle_deg"])))
            lo_x, hi_x = m.column_span_px(view)
            cov_x = _span_coverage(self.x, lo_x - reach_x, hi_x + reach_x)  # the columns the beam may cross
            cols = np.flatnonzero(cov_x > 0)
            slope = amp * np.abs(beam.mode_slope(m.xi(view, self.x[cols]))).max() / abs(g["clamp_x_px"] - g["tip_x_px"])
            half_max = 0.5 * g["thickness_px"] * math.sqrt(1.0 + slope * slope)
            if g["angle_deg"] != 0:  # a turned bar is 1 / |dx/du| taller in a column
                a = math.radians(g["angle_deg"])
                half_max /= max(math.cos(a) - slope * abs(math.sin(a)), 0.05)
            extent = 2 * half_max + 8 * g["blur_px"] + (vel + 2 * math.pi * 70 * p.base_amp_px) * p.exposure_s + 3
            self.views[view] = {"cols": cols, "edge": EdgeTable(g["blur_px"]), "cov_x": cov_x[cols], "xi": m.xi(view, self.x[cols]),
                                "n_win": int(math.ceil(extent)) + 1, "geom": g,
                                "shape": beam.mode_shape(m.xi(view, self.x[cols])),
                                "dshape": beam.mode_slope(m.xi(view, self.x[cols])) / (g["tip_x_px"] - g["clamp_x_px"])}
        # shaker block, from the clamp away from the tip, and its shadow
        sgn = 1.0 if p.clamp_x_px >= p.tip_x_px else -1.0
        self.blocks = {}
        for view in VIEWS:
            g = m.geometry[view]
            cov_x = _span_coverage(self.x, g["clamp_x_px"], g["clamp_x_px"] + sgn * p.shaker_width_px)
            cols = np.flatnonzero(cov_x > 0)
            table_px = p.excitation_gain * p.base_amp_px
            n_rows = int(math.ceil(p.shaker_height_px + 8 * g["blur_px"] + 2 * table_px + 4))
            self.blocks[view] = {"cols": cols, "edge": EdgeTable(g["blur_px"]), "cov_x": cov_x[cols], "n_win": n_rows, "geom": g}
        # one band of rows holding everything that moves
        lo, hi = h, 0
        for view in VIEWS:
            amp, _ = m.max_abs_px(view)
            r = self.views[view]["geom"]["row_px"]
            r_tip = m.rest_tip_px(view)[1]  # r itself unless the beam is turned
            reach = max(amp + p.excitation_gain * p.base_amp_px + self.views[view]["n_win"],
                        0.5 * self.blocks[view]["n_win"] + 1)
            lo = min(lo, int(math.floor(min(r, r_tip) - reach)))
            hi = max(hi, int(math.ceil(max(r, r_tip) + reach)) + 1)
        self.band = (max(lo, 0), min(hi, h))

    def _encode(self, lin: np.ndarray) -> np.ndarray:
        """Linear light (0..1) to display values (0..255, float32), gamma ``1/gamma``."""
        return (255.0 * np.power(np.clip(lin, 0.0, 1.0), 1.0 / self.p.gamma)).astype(np.float32)

    def _add_window(self, canvas: np.ndarray, cols: np.ndarray, r0: np.ndarray, cov: np.ndarray) -> None:
        """Union of a coverage window ``cov`` (n_win, n_cols) starting at rows ``r0`` (per column) into ``canvas``."""
        b0, b1 = self.band
        rows = r0[None, :] + np.arange(cov.shape[0])[:, None] - b0
        ok = (rows >= 0) & (rows < b1 - b0)
        cc = np.broadcast_to(cols[None, :], rows.shape)
        cur = canvas[rows[ok], cc[ok]]
        canvas[rows[ok], cc[ok]] = 1.0 - (1.0 - cur) * (1.0 - cov[ok])

    def _motion(self, t_cols: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """The scene's motion in a frame, at every column at once (each view and block takes its columns):
        each mode's ``q_hat`` at the exposure's subsample times ``(k, width)``, the table's displacement
        there, and at the columns' own times ``(width,)``."""
        t = t_cols[None, :] + self.sub_s[:, None]
        return ({mode: self.model.modes[mode].displacement(t) for mode in VIEWS}, self.model.base_px(t),
                self.model.base_px(t_cols))

    def _beam_cover(self, canvas: np.ndarray, view: str, motion) -> None:
        v = self.views[view]
        g = v["geom"]
        cols = v["cols"]
        q, base_sub, _ = motion
        d = self.model.mix_px(view, {mode: r[:, cols] for mode, r in q.items()})  # (k, n)
        base = base_sub[:, cols]
        if g["angle_deg"] != 0:
            self._turned_beam_cover(canvas, view, d, base)
            return
        centre = g["row_px"] + d * v["shape"][None, :] + base
        half = 0.5 * g["thickness_px"] * np.sqrt(1.0 + (d * v["dshape"][None, :]) ** 2)
        top, bottom = centre - half, centre + half
        r0 = np.floor(top.min(axis=0) - 4 * g["blur_px"]).astype(np.int64) - 1
        rows = (r0[None, :] + np.arange(v["n_win"])[:, None]).astype(float)  # (n_win, n)
        cov = v["edge"].bar(rows[None, :, :], top[:, None, :], bottom[:, None, :]).mean(axis=0)
        self._add_window(canvas, cols, r0, cov * v["cov_x"][None, :])

    def _turned_beam_cover(self, canvas: np.ndarray, view: str, d: np.ndarray, base: np.ndarray) -> None:
        """:meth:`_beam_cover` of a beam turned by ``beam_angle_deg``: each column shows the point of the bent
        beam whose ``x`` is its own (:func:`harness.synth.tilt.crossing`), between the clamp and the moving tip."""
        v = self.views[view]
        g = v["geom"]
        cols = v["cols"]
        args = self.model.tilt_args(view)
        x = self.x[cols][None, :]
        centre, _, factor = tilt.crossing(x, d, base, **args)
        half = 0.5 * g["thickness_px"] * factor
        top, bottom = centre - half, centre + half
        x_tip = tilt.tip_x_px(d, base, clamp_x_px=args["clamp_x_px"], length_px=args["length_px"], sgn=args["sgn"],
                              angle_deg=args["angle_deg"])
        x_clamp = args["clamp_x_px"] + math.sin(math.radians(args["angle_deg"])) * base
        cov_x = _span_coverage(x, x_tip, x_clamp)  # (k, n): the tip's column moves with its deflection
        r0 = np.floor(top.min(axis=0) - 4 * g["blur_px"]).astype(np.int64) - 1
        rows = (r0[None, :] + np.arange(v["n_win"])[:, None]).astype(float)
        cov = (v["edge"].bar(rows[None, :, :], top[:, None, :], bottom[:, None, :]) * cov_x[:, None, :]).mean(axis=0)
        self._add_window(canvas, cols, r0, cov)

    def _block_cover(self, canvas: np.ndarray, view: str, motion) -> None:
        b = self.blocks[view]
        g = b["geom"]
        cols = b["cols"]
        if len(cols) == 0:
            return
        centre = g["row_px"] + motion[2][cols]
        half = 0.5 * self.p.shaker_height_px
        r0 = np.floor(centre - half - 4 * g["blur_px"]).astype(np.int64) - 1
        rows = (r0[None, :] + np.arange(b["n_win"])[:, None]).astype(float)
        cov = b["edge"].bar(rows, (centre - half)[None, :], (centre + half)[None, :])
        self._add_window(canvas, cols, r0, cov * b["cov_x"][None, :])

    def frame(self, j: int, rng: np.random.Generator) -> np.ndarray:
        """Frame ``j`` as uint8 RGB (H, W, 3)."""
        p = self.p
        b0, b1 = self.band
        t_cols = self.model.column_times_s(j)
        motion = self._motion(t_cols)
        shadow = np.zeros((b1 - b0, p.width_px), dtype=np.float32)
        self._beam_cover(shadow, "shadow", motion)
        self._block_cover(shadow, "shadow", motion)
        block = np.zeros_like(shadow)
        self._block_cover(block, "direct", motion)
        rod = np.zeros_like(shadow)
        self._beam_cover(rod, "direct", motion)
        noise = sensor_noise(rng, (p.height_px, p.width_px), p.noise_std_dn) if p.noise_std_dn > 0 else None
        if p.flicker_depth > 0 and p.flicker_hz > 0:  # each column lit as the lamp is at its exposure
            gain = flicker_gain(t_cols, p.flicker_hz, p.flicker_depth, p.flicker_phase_rev, p.exposure_s)
            gain = gain.astype(np.float32)[None, :, None]
            out = np.minimum(self.bg_dn * np.power(gain, np.float32(1.0 / p.gamma)), np.float32(255.0))
            out[b0:b1] = self._encode(self._composite(self.bg_lin[b0:b1], shadow, block, rod) * gain)
            if noise is not None:
                out += noise[..., None]
        else:
            # Where nothing covers the background its display value is bg_dn itself (each factor is exactly 1
            # and each added term exactly 0), so only the covered pixels are composited and encoded, and the
            # noise is added to the background in the same pass that copies it.
            touched = np.flatnonzero((shadow != 0) | (block != 0) | (rod != 0))
            values = self._encode(self._composite(self.bg_lin[b0:b1].reshape(-1, 3)[touched], shadow.ravel()[touched],
                                                  block.ravel()[touched], rod.ravel()[touched]))
            if noise is None:
                out = self.bg_dn.copy()
            else:
                out = self.bg_dn + noise[..., None]
                values += noise[b0:b1].reshape(-1)[touched][:, None]
            out[b0:b1].reshape(-1, 3)[touched] = values
        np.clip(out, 0.0, 255.0, out=out)
        out += 0.5
        return out.astype(np.uint8)

    def _composite(self, bg_lin: np.ndarray, shadow: np.ndarray, block: np.ndarray, rod: np.ndarray) -> np.ndarray:
        """Linear light of pixels: the background ``bg_lin`` (..., 3) darkened by the shadow, then the shaker block
        and the rod laid over it by their coverages (each of the pixels' shape ``bg_lin.shape[:-1]``)."""
        p = self.p
        lin = bg_lin * (1.0 - p.shadow_contrast * shadow)[..., None]
        lin = lin * (1.0 - block)[..., None] + block[..., None] * np.asarray(p.shaker_rgb, dtype=np.float32)
        return lin * (1.0 - rod)[..., None] + rod[..., None] * np.asarray(p.beam_rgb, dtype=np.float32)


def sensor_noise(rng: np.random.Generator, shape: tuple[int, int], std_dn: float) -> np.ndarray:
    """Zero-mean sensor noise of standard deviation ``std_dn``, float32, one value per pixel (luma).

    A sum of four uniform bytes (Irwin-Hall, near-Gaussian, bounded at +-3.5
    std): three times cheaper than Gaussian draws, with no visible difference
    after 8-bit quantisation and H.264.
    """
    n = int(np.prod(shape))
    b = np.frombuffer(rng.bytes(4 * n), dtype=np.uint8).reshape(4, n)
    acc = b[0].astype(np.int16)
    for k in range(1, 4):
        acc += b[k]
    return _irwin_hall_values(float(std_dn))[acc].reshape(shape)


@functools.lru_cache(maxsize=8)
def _irwin_hall_values(std_dn: float) -> np.ndarray:
    """The noise value of each sum of four bytes (0..1020) for :func:`sensor_noise`, float32: one look-up a
    pixel instead of a conversion, a subtraction and a product over the whole frame."""
    scale = std_dn / math.sqrt(4 * (256.0**2 - 1) / 12.0)
    return (np.arange(4 * 255 + 1, dtype=np.int16).astype(np.float32) - 4 * 127.5) * np.float32(scale)


def frame_rng(seed: int, j: int) -> np.random.Generator:
    """The noise source of frame ``j`` (independent of every other frame and of the soundtrack)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(2, int(j))))


def render_frames(params: C2Params, *, seed: int, model: C2Model | None = None, start: int = 0,
                stop: int | None = None) -> Iterator[np.ndarray]:
    """Render frames ``start <= j < stop`` one at a time (uint8 RGB), as :func:`generate` encodes them."""
    renderer = _Renderer(model or C2Model(params))
    for j in range(start, params.n_frames if stop is None else min(stop, params.n_frames)):
        yield renderer.frame(j, frame_rng(seed, j))


def soundtrack(params: C2Params, *, seed: int) -> np.ndarray:
    """The recorded soundtrack: the generator's ``A cos(2 pi phase)`` through the phone input, float32 (n,).

    Sample ``k`` is at audio time ``k / rate`` and carries the generator at video time ``k / rate - lag``.
    """
    p = params
    n = int(round(p.n_frames / p.f_fr_hz * p.audio_rate_hz))
    t_video = np.arange(n) / p.audio_rate_hz - p.audio_lag_s
    x = p.generator_amp * np.cos(2.0 * np.pi * shaker_phase(p)(t_video))
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(3,)))
    return phone_input(x, p.audio_rate_hz, rng=rng, highpass_hz=p.audio_highpass_hz, gain=p.audio_gain,
                       clip=p.audio_clip, snr_db=p.audio_snr_db, polarity=p.audio_polarity)


# ---------------------------------------------------------------------------
# Truth and the whole video
# ---------------------------------------------------------------------------

def truth_table(params: C2Params, model: C2Model | None = None) -> dict[str, np.ndarray]:
    """Per-frame truth: ``j, t, f_hz, amp_direct_px, amp_shadow_px``."""
    model = model or C2Model(params)
    j = np.arange(params.n_frames)
    t = model.t_frames
    return {"j": j, "t": t, "f_hz": frame_frequencies_hz(params, t),
            "amp_direct_px": model.envelope_px("direct", t), "amp_shadow_px": model.envelope_px("shadow", t)}


def write_truth(params: C2Params, truth_dir: Path, model: C2Model) -> None:
    """``C2_frames.csv`` and ``C2_params.json`` into ``truth_dir`` (``docs/contest-format.md``)."""
    truth_dir = Path(truth_dir)
    tab = truth_table(params, model)
    lines = ["j,t,f_hz,amp_direct_px,amp_shadow_px"]
    lines += [f"{j},{t:.9f},{f:.9f},{a:.6f},{b:.6f}" for j, t, f, a, b in
              zip(tab["j"], tab["t"], tab["f_hz"], tab["amp_direct_px"], tab["amp_shadow_px"])]
    atomic.write_text(truth_dir / "C2_frames.csv", "\n".join(lines) + "\n")
    geometry = {v: {**model.geometry[v], "column_span_px": list(model.column_span_px(v)),
                    "rest_tip_px": list(model.rest_tip_px(v))} for v in VIEWS}
    doc = {"f_fr_hz": params.f_fr_hz, "f_sh_hz": params.f_sh_hz, "scan_direction": params.scan_direction,
           "audio_lag_s": params.audio_lag_s, "n_frames": params.n_frames, "width_px": params.width_px,
           "height_px": params.height_px,
           "modes": {v: {"f_hz": params.mode(v)[0], "zeta": params.mode(v)[1]} for v in VIEWS},
           "mode_shape": {"beta_l": beam.BETA_L_MODE2, "normalised": "+1 at the tip", "clamp": "xi = 0"},
           "geometry": geometry, "shaker_knots": [list(k) for k in sweep_knots(params)],
           "params": dataclasses.asdict(params)}
    atomic.write_json(truth_dir / "C2_params.json", doc)


def generate(params: C2Params, *, seed: int, video_path: Path, truth_dir: Path,
             progress: Callable | None = None) -> dict[str, Any]:
    """Render the C2 video with its soundtrack into ``video_path`` and its truth into ``truth_dir``.

    Frames are rendered and encoded one at a time (the video is never held in
    memory). Same ``seed``, same frames and samples.

    Returns
    -------
    dict
        The ``[c2]`` table of ``contest.toml``: ``f_fr_hz``, ``audio_lag_s``, ``modes_hz``.
    """
    from harness import io

    times = frame_times_s(params.n_frames, params.f_fr_hz, params.frame_jitter_s, seed)
    model = C2Model(params, frame_times_s=times)
    frames = render_frames(params, seed=seed, model=model)
    if progress is not None:
        frames = progress(frames, total=params.n_frames, desc="C2")
    io.write_video(video_path, frames, params.f_fr_hz, audio=soundtrack(params, seed=seed),
                   audio_rate_hz=params.audio_rate_hz, audio_bitrate=params.audio_bitrate, crf=params.video_crf,
                   preset=params.video_preset, rotation_deg=params.stored_rotation_deg,
                   times_s=times if params.frame_jitter_s > 0 else None,
                   bitrate_bps=io.bitrate_at_size(params.video_bitrate_bps, params.width_px, params.height_px))
    write_truth(params, truth_dir, model)
    return {"f_fr_hz": params.f_fr_hz, "audio_lag_s": params.audio_lag_s,
            "modes_hz": {v: params.mode(v)[0] for v in VIEWS}}
