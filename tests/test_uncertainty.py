"""Intervals and ranking stability on scored records (harness.uncertainty), the C2 mode intervals, the reference's
share, and what scores.json and leaderboard.csv carry of them."""

import json

import numpy as np
import pytest
from scoring_world import c1_team, c2_team, frame_times, ias_profile, make_contest, make_references

from harness import leaderboard
from harness.basis import Basis, load_references, load_truth
from harness.challenges.c1 import reference_e_estimate
from harness.evaluate import score_submissions
from harness.uncertainty import assess

N = 600  # 20 s at 30 fps


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("unc")
    refs = load_references(make_references(root / "references", n=N, noise=0.02))
    truth = load_truth(make_contest(root / "contest", n=N) / "truth")
    subs = root / "subs"
    t = frame_times(N)
    rng = np.random.default_rng(0)
    wobble = np.convolve(rng.normal(0, 0.15, N + 20), np.ones(21) / np.sqrt(21), "valid")  # correlated in time
    c1_team(subs, "same1", ias_profile(t) + wobble, n=N)
    c1_team(subs, "same2", ias_profile(t) + wobble, n=N)
    c1_team(subs, "worse", ias_profile(t) + 3 * np.roll(wobble, 200), n=N)
    c2_team(subs, "tracked", track=True, n=N, track_bias_hz=0.1)
    c2_team(subs, "bare")
    sigma = subs / "sigma"
    sigma.mkdir()
    (sigma / "C2.json").write_text(json.dumps({"modes_hz": {"direct": 58.7, "shadow": 55.0},
                                               "modes_sigma_hz": {"direct": 0.05, "shadow": 0.2}}))
    return refs, truth, subs


def scored(world, seed=1):
    refs, truth, subs = world
    records = score_submissions([subs], refs, truth)
    return records, assess(records, [refs, truth], seed=seed, samples=500)


def by_team(records, team):
    return next(r for r in records if r.team == team)


def test_identical_teams_share_a_group_and_intervals_hold_the_point(world):
    records, a = scored(world)
    s1, s2, worse = (by_team(records, t) for t in ("same1", "same2", "worse"))
    for r in (s1, s2, worse):
        for basis in ("reference", "truth"):
            m = r.against[basis]
            assert m["e_lo"] <= m["e"] <= m["e_hi"] and m["rms_hz_lo"] <= m["rms_hz"] <= m["rms_hz_hi"]
            assert m["e_closeup_lo"] <= m["e_closeup_hi"]
    assert s1.ranking["truth"]["group"] == s2.ranking["truth"]["group"] == 1
    assert worse.ranking["truth"]["group"] == 2
    stab = a.stability[("c1", "truth")]
    assert stab.block_frames * stab.period_s >= 1.0 - 1e-9  # at least a second
    i, j = (stab.teams.index(r) for r in (s1, s2))
    assert stab.p_better[i, j] == 0.5
    assert "moving-block bootstrap" in s1.intervals["e"]


def test_the_same_seed_gives_the_same_numbers(world):
    first = [r.to_json() for r in scored(world, seed=5)[0]]
    again = [r.to_json() for r in scored(world, seed=5)[0]]
    other = [r.to_json() for r in scored(world, seed=6)[0]]
    assert first == again and first != other


def test_the_reference_share_ties_teams_with_the_best(world):
    records, a = scored(world)
    share = a.shares["c1"]
    assert share["method"] == "the reference's E against the truth" and share["value"] > 0
    s1, worse = by_team(records, "same1"), by_team(records, "worse")
    assert s1.ranking["reference"]["tied_with_best"] and not worse.ranking["reference"]["tied_with_best"]
    text = leaderboard.render_narrow(records, shares=a.shares)
    assert "reference's own error: E %" in text and max(map(len, text.splitlines())) <= leaderboard.CONSOLE_WIDTH


def test_c2_mode_intervals_from_sigma_from_the_track_or_none(world):
    records, _ = scored(world)
    sig, tracked, bare = (by_team(records, t) for t in ("sigma", "tracked", "bare"))
    m = sig.against["reference"]
    assert m["shadow_err_hz_hi"] - m["shadow_err_hz_lo"] == pytest.approx(2 * 1.96 * 0.2)
    assert "modes_sigma_hz" in sig.intervals["direct_err_hz"]
    t = tracked.against["reference"]
    assert t["direct_err_hz_lo"] < t["direct_err_hz"] < t["direct_err_hz_hi"]  # the track's noise is the reference's
    assert "segments" in tracked.intervals["direct_err_hz"]
    assert bare.intervals["direct_err_hz"].startswith("none") and "direct_err_hz_lo" not in bare.against["reference"]


def test_csv_and_scores_json_carry_the_intervals_and_the_bootstrap(world):
    records, a = scored(world)
    cols = leaderboard.csv_columns(records)
    assert {"reference.e_lo", "reference.e_hi", "truth.rms_hz_hi", "reference.rank_median",
            "truth.group"} <= set(cols)
    doc = leaderboard.scores_document(records, {}, a)
    unc = doc["uncertainty"]
    assert unc["seed"] == 1 and unc["samples"] == 500
    assert unc["challenges"]["c1"]["truth"]["block_s"] >= 1.0 - 1e-6
    json.dumps(doc, allow_nan=False)


def test_the_reference_estimate_from_its_own_data():
    ias = np.full(100, 10.0)
    meta = {"edges": {"step_fs": 0.5, "noise_fs": 0.0}, "geometry": {"fit_residual_rev": 1e-3},
            "audio": {"rate_hz": 48000}, "f_fr_hz": 30.0}
    # 2 s_res^2 f_fr^2 / ias^2
    assert reference_e_estimate(ias, meta) == pytest.approx(2 * 1e-6 * 900 / 100)
    meta["geometry"]["fit_residual_rev"], meta["edges"]["noise_fs"] = 0.0, 0.05
    s_t = 0.05 / 0.5 / 48000
    assert reference_e_estimate(ias, meta) == pytest.approx(2 * s_t ** 2 * 900)
    del meta["geometry"]["fit_residual_rev"]
    assert reference_e_estimate(ias, meta) is None


def test_no_truth_no_meta_no_share(world, tmp_path):
    refs, _, subs = world
    records = score_submissions([subs], refs)
    a = assess(records, [refs], samples=100)
    assert "c1" not in a.shares  # make_references writes no meta.json


def test_each_basis_ranks_in_its_own_order():
    """A team better against the reference but worse against the truth leads only the reference's groups."""
    from harness.evaluate import TeamScore
    from harness.scoring import RatioTerms

    n, rng = 300, np.random.default_rng(0)
    small, large = 1e-4 * rng.random(n), 4e-4 * rng.random(n)
    records = []
    for team, nums in (("a", {"reference": small, "truth": large}), ("b", {"reference": large, "truth": small})):
        r = TeamScore(team, team, "c1")
        for basis, num in nums.items():
            r.against[basis] = {"e": float(num.sum() / n)}
            r.terms[basis] = {"e": RatioTerms(num, np.ones(n), period_s=1 / 30)}
        records.append(r)
    a = assess(records, [Basis("reference"), Basis("truth")], samples=200)
    assert [r.team for r in a.stability[("c1", "reference")].teams] == ["a", "b"]
    assert [r.team for r in a.stability[("c1", "truth")].teams] == ["b", "a"]
    assert records[1].ranking["truth"] == {**records[1].ranking["truth"], "rank": 1, "group": 1}
    assert records[0].ranking["truth"]["group"] == 2
