"""``harness rank``: the three schemes over the cells of a sweep, their agreement, the bootstrap over cases."""

import csv
import json

import numpy as np
import pytest
from harness_cli import run_harness

from harness import ranking


def write_sweep(path, e: np.ndarray, failed=()):
    """A sweep.csv: one row per cell x entrant, C1 E against the truth and the reference, some runs failed."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cell_id", "entrant", "challenge", "status", "e_vs_truth", "e_vs_reference", "wall_s"])
        for c in range(e.shape[0]):
            for k in range(e.shape[1]):
                bad = (c, k) in failed
                w.writerow([f"cell{c:02d}", f"team{k}", "c1", "timeout" if bad else "ok",
                            "" if bad else e[c, k], "" if bad else e[c, k] * 1.1, 1.0])
    return path


@pytest.fixture
def sweep(tmp_path):
    rng = np.random.default_rng(0)
    base = np.array([0.01, 0.02, 0.021, 0.4])  # team0 best, team1 ~ team2, team3 worst
    e = base * np.exp(rng.normal(0, 0.2, size=(20, 4)))
    return write_sweep(tmp_path / "sweep.csv", e, failed={(3, 0)})


def test_rank_on_the_cells_of_a_sweep_gives_three_schemes_and_their_agreement(sweep, tmp_path, capsys):
    done = run_harness("rank", sweep, "--out", tmp_path / "out", capsys=capsys)
    assert done.returncode == 0, done.stderr
    doc = json.loads((tmp_path / "out" / "ranking.json").read_text())
    c1 = doc["challenges"]["c1"]
    assert c1["metric"] == "e_vs_truth" and len(c1["cases"]) == 20 and c1["entrants"] == [f"team{k}" for k in range(4)]
    assert set(c1["ranks"]) == set(ranking.SCHEMES)
    for scheme in ("median-then-rank", "rank-then-mean"):
        assert c1["ranks"][scheme][0] == 1 and c1["ranks"][scheme][3] == 4
    # team0's failed cell counts as team3's E there: its mean is no longer the best
    assert c1["ranks"]["mean-then-rank"][0] > 1 and c1["ranks"]["mean-then-rank"][3] == 4
    assert c1["agreement"]["mean-then-rank vs rank-then-mean"] < 1
    assert c1["missing"] == [1, 0, 0, 0]
    assert c1["wins"] == [3, 1, 1, 0]  # over 20 cells, Holm-corrected: team1 and team2 cannot be told apart
    assert len(c1["agreement"]) == 6 and all(-1 <= t <= 1 for t in c1["agreement"].values())
    assert c1["bootstrap"]["rank-then-mean"]["rank_lo"][3] == 4
    assert "Kendall's tau between schemes" in done.stdout and "test-based" in done.stdout
    assert max(map(len, done.stdout.splitlines())) <= 120  # the terminal's table has short headers
    md = (tmp_path / "out" / "ranking.md").read_text()
    assert md.startswith("# Ranking over cases") and "| test-based" in md


def test_rank_is_deterministic_with_its_seed(sweep, tmp_path, capsys):
    docs = []
    for k, seed in enumerate((7, 7, 8)):
        run_harness("rank", sweep, "--out", tmp_path / f"o{k}", "--seed", seed, "--bootstrap", 200, capsys=capsys)
        docs.append(json.loads((tmp_path / f"o{k}" / "ranking.json").read_text()))
    assert docs[0] == docs[1]
    assert docs[0]["challenges"]["c1"]["bootstrap"] != docs[2]["challenges"]["c1"]["bootstrap"] or \
        docs[0]["seed"] != docs[2]["seed"]


def test_rank_names_a_metric_no_row_has(sweep, tmp_path, capsys):
    done = run_harness("rank", sweep, "--out", tmp_path / "o", "--metric", "nope", capsys=capsys)
    assert done.returncode == 2 and "nope" in done.stderr and "e_vs_reference" in done.stderr


def test_rank_refuses_a_csv_without_the_long_columns(tmp_path, capsys):
    bad = tmp_path / "wide.csv"
    bad.write_text("team,e\na,0.1\n")
    done = run_harness("rank", bad, "--out", tmp_path / "o", capsys=capsys)
    assert done.returncode == 2 and "wide.csv" in done.stderr and "cell_id" in done.stderr


def test_holm_and_wilcoxon_known_answers():
    assert ranking.holm(np.array([0.01, 0.04, 0.03])) == pytest.approx([0.03, 0.06, 0.06])
    values = np.array([[1.0, 2.0, 2.0]] * 8) + np.arange(8)[:, None] * 0.01
    n_wins, p = ranking.wins(values)
    assert list(n_wins) == [2, 0, 0]  # 8 cases, always better: one-sided p = 1/256, Holm over 2 pairs tested
    assert np.isnan(p[1, 2]) and np.isnan(p[2, 1])  # equal on every case: no test


def test_several_scores_json_are_cases(tmp_path):
    rows = []
    for c in range(3):
        records = [{"team": t, "challenge": "c1", "status": "ok", "reference": {"e": e}}
                   for t, e in (("a", 0.01 * (c + 1)), ("b", 0.05))]
        rows += ranking.rows_of_scores(records, f"case{c}")
    cases, entrants, values = ranking.case_matrix(rows, "e_vs_reference")
    assert cases == ["case0", "case1", "case2"] and entrants == ["a", "b"]
    assert list(ranking.schemes(values)["rank-then-mean"]) == [1, 2]
    assert ranking.case_column("rms_hz", "truth") == "rms_vs_truth_hz"  # as sweep.csv names it
    assert ranking.case_column("mean_rel_mode_err", "reference") == "mean_rel_mode_err_vs_reference"


def test_rank_refuses_the_same_input_twice(sweep, tmp_path, capsys):
    done = run_harness("rank", sweep, sweep, "--out", tmp_path / "o", capsys=capsys)
    assert done.returncode == 2 and "given twice" in done.stderr and "sweep.csv" in done.stderr
