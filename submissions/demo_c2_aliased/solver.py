"""Demo team (C2): the beam's vibration frequency read off the 30 fps video as it appears, aliased.

A plausible first attempt at "shake the snake" (Sec. 4.1-4.2, step 1 and the
envelope of step 3, without step 2): the beam and its shadow are found as the
two dark bands of the mean image; in each frame and each column of a band,
the beam's position is the darkness-weighted centre row (Sec. 4.2, step 1,
sub-pixel), its mean over the video removed. The analytic signal of every
column's motion (Hilbert transform) gives an envelope and a phase; the frame
of maximal space-averaged envelope is the resonance, and the speed of the
phase there, the frequency. The column rate is taken as f_fr * N_C, "in a
first approach" (Sec. 3.3.2).

The failure it shows (Sec. 2.2, the stroboscopic effect): the beam vibrates
near 2 f_fr = 60 Hz and is sampled at 30 frames per second, so the phase
read from frame to frame turns at the aliased frequency |f - 2 f_fr|, a few
hertz (the beam "belly-dances" slowly). Without the {S, N} unfolding of
Sec. 4.2 (step 2), which uses the rolling shutter to choose among
f = S f_alias + N f_fr, the team reports that aliased frequency as the mode.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy import ndimage, signal

from harness import io

NAME = "Demo: C2 aliased frequencies"
METHOD = "beam position per column, Hilbert phase at the envelope's peak, per view: the aliased |f - 2 f_fr| reported as the mode"
PAPER_SECTION = "4.2"

BAND_REL = 0.03              # half-height of a view's band, relative to the image height
SMOOTH_S = 1.0               # the envelope and the phase speed are averaged over this long


def _bands(mean: np.ndarray) -> list[int]:
    """Rows of the beam (darkest band of the mean image) and of its shadow (the next one, away from it)."""
    profile = ndimage.uniform_filter1d(mean.mean(axis=1), 3)
    beam = int(np.argmin(profile))
    away = np.abs(np.arange(len(profile)) - beam) > 4 * BAND_REL * len(profile)
    shadow = int(np.flatnonzero(away)[np.argmin(profile[away])])
    return [beam, shadow]


def _centre_rows(band: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Darkness-weighted centre row of each column of one frame's band (rows, C), and the column's darkness."""
    band = band.astype(np.float32)
    dark = np.clip(np.median(band, axis=0) - band, 0, None)
    weight = dark.sum(axis=0)
    return (dark * np.arange(band.shape[0])[:, None]).sum(axis=0) / np.maximum(weight, 1e-6), weight


def _positions(centres: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The beam's position (J, C) in the columns where it is (dark enough on average), minus its mean."""
    mean_dark = weights.mean(axis=0)
    centre = centres[:, mean_dark > 0.3 * mean_dark.max()]
    return centre - centre.mean(axis=0)


def _apparent_frequency(w: np.ndarray, f_fr_hz: float) -> float:
    """|frequency| (Hz) of the columns' common motion at the frame of maximal envelope."""
    w = signal.detrend(w, axis=0)
    analytic = signal.hilbert(w, axis=0)
    n = max(1, int(round(SMOOTH_S * f_fr_hz)))
    envelope = ndimage.uniform_filter1d(np.abs(analytic).mean(axis=1), n)
    edge = n // 2 + 1                                          # the Hilbert transform's ends are unreliable
    peak = edge + int(np.argmax(envelope[edge:-edge]))
    speed = np.diff(np.unwrap(np.angle(analytic), axis=0), axis=0) * f_fr_hz / (2 * np.pi)
    window = speed[max(0, peak - n // 2):peak + n // 2 + 1]
    return float(abs(np.median(window)))


def solve_c2(video: Path, out_dir: Path) -> None:
    """C2.json: the apparent (aliased) frequency of each view at its envelope's peak."""
    info = io.probe(video)
    total = np.zeros((info.height, info.width))
    for _, _, gray in io.iter_frames(video, gray=True):      # first pass: the mean image
        total += gray
    half = max(2, int(round(BAND_REL * info.height)))
    spans = [slice(max(0, r - half), r + half + 1) for r in _bands(total / info.n_frames)]
    per_view = [([], []), ([], [])]
    for _, _, gray in io.iter_frames(video, gray=True):      # second pass: the beam's rows in the two bands
        for (centres, weights), span in zip(per_view, spans):
            centre, weight = _centre_rows(gray[span])
            centres.append(centre)
            weights.append(weight)
    f = [_apparent_frequency(_positions(np.array(c), np.array(w)), info.fps_hz) for c, w in per_view]
    answer = {"modes_hz": {"direct": f[0], "shadow": f[1]}, "shutter_hz": info.fps_hz * info.width}
    (out_dir / "C2.json").write_text(json.dumps(answer) + "\n")
