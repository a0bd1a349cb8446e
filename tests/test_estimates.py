"""The side estimates of C1.json / C1_centre.csv and C2.json's f_sh, scored against a synthetic truth."""

import csv
import io
import json

import numpy as np
from scoring_world import F_SH, c1_team, c2_team, frame_times, make_contest, make_references, write_csv

from harness import leaderboard
from harness.basis import load_references, load_truth
from harness.challenges.c1 import C1_ESTIMATE_METRICS
from harness.evaluate import score_submissions

C1_TRUTH = {"f_sh_hz": 4000.0, "scan_direction": "rtl", "n_blades": 10, "n_holes": 6}


def _world(tmp_path):
    contest = make_contest(tmp_path / "contest")
    (contest / "truth" / "C1_params.json").write_text(json.dumps({"preset": "test", **C1_TRUTH}))
    t = frame_times(300)
    write_csv(contest / "truth" / "C1_centre.csv", "j,t,x_px,y_px", [np.arange(300), t, 64 + 0 * t, 107 + 0 * t])
    subs = tmp_path / "subs"
    good = c1_team(subs, "good")
    (good / "C1.json").write_text(json.dumps({"f_sh_hz": 4040.0, "scan_direction": "rtl", "n_blades": 10,
                                              "n_holes": 6, "method": "x"}))
    write_csv(good / "C1_centre.csv", "t,x_px,y_px", [t, 67 + 0 * t, 111 + 0 * t])  # 3-4-5 px off
    wrong = c1_team(subs, "wrong")
    (wrong / "C1.json").write_text(json.dumps({"f_sh_hz": 3000.0, "scan_direction": "ltr", "n_blades": 5,
                                               "n_holes": 6.5}))
    write_csv(wrong / "C1_centre.csv", "t,x,y", [t, 64 + 0 * t, 108 + 0 * t])  # the short header, 1 px off
    c1_team(subs, "silent")                                                      # no C1.json: blank, no error
    c2_team(subs, "shutter", shutter_hz=F_SH * 1.02)
    refs = load_references(make_references(tmp_path / "references"))
    truth = load_truth(contest / "truth")
    return {r.team: r for r in score_submissions([subs], refs, truth)}, refs, truth


def test_known_answers_against_the_truth(tmp_path):
    recs, _, _ = _world(tmp_path)
    good, wrong, silent = recs["good"], recs["wrong"], recs["silent"]
    assert all(r.ok for r in recs.values())
    g = good.against["truth"]
    assert abs(g["f_sh_rel_err"] - 0.01) < 1e-12
    assert (g["direction_ok"], g["n_blades_ok"], g["n_holes_ok"]) == (True, True, True)
    assert abs(g["centre_rms_px"] - 5.0) < 1e-9
    assert good.submitted == {"f_sh_hz": 4040.0, "scan_direction": "rtl", "n_blades": 10, "n_holes": 6}
    w = wrong.against["truth"]
    assert abs(w["f_sh_rel_err"] + 0.25) < 1e-12 and (w["direction_ok"], w["n_blades_ok"]) == (False, False)
    assert w["n_holes_ok"] is None and any("n_holes must be a whole number" in n for n in wrong.notes)
    assert abs(w["centre_rms_px"] - 1.0) < 1e-9
    assert all(silent.against[b][m] is None for b in ("reference", "truth") for m in C1_ESTIMATE_METRICS)
    assert silent.notes == [] and silent.submitted == {}
    assert all(good.against["reference"][m] is None for m in C1_ESTIMATE_METRICS)  # references know none of it
    assert abs(recs["shutter"].against["truth"]["shutter_rel_err"] - 0.02) < 1e-12


def test_leaderboards_csv_and_json_carry_them(tmp_path):
    recs, _, _ = _world(tmp_path)
    records = list(recs.values())
    headers, rows = leaderboard.table(records, "c1")
    assert [h.split(" (")[0] for h in headers[7:12]] == ["f_sh err %", "direction", "blades", "holes",
                                                         "centre RMS px"]
    cells = {row[1]: row for row in rows}
    assert cells["good"][7:12] == ["- / +1", "- / right", "- / right", "- / right", "- / 5"]
    assert cells["wrong"][7:12] == ["- / -25", "- / wrong", "- / wrong", "- / -", "- / 1"]
    assert cells["silent"][7:12] == ["- / -"] * 5
    headers, rows = leaderboard.table(records, "c2")
    assert "f_sh err % (ref / truth)" in headers and rows[0][headers.index("f_sh err % (ref / truth)")] == "- / +2"
    table = {r["team"]: r for r in csv.DictReader(io.StringIO(leaderboard.to_csv(records)))}
    assert table["good"]["truth.direction_ok"] == "true" and table["wrong"]["truth.n_blades_ok"] == "false"
    assert table["silent"]["truth.f_sh_rel_err"] == "" and table["good"]["submitted.scan_direction"] == "rtl"
    doc = json.loads(json.dumps(leaderboard.scores_document(records), allow_nan=False))
    good = next(r for r in doc["records"] if r["team"] == "good")
    assert good["truth"]["n_blades_ok"] is True and good["submitted"]["n_blades"] == 10


def test_without_estimates_the_leaderboards_are_as_before(tmp_path):
    refs = load_references(make_references(tmp_path / "references"))
    c1_team(tmp_path / "subs", "a")
    headers, _ = leaderboard.table(score_submissions([tmp_path / "subs"], refs), "c1")
    assert headers == ["rank", "team", "E %", "RMS rev/s", "E 1 s %", "lag ms", "E at lag %", "status"]
