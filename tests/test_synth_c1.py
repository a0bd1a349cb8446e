"""The synthetic C1 video: rolling shutter, still start, soundtrack timing, truth, determinism (tiny preset)."""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pandas as pd
import pytest

from harness import io
from harness.conventions import frame_times_s, scan_index
from harness.synth import c1
from harness.synth.c1_render import blade_edges_rev, ellipse_matrix


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny C1 video with its truth, generated once."""
    out = tmp_path_factory.mktemp("c1_tiny")
    params = c1.params_for("tiny")
    table = c1.generate(params, seed=3, video_path=out / "C1.mp4", truth_dir=out)
    return params, out, table


def decoded_frame(path, j: int) -> np.ndarray:
    for _, _, image in io.iter_frames(path, start=j, stop=j + 1):
        return image
    raise AssertionError(f"no frame {j}")


def blade_edge_residuals_rev(p, gray: np.ndarray, j: int, *, f_sh_hz: float, direction: str,
                             r_rel: float = 0.8, t_j: float | None = None, camera=None) -> np.ndarray:
    """Blade edges found along a circle of the rotor plane, minus where the angle law puts them.

    The circle (radius ``r_rel`` R, through the perspective ellipse, about the truth centre) is
    sampled densely; each threshold crossing's image angle, at its column's time under the
    assumed ``f_sh_hz`` and ``direction`` (from the frame time ``t_j``, default ``j / f_fr``), is
    turned into a rotor-frame angle and compared with the nearest blade edge of the same kind.
    With ``camera`` (a :class:`harness.synth.camera.CameraMotion`) the circle is seen through it.
    """
    law = c1.angle_law(p)
    centre = c1.centre_law(p)
    radius = r_rel * p.rotor_radius_px
    n = 4096
    phi = np.arange(n) / n
    offs = ellipse_matrix(p) @ np.vstack([radius * np.cos(2 * np.pi * phi), radius * np.sin(2 * np.pi * phi)])
    t_j = j / p.f_fr_hz if t_j is None else t_j
    scan = scan_index(p.width_px, direction)
    t_col = np.full(n, t_j)
    for _ in range(3):  # the centre moves during the scan: take it at each point's column time
        cx, cy = centre(t_col)
        xs, ys = cx + offs[0], cy - offs[1]  # image y is down
        if camera is not None:
            xs, ys = camera.to_image(xs, ys, t_col)
        t_col = t_j + scan[np.clip(np.rint(xs).astype(int), 0, p.width_px - 1)] / f_sh_hz
    values = cv2.remap(gray.astype(np.float32), xs.astype(np.float32)[None, :], ys.astype(np.float32)[None, :],
                       cv2.INTER_LINEAR)[0]
    level = 0.5 * (np.percentile(values, 5) + np.percentile(values, 95))
    above = values > level
    k = np.flatnonzero(above != np.roll(above, -1))
    nxt = (k + 1) % n
    frac = (level - values[k]) / (values[nxt] - values[k])
    phi_edge = (k + frac) / n
    rising = ~above[k]  # dark -> white with increasing angle: the blade's clockwise edge
    t_edge = np.interp(phi_edge, phi, t_col, period=1.0)
    alpha = phi_edge - law(t_edge)
    ccw, cw = blade_edges_rev(p, radius)
    period = 1.0 / p.n_blades
    res = np.empty(alpha.size)
    for kind, ref in ((True, cw[0]), (False, ccw[0])):
        sel = rising == kind
        res[sel] = np.mod(alpha[sel] - ref + 0.5 * period, period) - 0.5 * period
    return res


def test_skewed_frame_blade_edges_follow_the_angle_law_at_column_times(tiny):
    p, out, _ = tiny
    j = int(round(4.6 * p.f_fr_hz))
    speed = c1.angle_law(p).speed_hz(np.array(j / p.f_fr_hz))
    assert abs(speed) > 8  # skewed: the scan sweeps about 0.25 rev of the rotor
    gray = cv2.cvtColor(decoded_frame(out / "C1.mp4", j), cv2.COLOR_RGB2GRAY)
    res = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction=p.scan_direction)
    assert res.size == 2 * p.n_blades
    tol = 0.4 / (2 * np.pi * 0.8 * p.rotor_radius_px)  # 0.4 px along the circle
    assert np.sqrt(np.mean(res ** 2)) < tol
    # the same measurement under a wrong shutter model is far off
    flipped = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction="ltr")
    slow = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz * 1.1, direction=p.scan_direction)
    assert np.sqrt(np.mean(flipped ** 2)) > 5 * tol
    assert np.sqrt(np.mean(slow ** 2)) > 3 * tol


def test_frames_are_rendered_at_their_wandering_timestamps(tmp_path):
    """--frame-jitter-ms: frame j shows the rotor at its stored timestamp, not at j / f_fr."""
    params = dataclasses.replace(c1.params_for("tiny"), frame_jitter_s=1e-3)
    c1.generate(params, seed=3, video_path=tmp_path / "C1.mp4", truth_dir=tmp_path)
    t_truth = np.genfromtxt(tmp_path / "C1_frames.csv", delimiter=",", names=True)["t"]
    t_file = io.frame_times_s(tmp_path / "C1.mp4")
    assert np.allclose(t_file, t_truth, atol=1e-8) and t_file[0] == 0
    wander = t_file - np.arange(t_file.size) / params.f_fr_hz
    assert 0.5e-3 < np.std(wander) < 1.5e-3 and np.all(np.diff(t_file) > 0)
    speed = np.abs(c1.angle_law(params).speed_hz(t_file))
    j = int(np.argmax(np.where(speed > 8, np.abs(wander), 0)))   # a fast frame that wanders far
    assert abs(wander[j]) > 1e-3
    gray = cv2.cvtColor(decoded_frame(tmp_path / "C1.mp4", j), cv2.COLOR_RGB2GRAY)
    kw = dict(f_sh_hz=params.f_sh_hz, direction=params.scan_direction)
    tol = 0.4 / (2 * np.pi * 0.8 * params.rotor_radius_px)
    assert np.sqrt(np.mean(blade_edge_residuals_rev(params, gray, j, t_j=t_file[j], **kw) ** 2)) < tol
    assert np.sqrt(np.mean(blade_edge_residuals_rev(params, gray, j, **kw) ** 2)) > 3 * tol


def test_still_start_shows_no_motion(tiny):
    p, out, _ = tiny
    images = {j: img.astype(float) for j, _, img in io.iter_frames(out / "C1.mp4", gray=True, stop=40)}
    still = [np.mean(np.abs(images[j] - images[0])) for j in range(1, int(0.8 * p.f_fr_hz))]
    moving = np.mean(np.abs(images[39] - images[0]))  # t = 1.3 s: turning
    assert max(still) < 1.5  # noise and coding only
    assert moving > 10 * max(still)


def rising_edges_samples(x: np.ndarray, step: float, half_window: int = 8) -> np.ndarray:
    """Sub-sample times (in samples) of the rising steps of a recorded TTL.

    A step is a local maximum of ``x[k + w] - x[k - w]`` above ``step / 2``; its time is where
    ``x`` crosses the mid-level ``(x[k - w] + x[k + w]) / 2``, linearly interpolated (the AC
    coupling moves the levels, not the crossing).
    """
    w = half_window
    rise = np.zeros_like(x)
    rise[w:-w] = x[2 * w:] - x[:-2 * w]
    cand = np.flatnonzero(rise > 0.5 * step)
    times = []
    for k in cand:
        lo, hi = max(k - 2 * w, 0), min(k + 2 * w + 1, x.size)
        if rise[k] < rise[lo:hi].max() or (rise[lo:hi] == rise[k]).sum() > 1 and k != lo + np.argmax(rise[lo:hi]):
            continue
        mid = 0.5 * (x[k - w] + x[k + w])
        seg = x[k - w:k + w + 1]
        m = np.flatnonzero((seg[:-1] < mid) & (seg[1:] >= mid))
        if m.size == 0:
            continue
        m = m[np.argmin(np.abs(m - w))]
        times.append(k - w + m + (mid - seg[m]) / (seg[m + 1] - seg[m]))
    return np.array(times)


def test_soundtrack_rising_edges_are_the_truth_edges_plus_lag(tiny):
    p, out, table = tiny
    track = io.read_audio(out / "C1.mp4")
    assert track.rate_hz == p.audio_rate_hz
    x = track.samples[:, 0].astype(float)
    assert abs(x.size - p.n_audio_samples) < 2048
    edges = pd.read_csv(out / "C1_edges.csv")
    rising = edges.t[edges.level_after == 1].to_numpy()
    expected = (rising + table["audio_lag_s"]) * p.audio_rate_hz
    expected = expected[(expected > 10) & (expected < x.size - 10)]
    found = rising_edges_samples(x, p.audio_gain)
    assert found.size == expected.size
    err = found - expected
    assert np.max(np.abs(err)) < 3.0
    assert abs(np.median(err)) < 1.0


def test_truth_files_agree_with_the_angle_law(tiny):
    p, out, table = tiny
    law = c1.angle_law(p)
    frames = pd.read_csv(out / "C1_frames.csv")
    assert list(frames.columns) == ["j", "t", "theta_rev", "omega_hz", "ias_hz"]
    assert len(frames) == p.n_frames
    np.testing.assert_allclose(frames.t, frame_times_s(p.n_frames, p.f_fr_hz), atol=1e-9)
    np.testing.assert_allclose(frames.theta_rev, law(frames.t.to_numpy()), atol=1e-9)
    # ias = |finite difference of the angle law over the frame period centred on t_j|
    t = frames.t.to_numpy()
    half = 0.5 / p.f_fr_hz
    fd = (law(t + half) - law(t - half)) * p.f_fr_hz
    np.testing.assert_allclose(frames.omega_hz, fd, atol=1e-7)
    np.testing.assert_allclose(frames.ias_hz, np.abs(fd), atol=1e-7)
    assert frames.omega_hz.max() <= 1e-9  # the fan turns at negative speed
    angle = pd.read_csv(out / "C1_angle.csv")
    assert np.allclose(np.diff(angle.t), 1e-3)
    np.testing.assert_allclose(angle.theta_rev, law(angle.t.to_numpy()), atol=1e-9)
    centre = pd.read_csv(out / "C1_centre.csv")
    assert list(centre.columns) == ["j", "t", "x_px", "y_px"]
    info = json.loads((out / "C1_params.json").read_text())
    assert info["f_sh_hz"] == pytest.approx(p.f_sh_hz)
    assert info["scan_direction"] == "rtl" and info["n_blades"] == 10 and info["n_holes"] == 6
    assert len(info["zebra_mark_widths_rev"]) == 36 and sum(info["zebra_mark_widths_rev"]) == pytest.approx(1.0)
    assert info["zebra_edge_count"] == len(pd.read_csv(out / "C1_edges.csv"))
    assert table == {"f_fr_hz": 30.0, "audio_lag_s": 0.127, "zebra_marks": 36}


def test_angle_law_is_the_integral_of_its_speed():
    p = c1.params_for("survishno2019")
    law = c1.angle_law(p)
    t = np.linspace(-0.5, p.duration_s + 0.5, 400_001)
    speed = law.speed_hz(t)
    integral = law(t[0]) + np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))))
    assert np.max(np.abs(integral - law(t))) < 1e-6  # trapezoid error, the law itself is closed-form
    assert law(np.array(0.0)) == pytest.approx(p.theta0_rev, abs=1e-15)
    # speeds: still start, always negative or zero, under f_fr / 2 (M1, M2 never alias) but blades and holes alias
    assert np.all(speed[(t > 0) & (t < 1.0)] == 0)
    assert np.max(speed) <= 0 and np.min(speed) > -p.f_fr_hz / 2
    assert -np.min(speed) * p.n_holes > p.f_fr_hz / 2


def test_presets_and_scale():
    full = c1.params_for("survishno2019")
    assert (full.width_px, full.height_px) == (1080, 1920)
    assert full.f_sh_hz == pytest.approx(35102.9, abs=0.1)
    assert 40 <= full.duration_s <= 42
    half = c1.params_for("survishno2019", scale=0.5)
    assert (half.width_px, half.height_px) == (540, 960)
    assert half.width_px / half.f_sh_hz * half.f_fr_hz == pytest.approx(0.923)
    assert half.orbit_px == pytest.approx(full.orbit_px / 2)
    tiny = c1.params_for("tiny", duration_s=2.0)
    assert tiny.duration_s == 2.0 and tiny.width_px % 2 == 0 and tiny.height_px % 2 == 0
    assert json.loads(json.dumps(dataclasses.asdict(full)))["speed_knots"][0] == [0.0, 0.0]
    with pytest.raises(ValueError):
        c1.params_for("nope")
    for bad in ({"scan_direction": "up"}, {"width_px": 127}, {"f_sh_hz": tiny.f_fr_hz * tiny.width_px * 0.9}):
        with pytest.raises(ValueError):
            dataclasses.replace(tiny, **bad)
    ltr = dataclasses.replace(tiny, scan_direction="ltr", n_blades=7)  # other contests: other counts
    assert ltr.scan_direction == "ltr"


def test_same_seed_same_video_other_seed_other_noise(tmp_path):
    p = c1.params_for("tiny", duration_s=1.5)
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        c1.generate(p, seed=seed, video_path=tmp_path / f"{name}.mp4", truth_dir=tmp_path / name)
    frames = {name: np.stack([img for _, _, img in io.iter_frames(tmp_path / f"{name}.mp4")]) for name in "abc"}
    audio = {name: io.read_audio(tmp_path / f"{name}.mp4").samples for name in "abc"}
    assert np.array_equal(frames["a"], frames["b"])
    assert np.array_equal(audio["a"], audio["b"])
    assert not np.array_equal(frames["a"], frames["c"])
    assert not np.array_equal(audio["a"], audio["c"])
    # frames do not depend on which other frames were rendered (noise drawn from (seed, j))
    r1, r2 = c1.renderer(p, 5), c1.renderer(p, 5)
    assert np.array_equal(r1.frame(30), (r2.frame(3), r2.frame(30))[1])


def test_rendered_frame_levels():
    p = c1.params_for("tiny")
    img = c1.renderer(p, 0).frame(0)
    assert img.dtype == np.uint8 and img.shape == (p.height_px, p.width_px, 3)
    assert 10 < np.median(img[:10]) < 30  # black is not zero
    white = img[int(p.centre_y_px) - 10:int(p.centre_y_px) + 10, int(p.centre_x_px) + int(0.35 * p.rotor_radius_px)]
    assert 200 < np.median(white) < 245  # the inner disc: white, not saturated


def test_other_scan_direction_and_blade_count_render_consistently():
    p = dataclasses.replace(c1.params_for("tiny"), scan_direction="ltr", n_blades=7, noise_std_dn=0.0)
    j = int(round(4.6 * p.f_fr_hz))
    gray = cv2.cvtColor(c1.renderer(p, 0).frame(j), cv2.COLOR_RGB2GRAY)
    res = blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction="ltr")
    tol = 0.3 / (2 * np.pi * 0.8 * p.rotor_radius_px)
    assert res.size == 2 * 7 and np.sqrt(np.mean(res ** 2)) < tol
    assert np.sqrt(np.mean(blade_edge_residuals_rev(p, gray, j, f_sh_hz=p.f_sh_hz, direction="rtl") ** 2)) > 5 * tol
