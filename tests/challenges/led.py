"""A toy third challenge, for the tests only: the blink frequency of an LED filmed at the frame rate.

It exists to show that a challenge is one module: dropped into a folder of
``HARNESS_CHALLENGE_PATH``, it is synthesised (``harness synth --challenge led``),
run in the sandbox (a solver's ``solve_led``), scored against the truth,
printed in the leaderboards and drawn in the report, and no file of the
harness changes for it. The LED blinks at ``blink_hz`` (below half the frame
rate, so a spectrum of the mean brightness finds it); a solver writes
``LED.json``: ``{"blink_hz": f}``.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.challenges import Challenge, Column, Figure
from harness.challenges._base import num, pct
from harness.submissions import Rejected, read_json_object

LED_FILE = "LED.json"


@dataclass(frozen=True)
class Params:
    """The LED video: size, frame rate, duration and blink frequency."""

    width_px: int = 48
    height_px: int = 32
    f_fr_hz: float = 30.0
    duration_s: float = 4.0
    blink_hz: float = 3.7


def params_for(preset: str, *, scale=None, duration_s=None) -> Params:
    """Every preset is the same small video (the toy has no variants)."""
    return Params() if duration_s is None else Params(duration_s=float(duration_s))


def generate(params: Params, *, seed: int, video_path: Path, truth_dir: Path, progress=None) -> dict:
    """Write the LED video and ``LED_params.json``; returns the challenge's ``contest.toml`` table."""
    from harness import io

    n = int(round(params.duration_s * params.f_fr_hz))
    t = np.arange(n) / params.f_fr_hz
    on = 0.5 + 0.5 * np.sin(2 * np.pi * params.blink_hz * t)
    frames = (np.full((params.height_px, params.width_px, 3), 40.0)[None] + 180.0 * on[:, None, None, None])
    io.write_video(video_path, (f.astype(np.uint8) for f in frames), params.f_fr_hz)
    (truth_dir / "LED_params.json").write_text(json.dumps({"blink_hz": params.blink_hz}))
    return {"f_fr_hz": params.f_fr_hz, "audio_lag_s": 0.0}


class Led(Challenge):
    """The blink frequency of an LED, scored by its relative error."""

    name = "led"
    label = "LED"
    title = "LED (blinking light): blink frequency error"
    result_file = LED_FILE
    entry_files = (LED_FILE,)
    sort_metric = "abs_rel_err"
    metrics = ("blink_err_hz", "abs_rel_err")
    columns = (Column("blink_err_hz", "blink err Hz", num("+.3g")), Column("abs_rel_err", "error %", pct))
    submitted_columns = (Column("blink_hz", "blink Hz", num(".4g")),)
    submitted_keys = ("blink_hz",)
    summary_metric = ("abs_rel_err", "blink error")
    truth_files = ("LED_params.json",)
    video_stem = "LED"

    def synthesis(self):
        return sys.modules[__name__]

    @property
    def synthesizable(self) -> bool:
        return True

    def load_result(self, folder, present):
        value = read_json_object(folder / LED_FILE).get("blink_hz")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise Rejected(f"{LED_FILE}: blink_hz must be a positive number, not {json.dumps(value)[:30]}")
        return float(value)

    def load_truth(self, folder):
        path = folder / "LED_params.json"
        return json.loads(path.read_text())["blink_hz"] if path.is_file() else None

    def score(self, rec, result, bases, options):
        rec.submitted = {"blink_hz": result}
        usable = [b for b in bases if b.has(self.name)]
        if not usable:
            return rec.reject("not scored: no LED truth available")
        for basis in usable:
            err = result - basis.get(self.name)
            rec.against[basis.name] = {"blink_err_hz": err, "abs_rel_err": abs(err) / basis.get(self.name)}
        return rec

    def figures(self, records, bases, best):
        from harness.evaluate import ranked
        from harness.report import plt, png_data_uri

        teams = [r for r in ranked(records, self.name) if r.ok][:best]
        truth = next((b.get(self.name) for b in bases if b.has(self.name)), None)
        if not teams or truth is None:
            return [Figure("led-figure", "LED: blink frequencies", "LED blink frequencies", None)]
        fig, ax = plt.subplots(figsize=(5, 2.5))
        ax.bar([r.name for r in teams], [r.submitted["blink_hz"] for r in teams])
        ax.axhline(truth, color="k", ls="--", label="truth")
        ax.set_ylabel("blink frequency (Hz)")
        ax.legend()
        uri = png_data_uri(fig)
        plt.close(fig)
        return [Figure("led-figure", "LED: blink frequencies", "LED blink frequencies", uri)]

    def team_plot(self, plotter, r):
        truth = next((b.get(self.name) for b in plotter.bases if b.has(self.name)), np.nan)
        return plotter.modes_plot(["blink"], [truth], [r.submitted["blink_hz"]], unit="Hz")


CHALLENGE = Led()
