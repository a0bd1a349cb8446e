"""The C2 conditions (sweep rate, excitation gain, mode gap, beam angle): off by default, exact truth, seen in the
decoded video as the truth says, and where the baseline ``c2_unfold`` breaks (docs/synthetic-c2.md, "Conditions")."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from harness import io
from harness.errors import HarnessError
from harness.synth import beam, c2, tilt
from harness.synth import contest as synth
from harness.sweep import spec as sweep_spec

KNOBS_OFF = {"sweep_rate_hz_per_s": 0.0, "excitation_gain": 1.0, "mode_gap_hz": 0.0, "beam_angle_deg": 0.0}


def tiny(duration_s: float = 6.0, **knobs) -> c2.C2Params:
    return dataclasses.replace(c2.params_for("tiny", duration_s=duration_s), **knobs)


# ---------------------------------------------------------------------------
# Off by default, accepted as sweep axes, refused when meaningless
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("preset", sorted(c2.PRESETS))
def test_every_preset_has_the_conditions_off(preset):
    p = c2.params_for(preset)
    assert {k: getattr(p, k) for k in KNOBS_OFF} == KNOBS_OFF
    assert c2.sweep_knots(p) == p.shaker_knots and p.mode("shadow") == (p.mode_shadow_hz, p.zeta_shadow)


def test_a_sweep_spec_accepts_each_condition_as_an_axis(tmp_path):
    doc = {"preset": "tiny", "challenges": ["c2"], "entrants": ["c2_unfold"], "grid": "each",
           "axes": {"sweep_rate_hz_per_s": [0.5, 4.0],
                    "excitation_gain": {"from": 0.1, "to": 4, "steps": 3, "log": True},
                    "c2.mode_gap_hz": [0.3, 1.0], "beam_angle_deg": [-10, 0, 10]}}
    s = sweep_spec.parse(doc, "conditions.toml", tmp_path)
    base = sweep_spec.base_params(s, "c2")
    seen = {}
    for point in sweep_spec.points(s, "c2"):
        knobs = {a.knob: v for a, v in point.items()}
        p = synth.with_knobs(base, knobs)
        assert synth.params_from_dict("c2", json.loads(json.dumps(dataclasses.asdict(p)))) == p
        seen.update(knobs)
    assert set(seen) == set(KNOBS_OFF) and isinstance(seen["beam_angle_deg"], float)


@pytest.mark.parametrize("knobs", [{"sweep_rate_hz_per_s": -1.0}, {"excitation_gain": -0.5}, {"mode_gap_hz": -0.2},
                                   {"mode_gap_hz": 60.0}, {"beam_angle_deg": 80.0}])
def test_meaningless_values_are_refused(knobs):
    with pytest.raises(ValueError):
        tiny(**knobs)


# ---------------------------------------------------------------------------
# Exact truth of each condition (no video)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("preset, rate", [("tiny", 0.5), ("tiny", 4.0), ("ltr60-tiny", 2.0)])
def test_sweep_rate_is_the_truths_frequency_slope(preset, rate):
    p = dataclasses.replace(c2.params_for(preset), sweep_rate_hz_per_s=rate)
    knots = c2.sweep_knots(p)
    f_still = p.shaker_knots[0][1]
    assert knots[0][1] == knots[1][1] == f_still and knots[1][0] == p.shaker_knots[1][0]  # the still start kept
    modes = sorted(p.mode(v)[0] for v in c2.VIEWS)
    (t_a, f_a), (t_b, f_b) = knots[2], knots[3]
    assert sorted((f_a, f_b)) == pytest.approx([modes[0] - c2.SWEEP_MARGIN_HZ, modes[1] + c2.SWEEP_MARGIN_HZ])
    assert abs(f_a - f_still) < abs(f_b - f_still)  # from the 2 f_fr side across both modes
    t = np.arange(p.n_frames) / p.f_fr_hz
    f = c2.frame_frequencies_hz(p, t)
    inside = (t > t_a + 0.1) & (t < min(t_b, p.duration_s) - 0.1)
    assert inside.sum() > 10
    assert np.polyfit(t[inside], f[inside], 1)[0] == pytest.approx(np.sign(f_b - f_a) * rate, rel=1e-9)
    assert np.allclose(np.diff(f[inside]), np.sign(f_b - f_a) * rate / p.f_fr_hz, atol=1e-9)


def _truth_peak(p: c2.C2Params, view: str) -> tuple[float, float]:
    """Frequency of the generator where a view's truth envelope peaks, and the peak (px)."""
    m = c2.C2Model(p)
    t = np.arange(0.0, p.duration_s, 1e-3)
    env = m.envelope_px(view, t)
    k = int(np.argmax(env))
    return float(c2.shaker_frequency_hz(p, t[k])), float(env[k])


@pytest.mark.parametrize("rate", [0.5, 2.0, 6.0])
def test_a_swept_resonance_peaks_late_and_low_as_the_swept_sine_formula_says(rate):
    """The response lags the drive (time constant 1 / (zeta omega) = 0.54 s at 58.6 Hz): the envelope peaks past the
    mode, below its settled amplitude by the classic swept-sine approximation ``1 - exp(-2.86 eta^-0.445)``, ``eta =
    rate / (2 zeta f)^2`` (the half-power bandwidth squared), the more so the faster the sweep."""
    p = tiny(14.0, sweep_rate_hz_per_s=rate)
    f_mode, zeta = p.mode("direct")
    f_peak, amp = _truth_peak(p, "direct")
    eta = rate / (2 * zeta * f_mode) ** 2
    assert amp / p.amp_direct_px == pytest.approx(1 - np.exp(-2.86 * eta ** -0.445), rel=0.03)
    past = f_mode - f_peak  # sweeping down: the peak comes below the mode
    tau_s = 1.0 / (zeta * 2 * np.pi * f_mode)
    assert 0.2 * zeta * f_mode < past < 1.5 * rate * tau_s  # later, by less than 1.5 time constants of sweep


def test_excitation_gain_scales_the_truth_exactly():
    p1, p3 = tiny(), tiny(excitation_gain=2.5)
    m1, m3 = c2.C2Model(p1), c2.C2Model(p3)
    t = np.linspace(0.1, 5.9, 700)
    x = np.linspace(p1.tip_x_px, p1.clamp_x_px, 9)[:, None]
    for view in c2.VIEWS:
        assert np.allclose(m3.envelope_px(view, t), 2.5 * m1.envelope_px(view, t), rtol=1e-12, atol=0)
        assert np.allclose(m3.deflection_px(view, x, t), 2.5 * m1.deflection_px(view, x, t), rtol=1e-12, atol=1e-12)
    assert c2.truth_table(p3, m3)["f_hz"] == pytest.approx(c2.truth_table(p1, m1)["f_hz"], abs=0)


def test_a_beam_swinging_out_of_the_frame_is_clipped_at_its_edge():
    """Gain 250: the direct beam's centre line leaves the 230-row frame; the bottom row is the beam's (dark) where
    the centre line crosses it and background where the beam is beyond it."""
    p = tiny(1.0, excitation_gain=250.0, noise_std_dn=0.0, exposure_s=1e-6, shadow_contrast=0.0)  # no blur, no shadow
    m = c2.C2Model(p)
    frame = next(c2.render_frames(p, seed=0, model=m, start=3, stop=4)).mean(axis=2)
    x = np.arange(p.width_px)
    lo, hi = m.column_span_px("direct")
    on_beam = (x > lo + 1) & (x < hi - 1)
    t = m.column_times_s(3)
    row = m.centre_row_px("direct", x, t)
    slope = (m.centre_row_px("direct", x + 0.01, t) - m.centre_row_px("direct", x - 0.01, t)) / 0.02
    half = 0.5 * p.thickness_direct_px * np.sqrt(1 + slope ** 2)  # the bar's vertical half-height in the column
    at_edge = on_beam & (np.abs(row - (p.height_px - 1)) < half - 0.5)
    beyond = on_beam & (row - half > p.height_px + 1)
    assert at_edge.sum() >= 3 and beyond.sum() >= 5
    assert frame[-1, at_edge].max() < 110 < 180 < frame[-1, beyond].min()


def test_mode_gap_sets_the_shadow_mode_in_the_truth(tmp_path):
    p = tiny(3.0, mode_gap_hz=0.4)
    assert p.mode("shadow") == (pytest.approx(58.2), p.zeta_shadow)
    m = c2.C2Model(p)
    assert m.modes["shadow"].f_hz == pytest.approx(58.2)
    c2.write_truth(p, tmp_path, m)
    doc = json.loads((tmp_path / "C2_params.json").read_text())
    assert doc["modes"]["shadow"]["f_hz"] == pytest.approx(58.2) and doc["params"]["mode_gap_hz"] == 0.4
    assert doc["modes"]["direct"]["f_hz"] == 58.6
    # both resonances, 0.4 Hz apart: a slow sweep's truth envelopes peak that far apart
    slow = tiny(14.0, mode_gap_hz=0.4, sweep_rate_hz_per_s=0.4)
    gap = _truth_peak(slow, "direct")[0] - _truth_peak(slow, "shadow")[0]
    assert gap == pytest.approx(0.4, abs=0.06)  # each view's own damping and lag


@settings(max_examples=40, deadline=None)
@given(angle=st.floats(-60, 60), d=st.floats(-12, 12), base=st.floats(-1, 1), along=st.floats(0.02, 0.98),
       sgn=st.sampled_from([-1.0, 1.0]))
def test_the_crossing_is_the_bent_beams_point_in_that_column(angle, d, base, along, sgn):
    """tilt.crossing's row and xi are those of the point P(u) = clamp + u e_u + w(u) e_w whose x is the column's."""
    length, xc, yc = 100.0, 160.0, 80.0
    x = xc + sgn * along * length * np.cos(np.deg2rad(angle))
    # only a column that crosses the bent beam has a crossing: between the clamp's and the bent tip's columns
    ends = [xc + base * np.sin(np.deg2rad(angle)),
            xc + sgn * length * np.cos(np.deg2rad(angle)) + (d + base) * np.sin(np.deg2rad(angle))]
    assume(min(ends) + 0.5 < x < max(ends) - 0.5)
    y, xi, factor = tilt.crossing(np.array(x), np.array(d), np.array(base), clamp_x_px=xc, row_px=yc,
                                  length_px=length, sgn=sgn, angle_deg=angle, shape=beam.mode_shape,
                                  slope=beam.mode_slope)
    a = np.deg2rad(angle)
    u = xi * length
    w = d * beam.mode_shape(xi) + base
    assert xc + u * sgn * np.cos(a) + w * np.sin(a) == pytest.approx(x, abs=1e-8)
    assert yc - u * sgn * np.sin(a) + w * np.cos(a) == pytest.approx(float(y), abs=1e-8)
    w_u = d * beam.mode_slope(xi) / length
    dx, dy = sgn * np.cos(a) + w_u * np.sin(a), -sgn * np.sin(a) + w_u * np.cos(a)
    assert factor == pytest.approx(np.hypot(dx, dy) / abs(dx), rel=1e-9)  # 1 / |cos| of the centre line's slope


def test_a_vanishing_angle_renders_the_unturned_beam():
    """The turned renderer at 1e-7 deg against the plain one: the same centre lines, frames within a DN."""
    p0, p1 = tiny(2.0), tiny(2.0, beam_angle_deg=1e-7)
    m0, m1 = c2.C2Model(p0), c2.C2Model(p1)
    x = np.arange(20.0, 110.0)
    for view in c2.VIEWS:
        assert np.abs(m1.centre_row_px(view, x, 1.3) - m0.centre_row_px(view, x, 1.3)).max() < 1e-5
    f0 = next(c2.render_frames(p0, seed=2, model=m0, start=40, stop=41)).astype(int)
    f1 = next(c2.render_frames(p1, seed=2, model=m1, start=40, stop=41)).astype(int)
    assert np.abs(f1 - f0).max() <= 1 and np.mean(f1 != f0) < 1e-3


# ---------------------------------------------------------------------------
# Decoded videos against the truth
# ---------------------------------------------------------------------------

def _decoded(tmp_path_factory, name: str, p: c2.C2Params, seed: int = 4) -> dict:
    d = tmp_path_factory.mktemp(name)
    c2.generate(p, seed=seed, video_path=d / "C2.mp4", truth_dir=d / "truth")
    frames = np.stack([img for _, _, img in io.iter_frames(d / "C2.mp4", gray=True)]).astype(np.float32)
    with open(d / "truth" / "C2_frames.csv", newline="") as fh:
        table = {k: np.array([float(r[k]) for r in rows]) for rows in [list(csv.DictReader(fh))] for k in rows[0]}
    return {"params": p, "model": c2.C2Model(p), "frames": frames, "truth": table, "dir": d}


def _column_centroids(video: dict, view: str, margin_px: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Darkness centroid (row) of each beam column of a view, per decoded frame, in a window that follows the
    view's rest line (turned or not): what a solver can measure, independent of the renderer."""
    p, m, frames = video["params"], video["model"], video["frames"]
    g = m.geometry[view]
    lo, hi = m.column_span_px(view)
    cols = np.arange(int(np.ceil(lo + margin_px)), int(np.floor(hi - margin_px)) + 1)
    amp, _ = m.max_abs_px(view)
    half = int(np.ceil((amp + g["thickness_px"]) / np.cos(np.deg2rad(g["angle_deg"])) + 4 * g["blur_px"] + 2))
    r0 = np.round(m.rest_row_px(view, cols)).astype(int) - half
    rows = r0[None, :] + np.arange(2 * half + 1)[:, None]  # (n_win, n_cols)
    y = frames[:, rows, cols[None, :]]
    lin = np.clip((y - 16.0) / 219.0, 0.0, 1.0) ** p.gamma
    dark = np.clip(np.median(lin, axis=1, keepdims=True) - lin, 0.0, None)
    dark = np.where(dark > 0.15 * dark.max(axis=1, keepdims=True), dark, 0.0)
    return cols, (dark * rows[None]).sum(axis=1) / dark.sum(axis=1)


def _truth_rows(video: dict, view: str, cols: np.ndarray) -> np.ndarray:
    m = video["model"]
    return np.stack([m.centre_row_px(view, cols, m.column_times_s(j)[cols]) for j in range(video["params"].n_frames)])


def _swing_px(rows: np.ndarray) -> np.ndarray:
    """A view's swing per frame: the RMS over its columns of the centre row's departure from its mean over the
    frames, smoothed over 5 frames."""
    swing = np.sqrt(np.mean((rows - rows.mean(axis=0)) ** 2, axis=1))
    return np.convolve(swing, np.ones(5) / 5, mode="same")


@pytest.fixture(scope="module")
def turned(tmp_path_factory):
    return _decoded(tmp_path_factory, "c2turned", tiny(beam_angle_deg=10.0))


@pytest.mark.slow
def test_decoded_beam_lies_at_its_angle_and_moves_as_the_truth(turned):
    p = turned["params"]
    for view in c2.VIEWS:
        cols, c = _column_centroids(turned, view)
        slope = np.polyfit(cols, np.median(c, axis=0), 1)[0]  # the rest line: the beam swings about it
        assert -slope == pytest.approx(np.tan(np.deg2rad(p.beam_angle_deg)), abs=0.01), view
        err = c - _truth_rows(turned, view, cols)
        rms = float(np.sqrt(np.mean(err ** 2)))
        assert rms < (0.15 if view == "direct" else 0.25), (view, rms)


@pytest.fixture(scope="module")
def fast_sweep(tmp_path_factory):
    return _decoded(tmp_path_factory, "c2fast", tiny(sweep_rate_hz_per_s=2.0, excitation_gain=1.5))


def _swing_peak_hz(video: dict, view: str, max_frames: int = 3) -> float:
    """Check a view's decoded swing against the truth's (the same statistic of the exact centre rows): shape, size,
    peak frame within ``max_frames``, and that the truth file's envelope peaks there too. The generator's frequency
    at the decoded peak."""
    cols, c = _column_centroids(video, view)
    decoded, truth = _swing_px(c), _swing_px(_truth_rows(video, view, cols))
    inner = slice(5, -5)
    k = int(np.argmax(decoded[inner]))
    assert np.corrcoef(decoded[inner], truth[inner])[0, 1] > 0.98, view
    assert decoded[inner].max() == pytest.approx(truth[inner].max(), rel=0.05), view
    assert abs(k - int(np.argmax(truth[inner]))) <= max_frames, view
    assert abs(k - int(np.argmax(video["truth"][f"amp_{view}_px"][inner]))) <= 2 * max_frames, view
    return float(video["truth"]["f_hz"][5 + k])


@pytest.mark.slow
def test_decoded_swing_follows_the_truth_envelope_of_a_fast_sweep(fast_sweep):
    """At 2 Hz/s (gain 1.5: the swing is 1.5 times the preset's) the decoded swing peaks when the truth's envelope
    does, past the mode, at its size."""
    p = fast_sweep["params"]
    for view in c2.VIEWS:
        assert p.mode(view)[0] - _swing_peak_hz(fast_sweep, view) > 0.5, view  # 0.9 Hz past (swept), not at it


@pytest.fixture(scope="module")
def close_modes(tmp_path_factory):
    return _decoded(tmp_path_factory, "c2gap", tiny(8.0, mode_gap_hz=0.5, sweep_rate_hz_per_s=0.5))


@pytest.mark.slow
def test_decoded_video_shows_two_modes_half_a_hertz_apart(close_modes):
    """Modes 58.6 and 58.1 Hz under a 0.5 Hz/s sweep: each view's decoded swing peaks as its truth envelope does,
    the two peaks as far apart as the modes."""
    f = {view: _swing_peak_hz(close_modes, view, max_frames=6) for view in c2.VIEWS}  # 6 frames: 0.1 Hz
    assert f["direct"] - f["shadow"] == pytest.approx(0.5, abs=0.1), f


# ---------------------------------------------------------------------------
# Where the baseline breaks (full figures: benchmarks/c2_conditions.py, docs/benchmarks.md)
# ---------------------------------------------------------------------------

def _solver_errors(video: dict) -> tuple[dict, dict]:
    """``c2_unfold``'s mode errors (Hz) and ``{S, N}`` per view on a decoded-test video."""
    from solvers import c2_unfold

    doc, _ = c2_unfold.solve(video["dir"] / "C2.mp4")
    p = video["params"]
    return ({v: doc["modes_hz"][v] - p.mode(v)[0] for v in c2.VIEWS},
            {v: (doc["views"][v]["S"], doc["views"][v]["N"]) for v in c2.VIEWS})


@pytest.mark.slow
def test_c2_unfold_holds_on_close_modes_and_a_slow_sweep_but_not_a_fast_one(close_modes, fast_sweep):
    err, sn = _solver_errors(close_modes)  # modes 0.5 Hz apart, 0.5 Hz/s
    assert max(abs(e) for e in err.values()) < 0.1 and set(sn.values()) == {(-1, 2)}, err
    err, sn = _solver_errors(fast_sweep)  # 2 Hz/s: the resonance fit, made for a settled drive, is off
    assert max(abs(e) for e in err.values()) > 0.2 and set(sn.values()) == {(-1, 2)}, err


@pytest.fixture(scope="module")
def turned_30(tmp_path_factory):
    return _decoded(tmp_path_factory, "c2turned30", tiny(beam_angle_deg=30.0))


@pytest.mark.slow
def test_c2_unfold_unfolds_a_beam_turned_by_10_degrees_but_not_30(turned, turned_30):
    _, sn = _solver_errors(turned)
    assert set(sn.values()) == {(-1, 2)}
    err, sn = _solver_errors(turned_30)  # the bands no longer hold the whole beam: a mode Hz off
    assert max(abs(e) for e in err.values()) > 1.0, (err, sn)


@pytest.mark.slow
def test_c2_unfold_refuses_a_beam_swinging_by_a_fraction_of_a_pixel(tmp_path):
    """Gain 0.03: a 0.24 px tip swing under 1.2 DN of noise is no vibration to the solver (it says so, naming the
    video); the measured range it holds: gains 0.25 to 3 (docs/benchmarks.md)."""
    from solvers import c2_unfold

    c2.generate(tiny(4.0, excitation_gain=0.03), seed=4, video_path=tmp_path / "C2.mp4", truth_dir=tmp_path / "truth")
    with pytest.raises(HarnessError, match="no beam vibration found") as info:
        c2_unfold.solve(tmp_path / "C2.mp4")
    assert "C2.mp4" in str(info.value)
