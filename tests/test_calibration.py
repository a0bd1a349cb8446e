"""Self-reported confidence: C1.csv's ias_sigma_hz, C1.json's f_sh_sigma_hz and E flag, C2.json's modes_sigma_hz,
read, checked and scored for calibration against a known truth."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scoring_world import MODES, c1_team, c2_team, frame_times, ias_profile, make_contest, make_references, \
    write_csv

from harness import challenges, leaderboard, scoring
from harness.basis import load_references, load_truth
from harness.challenges.c1 import (C1_CALIBRATION_METRICS, C1_CONFIDENCE_KEYS, C1_SIDE_KEYS, C1_SIGMA_COLUMNS,
                                   figure_calibration)
from harness.evaluate import score_submissions
from harness.submissions import load_team

ROOT = Path(__file__).resolve().parents[1]
SIGMA_HZ = 0.05
RNG_NOISE = np.random.default_rng(7).standard_normal(300)


def _sigma_team(subs: Path, name: str, noise_hz: np.ndarray, sigma_hz: float, claims: dict | None = None) -> Path:
    t = frame_times(300)
    write_csv(subs / name / "C1.csv", ",".join(C1_SIGMA_COLUMNS),
              [t, -(ias_profile(t) + noise_hz), np.full(t.size, sigma_hz)])
    if claims is not None:
        (subs / name / "C1.json").write_text(json.dumps(claims))
    return subs / name


@pytest.fixture(scope="module")
def scored(tmp_path_factory):
    root = tmp_path_factory.mktemp("calibration")
    contest = make_contest(root / "contest")
    (contest / "truth" / "C1_params.json").write_text(json.dumps({"preset": "test", "f_sh_hz": 4000.0}))
    subs = root / "subs"
    noise = SIGMA_HZ * RNG_NOISE
    _sigma_team(subs, "honest", noise, SIGMA_HZ,
                {"f_sh_hz": 4040.0, "f_sh_sigma_hz": 20.0, "expected_e": 1e-5, "expect_e_above_2pct": False})
    _sigma_team(subs, "overconfident", noise, SIGMA_HZ / 10, {"expect_e_above_2pct": True})
    _sigma_team(subs, "bad_claims", noise, SIGMA_HZ, {"f_sh_hz": 4000.0, "f_sh_sigma_hz": -1, "expected_e": "low",
                                                      "expect_e_above_2pct": "no"})
    c1_team(subs, "plain")
    sure = c2_team(subs, "sure_c2", modes={"direct": MODES["direct"] + 0.3, "shadow": MODES["shadow"] - 0.1})
    doc = json.loads((sure / "C2.json").read_text())
    (sure / "C2.json").write_text(json.dumps({**doc, "modes_sigma_hz": {"direct": 0.15, "shadow": 0.2}}))
    refs = load_references(make_references(root / "references"))
    truth = load_truth(contest / "truth")
    records = score_submissions([subs], refs, truth)
    return {(r.team, r.challenge): r for r in records}, records, refs, truth, noise


def test_coverage_is_the_share_of_frames_within_two_sigma(scored):
    recs, _, _, _, noise = scored
    honest = recs["honest", "c1"]
    expected = float(np.mean(np.abs(noise) <= 2 * SIGMA_HZ))
    assert 0.9 < expected < 0.99  # the noise drawn is an honest Gaussian of that sigma
    for basis in ("reference", "truth"):  # the reference of scoring_world is the exact profile
        assert honest.against[basis]["ias_cover_2sigma"] == pytest.approx(expected, abs=1e-12)
    over = recs["overconfident", "c1"].against["truth"]["ias_cover_2sigma"]
    assert over == pytest.approx(float(np.mean(np.abs(noise) <= 0.2 * SIGMA_HZ)), abs=1e-12) and over < 0.3
    plain = recs["plain", "c1"].against
    assert all(plain[b][m] is None for b in ("reference", "truth") for m in C1_CALIBRATION_METRICS)


def test_f_sh_z_and_the_e_flag(scored):
    recs = scored[0]
    honest, over = recs["honest", "c1"].against, recs["overconfident", "c1"].against
    assert honest["truth"]["f_sh_z"] == pytest.approx(2.0) and honest["reference"]["f_sh_z"] is None
    assert honest["truth"]["e_flag_ok"] is True      # said E <= 2 %, and it is
    assert over["truth"]["e_flag_ok"] is False       # said E > 2 %, and it is not
    assert recs["honest", "c1"].submitted["f_sh_sigma_hz"] == 20.0


def test_malformed_confidence_claims_are_notes_not_rejections(scored):
    rec = scored[0]["bad_claims", "c1"]
    assert rec.ok and rec.against["truth"]["f_sh_z"] is None and rec.against["truth"]["e_flag_ok"] is None
    notes = " | ".join(rec.notes)
    for reason in ("C1.json: f_sh_sigma_hz must be a positive number (Hz), not -1: not scored",
                   'C1.json: expected_e must be a number >= 0 (a fraction), not "low": not scored',
                   'C1.json: expect_e_above_2pct must be true or false, not "no": not scored'):
        assert reason in notes


def test_c2_z_scores(scored):
    m = scored[0]["sure_c2", "c2"].against["truth"]
    assert m["direct_z"] == pytest.approx(0.3 / 0.15) and m["shadow_z"] == pytest.approx(-0.1 / 0.2)
    assert scored[0]["sure_c2", "c2"].against["reference"]["direct_z"] == pytest.approx(2.0)


def test_the_leaderboard_shows_calibration_only_when_some_team_gives_it(scored, tmp_path):
    _, records, refs, truth, _ = scored
    headers, rows = leaderboard.table(records, "c1")
    col = headers.index("within 2 sigma % (ref / truth)")
    cells = {row[1]: row[col] for row in rows}
    pct = f"{100 * scored[0]['honest', 'c1'].against['truth']['ias_cover_2sigma']:.3g}"
    assert cells["honest"] == f"{pct} / {pct}" and cells["plain"] == "- / -"
    assert "E > 2 % flag (ref / truth)" in headers and "f_sh z (ref / truth)" in headers
    c2_headers, _ = leaderboard.table(records, "c2")
    assert "direct z (ref / truth)" in c2_headers
    plain = score_submissions([c1_team(tmp_path / "subs", "a").parent], refs, truth)
    assert not any("sigma" in h or "z (" in h for h in leaderboard.table(plain, "c1")[0])


def test_the_report_draws_the_error_against_the_two_sigma_band(scored, tmp_path):
    _, records, refs, truth, _ = scored
    assert "c1-calibration" in {f.ident for f in challenges.get("c1").figures([], [refs, truth], 8)}
    uri = figure_calibration(records, [refs, truth], best=2)
    assert uri.startswith("data:image/png;base64,") and len(uri) > 1000
    plain = score_submissions([c1_team(tmp_path / "subs", "a").parent], refs, truth)
    assert figure_calibration(plain, [refs, truth]) is None  # no team gives a sigma: nothing to draw


@pytest.mark.parametrize("row, reason", [
    ("0.1,9.0,0", "C1.csv: row 5, column ias_sigma_hz: 0 is not a positive number"),
    ("0.1,9.0,-0.2", "C1.csv: row 5, column ias_sigma_hz: -0.2 is not a positive number"),
    ("0.1,9.0,wide", "C1.csv: row 5, column ias_sigma_hz: 'wide' is not a number"),
    ("0.1,9.0,nan", "C1.csv: row 5, column ias_sigma_hz: nan is not a finite number"),
    ("0.1,9.0", "C1.csv: row 5 has 2 fields, expected 3"),
])
def test_a_malformed_sigma_rejects_the_c1_entry_with_one_line(tmp_path, row, reason):
    lines = ["t,ias_hz,ias_sigma_hz"] + [f"{j / 30},{ias_profile(j / 30)},0.05" for j in range(300)]
    lines[4] = row
    (tmp_path / "team").mkdir()
    (tmp_path / "team" / "C1.csv").write_text("\n".join(lines) + "\n")
    got = load_team(tmp_path / "team").rejected["c1"]
    assert got.startswith(reason) and "\n" not in got


def test_a_three_field_header_must_name_the_sigma_column(tmp_path):
    (tmp_path / "team").mkdir()
    (tmp_path / "team" / "C1.csv").write_text("t,ias_hz,sigma\n0,1,0.1\n0.033,1,0.1\n")
    got = load_team(tmp_path / "team").rejected["c1"]
    assert got.startswith("C1.csv: header is 't,ias_hz,sigma', expected 't,ias_hz,ias_sigma_hz'")


def test_the_format_doc_lists_every_c1_json_key_and_the_sigma_header():
    doc = (ROOT / "docs" / "submission-format.md").read_text()
    section = doc.split("## `C1.json` (optional)", 1)[1].split("\n## ", 1)[0]
    keys = re.findall(r"^\| `(\w+)` \|", section, flags=re.M)
    assert keys == [*C1_SIDE_KEYS, *C1_CONFIDENCE_KEYS]
    assert f"`{','.join(C1_SIGMA_COLUMNS)}`" in doc


@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(1e-3, 1e3)), min_size=1, max_size=50),
       st.floats(0.1, 5), st.floats(0.1, 5))
def test_coverage_grows_with_the_band_and_an_error_on_its_edge_is_inside(pairs, k1, k2):
    err, sigma = np.array(pairs).T
    lo, hi = sorted((k1, k2))
    assert scoring.coverage(err, sigma, lo) <= scoring.coverage(err, sigma, hi)
    assert scoring.coverage(err, np.abs(err) / hi + 1e-12, hi) == 1.0
    assert 0.0 <= scoring.coverage(err, sigma, lo) <= 1.0
