"""The variant contests (``docs/variants.md``): other cameras, fans and beams, and every baseline on them.

Each variant (``ltr60``, ``noisy``, ``pal25``) is checked in three ways:

- its parameters, at the demo scale and in its quick ``-tiny`` form, are
  physically sensible (the singular marks never alias, the C2 shaker starts at
  exactly ``2 f_fr`` and its aliased frequency stays below ``f_fr / 2``) and
  really differ from the SURVISHNO preset where the issue asks them to;
- the ``-tiny`` contest, synthesised once for this module, has a truth that is
  consistent with what was asked (frame times at the variant's frame rate,
  scan direction, blade count, modes) and with its video;
- every baseline, run on the ``-tiny`` mute videos, meets bounds set from
  measurement (figures in ``docs/variants.md``) which a solver that assumes the
  SURVISHNO camera (scan right to left, ``f_sh = 30 N_C / 0.923``) fails:
  that is checked too, with such solvers made by patching the baselines'
  estimators.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness import io
from harness.contest import load_contest
from harness.synth import c1, c2, contest
from harness.conventions import SURVISHNO_READOUT_FRACTION

import solver_targets as matrix

ROOT = Path(__file__).resolve().parents[1]



VARIANTS = matrix.VARIANTS
TINY = tuple(f"{v}-tiny" for v in VARIANTS)
C1_SOLVERS = ("c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive")
SEED = 0

#: What each variant asks for (docs/variants.md): camera, fan, C2 modes and the {S, N} that unfolds them.
EXPECT = {
    "ltr60": {"f_fr_hz": 60.0, "scan": "ltr", "blades": 7, "holes": 5, "modes": (123.4, 126.9), "sn": (1, 2)},
    "noisy": {"f_fr_hz": 30.0, "scan": "rtl", "blades": 12, "holes": 4, "modes": (57.4, 53.6), "sn": (-1, 2)},
    "pal25": {"f_fr_hz": 25.0, "scan": "ltr", "blades": 8, "holes": 3, "modes": (47.3, 44.1), "sn": (-1, 2)},
}

#: Test bounds on the -tiny contests (seed 0), 6 to 10 times the largest measured figure (docs/variants.md):
#: E (a fraction) per C1 baseline; the C1 solvers' f_sh within 1 %; C2 modes within 0.12 Hz, f_sh within 1 %.
C1_BOUND_E = {"c1_best": 1e-5, "c1_single_frame": 2e-4, "c1_frame_to_frame": 1e-3, "c1_recursive": 5e-5}
C1_BOUND_F_SH_REL = 0.01
C2_BOUND_MODE_HZ, C2_BOUND_F_SH_REL = 0.12, 0.01


def variant_of(preset: str) -> str:
    return preset.removesuffix("-tiny")


# ------------------------------------------------------------------------------------------ parameters


def test_presets_are_the_same_everywhere():
    assert set(contest.PRESETS) == set(c1.PRESETS) == set(c2.PRESETS)
    for v in VARIANTS:
        assert v in contest.PRESETS and f"{v}-tiny" in contest.PRESETS


@pytest.mark.parametrize("preset", VARIANTS + TINY)
def test_c1_params_sensible_and_as_asked(preset):
    p = c1.params_for(preset)
    want = EXPECT[variant_of(preset)]
    assert (p.f_fr_hz, p.scan_direction, p.n_blades, p.n_holes) == (want["f_fr_hz"], want["scan"], want["blades"],
                                                                    want["holes"])
    assert p.f_sh_hz == pytest.approx(p.f_fr_hz * p.width_px / p.shutter_ratio)
    assert p.width_px / p.f_sh_hz < 1.0 / p.f_fr_hz  # the scan lasts less than a frame period
    t = np.arange(0.0, p.duration_s, 1e-3)
    speed = np.abs(c1.angle_law(p).speed_hz(t))
    # singular marks never alias (< f_fr / 2, with a margin), while the blades do; a fast fan: 0.43-0.45 f_fr
    assert 0.42 * p.f_fr_hz < speed.max() < 0.46 * p.f_fr_hz
    assert speed.max() * p.n_blades > p.f_fr_hz
    assert p.speed_knots[-1][0] <= p.duration_s + 1e-9
    assert speed[: int(0.4 / 1e-3)].max() == 0.0  # a still start


@pytest.mark.parametrize("preset", ["readout70", "readout70-tiny"])
def test_readout70_is_one_phone_reading_out_in_70_percent_of_a_frame(preset):
    p1, p2 = c1.params_for(preset), c2.params_for(preset)
    base = "survishno2019" if preset == "readout70" else "tiny"
    for p in (p1, p2):
        assert (p.f_fr_hz, p.scan_direction) == (30.0, "rtl")
        assert p.f_fr_hz * p.width_px / p.f_sh_hz == pytest.approx(0.70)  # outside C2's own prior [0.85, 1]
    # the same fan, beam and shaker as the SURVISHNO contest (tiny for the quick form): only the readout differs
    assert (p1.n_blades, p1.speed_knots[:3]) == (c1.params_for(base).n_blades, c1.params_for(base).speed_knots[:3])
    assert (p2.mode_direct_hz, p2.mode_shadow_hz) == (58.6, 55.0)


def test_c1_variants_differ_from_survishno():
    ref = c1.params_for("survishno2019")
    ltr60, noisy, pal25 = (c1.params_for(v) for v in VARIANTS)
    assert ltr60.shutter_ratio != ref.shutter_ratio and pal25.shutter_ratio != ref.shutter_ratio
    assert np.abs(np.asarray(ltr60.speed_knots)[:, 1]).max() > 1.8 * np.abs(np.asarray(ref.speed_knots)[:, 1]).max()
    assert noisy.noise_std_dn >= 3 * ref.noise_std_dn
    assert noisy.orbit_px / noisy.scale >= 2.5 * ref.orbit_px and noisy.ellipse_rel >= 3 * ref.ellipse_rel
    assert noisy.odd_ratio > 1 > ref.odd_ratio  # a longer odd mark
    assert len({p.zebra_marks for p in (ref, noisy, pal25)}) == 3


@pytest.mark.parametrize("preset", VARIANTS + TINY)
def test_c2_params_sensible_and_as_asked(preset):
    p = c2.params_for(preset)
    want = EXPECT[variant_of(preset)]
    assert (p.f_fr_hz, p.scan_direction, p.mode_direct_hz, p.mode_shadow_hz) == (want["f_fr_hz"], want["scan"],
                                                                                 *want["modes"])
    assert p.f_sh_hz >= p.f_fr_hz * p.width_px
    f = c2.shaker_frequency_hz(p, np.arange(0.0, p.duration_s, 1e-3))
    assert f[0] == 2 * p.f_fr_hz  # exactly: the beam looks still but snake-shaped
    assert np.abs(f - 2 * p.f_fr_hz).max() < 0.35 * p.f_fr_hz  # aliased far below f_fr / 2
    for mode in want["modes"]:
        assert f.min() + 0.5 < mode < f.max() - 0.5  # the sweep crosses each resonance
        assert matrix.expected_sn(mode, p.f_fr_hz) == want["sn"]
    if variant_of(preset) == "pal25":  # another beam: clamp on the left, the shadow above
        assert p.clamp_x_px < p.tip_x_px and p.shadow_dy_px < 0


def test_expected_sn():
    assert matrix.expected_sn(58.6, 30.0) == (-1, 2)
    assert matrix.expected_sn(123.4, 60.0) == (1, 2)
    assert matrix.expected_sn(31.0, 30.0) == (1, 1)


# ------------------------------------------------------------------------------------------ tiny contests


@pytest.fixture(scope="module")
def contests(synthetic_contest):
    return {p: synthetic_contest(p, seed=SEED) for p in TINY}


@pytest.mark.slow
@pytest.mark.parametrize("preset", TINY)
def test_truth_consistent(contests, preset):
    folder, want = contests[preset], EXPECT[variant_of(preset)]
    spec = load_contest(folder)
    f_fr = want["f_fr_hz"]
    assert spec.challenge("c1").f_fr_hz == f_fr and spec.challenge("c2").f_fr_hz == f_fr
    truth = folder / "truth"
    frames = np.genfromtxt(truth / "C1_frames.csv", delimiter=",", names=True)
    assert np.allclose(frames["t"], frames["j"] / f_fr, atol=1e-9)
    params = json.loads((truth / "C1_params.json").read_text())
    assert (params["scan_direction"], params["n_blades"], params["n_holes"]) == (want["scan"], want["blades"],
                                                                                want["holes"])
    assert params["f_sh_hz"] == pytest.approx(f_fr * params["width_px"] / params["shutter_ratio"])
    info = io.probe(spec.challenge("c1").mute_video)
    assert info.fps_hz == pytest.approx(f_fr) and info.n_frames == len(frames)
    assert (info.width, info.height) == (params["width_px"], params["height_px"])
    c2_frames = np.genfromtxt(truth / "C2_frames.csv", delimiter=",", names=True)
    c2_params = json.loads((truth / "C2_params.json").read_text())
    assert np.allclose(c2_frames["t"], c2_frames["j"] / f_fr, atol=1e-9)
    assert c2_frames["f_hz"][0] == pytest.approx(2 * f_fr, abs=1e-9)
    assert c2_params["scan_direction"] == want["scan"]
    assert (c2_params["modes"]["direct"]["f_hz"], c2_params["modes"]["shadow"]["f_hz"]) == want["modes"]
    assert io.probe(spec.challenge("c2").mute_video).n_frames == len(c2_frames)


# ------------------------------------------------------------------------------------------ baselines


def c1_failures(row: dict) -> list[str]:
    """Why a C1 row misses the test bounds (empty: it meets them)."""
    out = []
    if row["e"] is None or not row["e"] <= C1_BOUND_E[row["solver"]]:
        out.append(f"E {row['e']} > {C1_BOUND_E[row['solver']]} ({row['why']})")
    if row["f_sh_hz"] is None or not abs(row["f_sh_hz"] / row["true_f_sh_hz"] - 1) <= C1_BOUND_F_SH_REL:
        out.append(f"f_sh {row['f_sh_hz']} (true {row['true_f_sh_hz']:.1f})")
    if row["direction"] != row["true_direction"]:
        out.append(f"scan {row['direction']} (true {row['true_direction']})")
    if (row["blades"], row["holes"]) != (row["true_blades"], row["true_holes"]):
        out.append(f"blades, holes {row['blades']}, {row['holes']}")
    return out


def c2_failures(row: dict) -> list[str]:
    """Why a C2 row misses the test bounds."""
    if row["mode_err_hz"] is None:
        return [row["why"]]
    out = [f"{v} off by {e:+.3f} Hz" for v, e in row["mode_err_hz"].items() if not abs(e) <= C2_BOUND_MODE_HZ]
    if row["f_sh_rel"] is None or not abs(row["f_sh_rel"]) <= C2_BOUND_F_SH_REL:
        out.append(f"f_sh off by {row['f_sh_rel']}")
    if row["sn"] != row["true_sn"]:
        out.append(f"{{S, N}} {row['sn']} (true {row['true_sn']})")
    if row["direction"] != row["true_direction"]:
        out.append(f"scan {row['direction']} (true {row['true_direction']})")
    return out


def run_rows(folder: Path, solvers, runs_dir: Path) -> dict[str, dict]:
    runs = matrix.run_solvers(folder, list(solvers), runs_dir, direct=True)
    return {r["solver"]: r for r in matrix.score_runs(runs, folder / "truth")}


@pytest.fixture(scope="module")
def rows(contests, tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    return {p: run_rows(folder, matrix.DEFAULT_SOLVERS, runs / p) for p, folder in contests.items()}


@pytest.mark.slow
@pytest.mark.parametrize("solver", C1_SOLVERS)
@pytest.mark.parametrize("preset", TINY)
def test_c1_baseline_on_variant(rows, preset, solver):
    row = rows[preset][solver]
    assert c1_failures(row) == []
    assert row["pass"]  # the target too


@pytest.mark.slow
@pytest.mark.parametrize("preset", TINY)
def test_c2_baseline_on_variant(rows, preset):
    row = rows[preset]["c2_unfold"]
    assert c2_failures(row) == []
    assert row["pass"]


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["tiny", "ltr60-tiny"])
def test_baselines_read_a_video_stored_as_the_phone_writes_it(synthetic_contest, tmp_path, preset):
    """--storage sensor: landscape sensor frames plus a display rotation (270 for rtl, 90 for ltr), the same bounds."""
    folder = synthetic_contest(preset, seed=SEED, storage="sensor")
    spec = load_contest(folder)
    params = json.loads((folder / "truth" / "C1_params.json").read_text())
    info = io.probe(spec.challenge("c1").mute_video)
    assert info.rotation_deg == params["stored_rotation_deg"] == (270 if params["scan_direction"] == "rtl" else 90)
    assert (info.coded_width, info.coded_height) == (params["height_px"], params["width_px"])
    assert (info.width, info.height) == (params["width_px"], params["height_px"])
    rows = run_rows(folder, matrix.DEFAULT_SOLVERS, tmp_path / "runs")
    for solver in C1_SOLVERS:
        row = dict(rows[solver], solver=solver)
        assert c1_failures(row) == [], solver
    assert c2_failures(rows["c2_unfold"]) == []


# ------------------------------------------------------------------------------------------ broken solvers


def _survishno_f_sh(track, geo, fits, direction):
    return 30.0 * geo.width / SURVISHNO_READOUT_FRACTION, {}


@pytest.mark.slow
@pytest.mark.parametrize("assume", ["rtl", "f_sh"])
@pytest.mark.parametrize("preset", ["ltr60-tiny", "pal25-tiny"])
def test_c1_bounds_fail_a_solver_assuming_the_survishno_camera(contests, tmp_path, monkeypatch, preset, assume):
    from solvers.lib import c1_pipeline

    if assume == "rtl":
        monkeypatch.setattr(c1_pipeline, "estimate_direction", lambda track, fits: ("rtl", {}))
    else:
        monkeypatch.setattr(c1_pipeline, "estimate_f_sh", _survishno_f_sh)
    broken = run_rows(contests[preset], C1_SOLVERS, tmp_path)
    for solver in C1_SOLVERS:
        assert c1_failures(broken[solver]), solver


@pytest.mark.slow
@pytest.mark.parametrize("preset", TINY)
def test_c1_frame_to_frame_bound_fails_a_feature_unwrapped_modulo_a_blade(contests, tmp_path, monkeypatch, preset):
    """The singular feature unwrapped modulo ``1/B`` (as a blade): aliased by the wagon wheel, E 0.8-0.9."""
    from solvers import c1_frame_to_frame

    monkeypatch.setattr(c1_frame_to_frame, "unwrap_period_rev", lambda geo: 1.0 / geo.n_blades)
    row = run_rows(contests[preset], ["c1_frame_to_frame"], tmp_path)["c1_frame_to_frame"]
    assert c1_failures(row)


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["ltr60-tiny", "pal25-tiny"])
def test_c2_bounds_fail_a_solver_assuming_rtl(contests, tmp_path, monkeypatch, preset):
    from solvers.lib import c2_core

    search = c2_core.search  # rtl whatever the solver asks (it takes C1's scan direction when it can)
    monkeypatch.setattr(c2_core, "search", lambda *args, **kw: search(*args, **{**kw, "directions": ("rtl",)}))
    row = run_rows(contests[preset], ["c2_unfold"], tmp_path)["c2_unfold"]
    assert c2_failures(row) and not row["pass"]


# ------------------------------------------------------------------------------- a known failure, fixed


@pytest.mark.slow
def test_c1_baselines_on_a_strong_ellipse(synthetic_contest, tmp_path):
    """A 6 % ellipse (noisy-tiny at scale 0.2, seed 0): once a known failure (direction vote -0.23,
    f_sh 3 077 Hz for 7 021, E 32 % / 32 % / 62 %), fixed by sampling the singular mark's rings on
    the rotor's plane (docs/variants.md, "A strong ellipse")."""
    folder = synthetic_contest("noisy-tiny", seed=SEED, scale=0.2, challenges=("c1",))
    rows_ = run_rows(folder, C1_SOLVERS, tmp_path / "runs")
    assert all(not c1_failures(rows_[s]) for s in C1_SOLVERS)
