"""The paper's Table 2: bands, layout, edges, and the command from scores.json or a submissions folder."""

import json

import pytest
from scoring_world import c1_team, frame_times, ias_profile, make_references, run_harness

from harness.errors import HarnessError
from harness.table2 import baselines_note, distribution, from_records, of_records, render

# the paper's 13 contributions: 4 above 50 %, 3 in 10-50 %, 2 in 2-10 %, 4 below 2 % (best 1.2-1.4 %)
PAPER_E = [0.9, 0.7, 0.6, 0.55, 0.4, 0.2, 0.12, 0.08, 0.03, 0.014, 0.013, 0.012, 0.012]


def test_the_paper_distribution_in_the_paper_layout():
    text = render({"reference": distribution(PAPER_E)})
    lines = [" ".join(line.split()) for line in text.splitlines() if line.strip()]
    assert lines == [
        "total number of contributions 13",
        "contributions with E > 50% 4",
        "contributions with 10% < E < 50% 3",
        "contributions with 2% < E < 10% 2",
        "contributions with E < 2% 4",
        "Table 2: Distribution of error scores reached by the contestants",
    ]


def test_markdown_and_edges():
    md = render({"reference": distribution(PAPER_E, edges_pct=(1.5, 20))}, "github")
    assert "| contributions with E > 20%" in md and "| contributions with E < 1.5%" in md
    assert "| total number of contributions" in md


def test_an_e_on_an_edge_goes_to_the_band_above():
    rows = dict(distribution([0.02, 0.1, 0.5]))
    assert rows["contributions with 2% < E < 10%"] == 1 and rows["contributions with E > 50%"] == 1


def test_rejected_contributions_are_counted_apart_and_bad_edges_refused():
    rows = dict(distribution([0.01], n_rejected=2))
    assert rows["total number of contributions"] == 3 and rows["contributions rejected"] == 2
    with pytest.raises(HarnessError):
        distribution([0.1], edges_pct=(2, 2, 10))


def test_from_records_side_by_side():
    recs = [{"challenge": "c1", "status": "ok", "reference": {"e": 0.6}, "truth": {"e": 0.4}},
            {"challenge": "c1", "status": "ok", "reference": {"e": 0.01}, "truth": {"e": 0.005}},
            {"challenge": "c2", "status": "ok", "reference": {"mean_rel_mode_err": 0.5}}]
    tables = from_records(recs)
    assert dict(tables["reference"])["contributions with E > 50%"] == 1
    assert dict(tables["truth"])["contributions with E > 50%"] == 0
    assert "against truth" in render(tables)


def _rec(name, e, kind="team", status="ok"):
    return {"team": name, "name": name, "challenge": "c1", "status": status, "reference": {"e": e},
            "info": {"kind": kind}}


# the demo: five contributions below 2 %, three of them the organisers' baselines
DEMO = [_rec("c1_best", 0.00003, "baseline"), _rec("c1_frame_to_frame", 0.0000045, "baseline"),
        _rec("c1_single_frame", 0.000014, "baseline"), _rec("alpha", 0.0034), _rec("bravo", 0.0002),
        _rec("charlie", 0.06), _rec("c1_broken", None, "baseline", status="rejected")]


def test_baselines_are_not_contestants():
    rows = dict(from_records(DEMO)["reference"])
    assert rows["contributions with E < 2%"] == 2 and rows["total number of contributions"] == 3
    assert "contributions rejected" not in rows  # the rejected one is a baseline too
    rows = dict(from_records(DEMO, include_baselines=True)["reference"])
    assert rows["contributions with E < 2%"] == 5 and rows["total number of contributions"] == 7
    assert baselines_note(DEMO) == ("baselines not counted: c1_best, c1_frame_to_frame, c1_single_frame, "
                                    "c1_broken (--include-baselines counts them)")
    assert baselines_note(DEMO, True).startswith("baselines counted: c1_best,")
    assert baselines_note(DEMO[3:6]) == ""
    text = of_records(DEMO)
    assert text.rstrip().endswith("(--include-baselines counts them)") and "baselines not counted" in text
    assert "baselines not counted" in of_records(DEMO, "html") and "baselines" not in of_records(DEMO[3:6], "github")


def test_the_command_leaves_baselines_out_unless_asked(tmp_path, capsys):
    (tmp_path / "scores.json").write_text(json.dumps({"records": DEMO}))
    out = " ".join(_table2(tmp_path / "scores.json", cwd=tmp_path, capsys=capsys).stdout.split())
    assert "contributions with E < 2% 2" in out and "baselines not counted: c1_best" in out
    out = " ".join(_table2(tmp_path, "--include-baselines", cwd=tmp_path, capsys=capsys).stdout.split())
    assert "contributions with E < 2% 5" in out and "baselines counted: c1_best" in out


def _table2(*args, cwd, capsys=None):
    return run_harness("table2", *args, cwd=cwd, capsys=capsys)


def test_the_command_from_scores_json_and_from_submissions(tmp_path, capsys):
    recs = [{"challenge": "c1", "status": "ok", "reference": {"e": e}} for e in PAPER_E]
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "scores.json").write_text(json.dumps({"records": recs}))
    run = _table2("--format", "both", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert " ".join(run.stdout.split()).count("contributions with 10% < E < 50% 3") == 1
    assert "| contributions with E < 2%" in run.stdout
    refs = make_references(tmp_path / "references")
    t = frame_times(300)
    for k, scale in enumerate([1.0, 1.1, 2.0]):
        c1_team(tmp_path / "subs", f"team{k}", ias_profile(t) * scale)
    run = _table2(tmp_path / "subs", "--references", refs, "--edges", "0.5,50", cwd=tmp_path, capsys=capsys)
    assert run.returncode == 0, run.stderr
    out = " ".join(run.stdout.split())
    assert "total number of contributions 3" in out and "contributions with E > 50% 1" in out
    assert "contributions with 0.5% < E < 50% 1" in out and "contributions with E < 0.5% 1" in out
    assert _table2(tmp_path / "missing.json", cwd=tmp_path, capsys=capsys).returncode == 2


def test_the_command_default_edges_are_the_papers():
    from harness.commands.score import DEFAULT_EDGES_PCT
    from harness.table2 import PAPER_EDGES_PCT
    assert DEFAULT_EDGES_PCT == PAPER_EDGES_PCT


def test_score_outputs_leave_baselines_out_unless_asked(tmp_path):
    from harness.evaluate import TeamScore
    from harness.results import console_summary, write_results

    records = [TeamScore(r["name"], r["name"], "c1", r["status"], info=r["info"],
                         against={"reference": {"e": r["reference"]["e"]}} if r["status"] == "ok" else {})
               for r in DEMO]
    write_results(records, [], tmp_path / "res", with_report=False)
    md = (tmp_path / "res" / "table2.md").read_text()
    assert "| contributions with E < 2%" in md and "baselines not counted: c1_frame_to_frame" in md
    assert "| total number of contributions    | 3" in md
    write_results(records, [], tmp_path / "res", with_report=False, include_baselines=True)
    assert "| total number of contributions    | 7" in (tmp_path / "res" / "table2.md").read_text()
    assert "baselines not counted" in console_summary(records)
