"""Writing a whole synthetic contest folder (``harness synth``); format in ``docs/contest-format.md``.

Each challenge (:mod:`harness.challenges`) names its synthesis module
(:meth:`~harness.challenges.Challenge.synthesis`: :mod:`harness.synth.c1`,
:mod:`harness.synth.c2`), which provides

- ``params_for(preset, *, scale=None, duration_s=None) -> Params``: the preset's
  parameters (a frozen dataclass, every physical knob named with its unit);
- ``generate(params, *, seed, video_path, truth_dir, progress=None) -> dict``:
  renders the video with its soundtrack to ``video_path``, writes the truth
  files into ``truth_dir``, and returns the challenge's ``contest.toml`` table
  (what the organisers know: ``f_fr_hz``, ``audio_lag_s``, ``zebra_marks`` or
  ``modes_hz``), without the video paths.

This module stages everything in a hidden folder, writes the mute copies and
``contest.toml``, and moves the result into place only when all is written.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from harness import __version__, atomic, challenges as registry
from harness.conventions import STORAGES, sensor_rotation_deg
from harness.errors import HarnessError
from harness.tomlwrite import dumps as toml_dumps

#: Presets of both challenges (``harness.synth.c1.PRESETS``, ``harness.synth.c2.PRESETS``): the SURVISHNO-like
#: contest, its quick form, and the variant contests of ``docs/variants.md`` with their quick forms.
PRESETS = ("survishno2019", "tiny", "ltr60", "ltr60-tiny", "noisy", "noisy-tiny", "pal25", "pal25-tiny",
           "readout70", "readout70-tiny")


#: Image scales the synthesis accepts: below, the rotor and the beam are a few pixels (a 0.001 scale would
#: write a 2x2 video); above, the frames exceed any phone's (scale 1 is the paper's 1080x1920).
SCALE_RANGE = (0.05, 2.0)
#: Longest video, s (the paper's are 40.5 s and 50 s).
MAX_DURATION_S = 600.0
#: Largest RMS wander of the frame times, ms (the times are clipped at a quarter of a frame period).
MAX_FRAME_JITTER_MS = 5.0


def check_options(*, scale: float | None = None, duration_s: float | None = None, seed: int = 0,
                  frame_jitter_ms: float | None = None) -> None:
    """Refuse a scale, duration, seed or frame jitter the synthesis cannot honour.

    Parameters
    ----------
    scale : float, optional
        Image scale relative to 1080x1920, within :data:`SCALE_RANGE`.
    duration_s : float, optional
        Each video's duration, in (0, :data:`MAX_DURATION_S`].
    seed : int
        Random seed, >= 0.
    frame_jitter_ms : float, optional
        RMS wander of the frame times, in [0, :data:`MAX_FRAME_JITTER_MS`].

    Raises
    ------
    HarnessError
        Naming the option (as ``harness synth`` spells it) and its range.
    """
    lo, hi = SCALE_RANGE
    if scale is not None and not lo <= scale <= hi:
        raise HarnessError(f"--scale {scale:g} is outside [{lo:g}, {hi:g}]",
                           hint="1 is the paper's 1080x1920, 0.5 the demo's 540x960, the tiny presets use 0.12")
    if duration_s is not None and not 0 < duration_s <= MAX_DURATION_S:
        raise HarnessError(f"--duration-s {duration_s:g} is outside (0, {MAX_DURATION_S:g}] s",
                           hint="give a positive duration in seconds (the paper's videos last 40.5 s and 50 s)")
    if seed < 0:
        raise HarnessError(f"--seed {seed} is negative", hint="give a seed >= 0")
    if frame_jitter_ms is not None and not 0 <= frame_jitter_ms <= MAX_FRAME_JITTER_MS:
        raise HarnessError(f"--frame-jitter-ms {frame_jitter_ms:g} is outside [0, {MAX_FRAME_JITTER_MS:g}]",
                           hint="phones' frame times wander by a fraction of a millisecond; 0.5 is typical")


def challenge_module(name: str):
    """The synthesis module of challenge ``name``."""
    return registry.get(name).synthesis()


def synthesizable() -> tuple[str, ...]:
    """The challenges that can be synthesised, in registry order."""
    return tuple(c.name for c in registry.registry().values() if c.synthesizable)


def knob_names(challenge: str) -> tuple[str, ...]:
    """The synthesis knobs of ``challenge``: the fields of its parameter dataclass (``docs/synthetic-c1.md``...)."""
    module = challenge_module(challenge)
    return tuple(f.name for f in dataclasses.fields(type(module.params_for("tiny"))))


def with_knobs(params, knobs: dict[str, Any]):
    """``params`` (a challenge's parameter dataclass) with the fields of ``knobs`` set.

    A value is converted to the field's type where the field holds a number (an ``int`` field
    from ``30.0``); a changed ``f_fr_hz`` without ``f_sh_hz`` keeps the scan at the same fraction
    of a frame period (``f_sh`` scales with the frame rate), as a phone filming at another rate does.

    Raises
    ------
    HarnessError
        A knob that is not a field of ``params``.
    ValueError
        A value the parameters refuse (their checks).
    """
    fields = {f.name: f for f in dataclasses.fields(params)}
    unknown = sorted(set(knobs) - set(fields))
    if unknown:
        raise HarnessError(f"unknown synthesis knob {', '.join(unknown)} of {type(params).__name__}",
                           hint="name fields of harness/synth/c1.py C1Params or c2.py C2Params")
    values = {}
    for name, value in knobs.items():
        current = getattr(params, name)
        if isinstance(current, bool) or not isinstance(current, (int, float)):
            values[name] = value
        elif isinstance(current, int):
            if float(value) != int(round(float(value))):
                raise ValueError(f"{name} must be a whole number, not {value!r}")
            values[name] = int(round(float(value)))
        else:
            values[name] = float(value)
    if "f_fr_hz" in values and "f_sh_hz" not in values and hasattr(params, "f_sh_hz"):
        values["f_sh_hz"] = params.f_sh_hz * values["f_fr_hz"] / params.f_fr_hz
    return dataclasses.replace(params, **values)


def params_from_dict(challenge: str, data: dict[str, Any]):
    """The parameter dataclass of ``challenge`` from its fields as JSON holds them (lists back to tuples)."""
    cls = type(challenge_module(challenge).params_for("tiny"))

    def tupled(v):
        return tuple(tupled(x) for x in v) if isinstance(v, list) else v

    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: tupled(v) for k, v in data.items() if k in names})


def synthesize(out_dir: str | os.PathLike, preset: str = "survishno2019", *, seed: int = 0,
               scale: float | None = None, duration_s: float | None = None,
               challenges: Sequence[str] | None = None, storage: str = "upright",
               frame_jitter_s: float | None = None, progress: Callable | None = None) -> Path:
    """Write a synthetic contest folder.

    Parameters
    ----------
    out_dir : path-like
        Destination folder (created; existing files of the same names are replaced).
    preset : str
        Parameter set, one of :data:`PRESETS`.
    seed : int
        Seed of every random draw (noise, tape errors, centre orbit...): the same seed gives the
        same decoded frames and samples.
    scale : float, optional
        Image scale relative to the paper's 1080x1920 (preset default if None).
    duration_s : float, optional
        Override the preset's duration of each video.
    challenges : sequence of str, optional
        Which videos to make (default: every challenge that can be synthesised, :func:`synthesizable`).
    storage : {"upright", "sensor"}
        ``upright``: the videos store the frames as shown (the paper's 1080x1920
        portrait video). ``sensor``: as a phone filming upright writes them, its
        sensor's landscape frames (rows read top to bottom) with a display
        rotation (:func:`harness.conventions.sensor_rotation_deg`); decoded
        upright, the same scene. Recorded in the truth (``stored_rotation_deg``).
    frame_jitter_s : float, optional
        RMS wander of the frame times around ``j / f_fr`` (s), as a phone's
        timestamps have (:func:`harness.synth.phone.frame_times_s`); the
        preset's (0) if None. The truth's ``t`` are the frames' timestamps.
    progress : callable, optional
        ``progress(iterable, total=..., desc=...)`` wrapper, e.g. :func:`harness.progress.bar`.

    Returns
    -------
    Path
        ``out_dir``.
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {PRESETS}")
    if storage not in STORAGES:
        raise ValueError(f"unknown storage {storage!r}; choose one of {STORAGES}")
    params = {}
    for name in challenges or synthesizable():
        p = challenge_module(name).params_for(preset, scale=scale, duration_s=duration_s)
        if frame_jitter_s is not None:
            p = dataclasses.replace(p, frame_jitter_s=float(frame_jitter_s))
        if storage == "sensor":
            p = dataclasses.replace(p, stored_rotation_deg=sensor_rotation_deg(p.scan_direction))
        params[name] = p
    return synthesize_params(out_dir, params, preset=preset, seed=seed, progress=progress)


def synthesize_params(out_dir: str | os.PathLike, params: dict[str, Any], *, preset: str, seed: int = 0,
                      progress: Callable | None = None) -> Path:
    """Write a synthetic contest folder from each challenge's parameters (what :func:`synthesize` does once
    it has them; ``harness sweep`` calls it with its knobs set, :func:`with_knobs`).

    Parameters
    ----------
    out_dir : path-like
        Destination folder (created; existing files of the same names are replaced).
    params : dict
        Challenge name -> its parameter dataclass (``params_for`` of its synthesis module).
    preset : str
        The preset they come from (written in ``contest.toml``).
    seed : int
        Seed of every random draw.
    progress : callable, optional
        Progress wrapper.

    Returns
    -------
    Path
        ``out_dir``.
    """
    from harness import io  # imported here: synthesis of parameters alone needs no codec

    out_dir = Path(out_dir)
    toml: dict[str, Any] = {"contest": {"name": f"{preset}-synthetic", "synthetic": True, "preset": preset,
                                        "seed": int(seed), "harness_version": __version__}}
    with atomic.staged_dir(out_dir) as stage:
        (stage / "videos").mkdir()
        (stage / "truth").mkdir()
        for name, p in params.items():
            module = challenge_module(name)
            stem = registry.get(name).video_stem
            video = stage / "videos" / f"{stem}.mp4"
            mute = stage / "videos" / f"{stem}_mute.mp4"
            table = module.generate(p, seed=seed, video_path=video, truth_dir=stage / "truth", progress=progress)
            io.write_mute_copy(video, mute)
            toml[name] = {"video": f"videos/{video.name}", "mute_video": f"videos/{mute.name}", **table}
        toml["truth"] = {"dir": "truth"}
        atomic.write_text(stage / "contest.toml", toml_dumps(toml))
    return out_dir
