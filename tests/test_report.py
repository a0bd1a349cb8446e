"""The HTML report: self-contained, and checked in a real browser (headless Chromium): DOM and screenshot."""

import os
import re
import shutil
import subprocess
import tempfile

import cv2
import numpy as np
import pytest
from scoring_world import c1_team, c2_team, frame_times, ias_profile, make_contest, make_references

from harness.basis import load_references, load_truth
from harness.evaluate import score_submissions
from harness.results import write_results

WIDTH, HEIGHT = 1280, 3200


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    refs = load_references(make_references(root / "references", noise=0.05))
    truth = load_truth(make_contest(root / "contest") / "truth")
    subs = root / "submissions"
    t = frame_times(300)
    rng = np.random.default_rng(0)
    c1_team(subs, "alpha", ias_profile(t) * 1.01)
    c1_team(subs, "bravo", ias_profile(t - 0.08))
    c1_team(subs, "charlie", ias_profile(t) + rng.normal(0, 0.5, t.size))
    c2_team(subs, "delta", track=True, track_bias_hz=0.3, shutter_hz=35000.0)
    c2_team(subs, "echo", modes={"direct": 59.5, "shadow": 54.1})
    (subs / "foxtrot").mkdir()
    (subs / "foxtrot" / "C1.csv").write_text("t,ias_hz\n0,<script>alert(1)</script>\n0.03,1\n")
    records = score_submissions([subs], refs, truth)
    paths = write_results(records, [refs, truth], root / "results", title="test report")
    return paths["report.html"]


def test_the_report_is_self_contained_and_escapes_team_text(report):
    text = report.read_text()
    assert "<link" not in text and "<script" not in text and not re.search(r"src=\"(?!data:image/png;base64,)", text)
    assert "&lt;script&gt;" in text  # foxtrot's reason, escaped


def _run_chromium(chromium: str, url: str, *extra: str) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", "--hide-scrollbars", *extra, url],
            capture_output=True, text=True, timeout=120)


@pytest.mark.needs_browser
def test_the_report_in_headless_chromium(report, chromium, tmp_path):
    url = report.resolve().as_uri()
    dom = _run_chromium(chromium, url, "--dump-dom").stdout
    for ident in ("c1-leaderboard", "c2-leaderboard", "table2", "fig8", "fig13", "overview", "rejected", "teams"):
        assert f'id="{ident}"' in dom, ident
    c1_rows = re.search(r'id="c1-leaderboard">(.*?)</table>', dom, re.S).group(1)
    assert c1_rows.count("<tr") == 1 + 4  # header + 3 scored + foxtrot rejected
    assert c1_rows.index("alpha") < c1_rows.index("bravo") < c1_rows.index("charlie") < c1_rows.index("foxtrot")
    assert "total number of contributions" in dom
    assert "foxtrot" in re.search(r'id="rejected">(.*?)</ul>', dom, re.S).group(1)
    assert len(re.findall(r'<img[^>]+src="data:image/png;base64,', dom)) == 3 + 5  # three figures, five team plots

    shot = tmp_path / "report.png"
    _run_chromium(chromium, url, f"--screenshot={shot}", f"--window-size={WIDTH},{HEIGHT}")
    image = cv2.imread(str(shot))
    assert image is not None and image.shape[:2] == (HEIGHT, WIDTH)
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    coloured = (hsv[..., 1] > 120) & (hsv[..., 2] > 80)  # the curves: matplotlib's blues, oranges, reds
    assert coloured.sum() > 5000, "no coloured curves: the figures did not render"
    dark_rows = np.flatnonzero((image.min(axis=2) < 100).sum(axis=1) > 20)
    assert dark_rows.size > 300, "hardly any text or lines on the page"
    keep = os.environ.get("HARNESS_KEEP_SCREENSHOT")
    if keep:
        shutil.copy(shot, keep)


def test_per_team_plots_for_the_best_only_and_every_team_in_the_overview(tmp_path):
    from harness import report

    refs = load_references(make_references(tmp_path / "references"))
    t = frame_times(300)
    n = report.DEFAULT_TEAM_PLOTS + 5
    for k in range(n):
        c1_team(tmp_path / "subs", f"team{k:02d}", ias_profile(t) * (1 + 0.001 * (k + 1)))
    records = score_submissions([tmp_path / "subs"], refs)
    text = report.build_html(records, [refs])
    assert text.count('class="team-plot"') == report.DEFAULT_TEAM_PLOTS and text.count('class="team"') == n
    best = re.findall(r'class="team-plot" alt="(team\d+)"', text)
    assert best == [f"team{k:02d}" for k in range(report.DEFAULT_TEAM_PLOTS)]  # the best ones, in rank order
    assert 'id="overview"' in text and f"A plot for the {report.DEFAULT_TEAM_PLOTS} best" in text
    assert report.build_html(records, [refs], team_plots=n).count('class="team-plot"') == n
    assert report.build_html(records, [refs], team_plots=0).count('class="team-plot"') == 0
