"""The HTML report: self-contained, and checked in a real browser (headless Chromium): DOM and screenshot."""

import html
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
from harness.uncertainty import assess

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
    assessment = assess(records, [refs, truth])
    paths = write_results(records, [refs, truth], root / "results", title="test report", assessment=assessment)
    return paths["report.html"]


def test_the_report_shows_intervals_blob_plots_and_significance_maps(report):
    text = report.read_text()
    assert "E % 95 % (ref / truth)" not in text and "E % 95 %</th>" in text  # the pair label is in the caption
    c1_rows = re.search(r'id="c1-leaderboard">(.*?)</table>', text, re.S).group(1)
    assert re.search(r"<td>[\d.]+-[\d.]+ / [\d.]+-[\d.]+</td>", c1_rows)  # an E interval against each basis
    assert "g1" in c1_rows  # the groups
    for ident in ("c1-reference-blob", "c1-reference-significance", "c1-truth-blob", "c1-truth-significance"):
        assert re.search(f'<img class="fig" id="{ident}" alt="[^"]+" src="data:image/png;base64,', text), ident
    assert 'id="c1-reference-share"' in text and "E against the truth" in text
    assert "95 % bootstrap" in text  # Table 2's spread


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


@pytest.mark.slow
@pytest.mark.needs_browser
def test_the_report_in_headless_chromium(report, chromium, tmp_path):
    url = report.resolve().as_uri()
    dom = _run_chromium(chromium, url, "--dump-dom").stdout
    for ident in ("c1-leaderboard", "c2-leaderboard", "table2", "fig8", "fig13", "overview", "rejected", "teams",
                  "stability", "c1-reference-blob", "c1-reference-significance"):
        assert f'id="{ident}"' in dom, ident
    c1_rows = re.search(r'id="c1-leaderboard">(.*?)</table>', dom, re.S).group(1)
    assert c1_rows.count("<tr") == 1 + 4  # header + 3 scored + foxtrot rejected
    assert c1_rows.index("alpha") < c1_rows.index("bravo") < c1_rows.index("charlie") < c1_rows.index("foxtrot")
    assert "total number of contributions" in dom
    assert "foxtrot" in re.search(r'id="rejected">(.*?)</ul>', dom, re.S).group(1)
    # three figures, a blob plot and a significance map against each basis, five team plots
    assert len(re.findall(r'<img[^>]+src="data:image/png;base64,', dom)) == 3 + 4 + 5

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


@pytest.mark.slow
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


#: The window of the layout test: a common desktop browser width.
LAYOUT_WIDTH = 1400
#: Appended to a copy of the report: on load, the page's measures as JSON in <pre id="measure">.
MEASURE_JS = """<script>
addEventListener('load', () => {
  const box = e => e.getBoundingClientRect();
  const rows = [...document.querySelectorAll('.board > table > tbody > tr')].map(
      tr => ({cls: tr.className, height: box(tr).height, width: box(tr).width,
              reason: tr.querySelector('td.reason') ? box(tr.querySelector('td.reason')).width : null}));
  const boards = [...document.querySelectorAll('.board')].map(b => [b.scrollWidth, b.clientWidth]);
  const pre = document.createElement('pre');
  pre.id = 'measure';
  pre.textContent = JSON.stringify({rows, boards, page: document.scrollingElement.scrollWidth});
  document.body.appendChild(pre);
});
</script>"""


@pytest.fixture(scope="module")
def wide_report(tmp_path_factory):
    from scoring_world import wide_world

    subs, refs, contest = wide_world(tmp_path_factory.mktemp("wide-report"))
    refs, truth = load_references(refs), load_truth(contest / "truth")
    records = score_submissions([subs], refs, truth)
    return write_results(records, [refs, truth], subs.parent / "results", title="wide report")["report.html"]


@pytest.mark.slow
@pytest.mark.needs_browser
def test_the_report_fits_a_1400_px_window_with_reasons_across_their_rows(wide_report, chromium, tmp_path):
    import json

    from scoring_world import LONG_REASON

    text = wide_report.read_text()
    assert LONG_REASON[-40:] in text  # the long reason is in the page
    page = tmp_path / "measured.html"
    page.write_text(text.replace("</body>", MEASURE_JS + "</body>"))
    dom = _run_chromium(chromium, page.as_uri(), "--dump-dom", f"--window-size={LAYOUT_WIDTH},1000").stdout
    found = re.search(r'<pre id="measure">(.*?)</pre>', dom, re.S)
    assert found, dom[-2000:]
    measure = json.loads(html.unescape(found.group(1)))
    assert measure["page"] <= LAYOUT_WIDTH
    assert all(scroll <= client for scroll, client in measure["boards"]), measure["boards"]  # no table scrolls
    scored = sorted(r["height"] for r in measure["rows"] if r["cls"] == "ok")
    rejected = [r for r in measure["rows"] if r["cls"] == "rejected"]
    assert len(rejected) == 2 and len(scored) == 6
    typical = scored[len(scored) // 2]
    for row in rejected:
        assert row["height"] <= 2 * typical, (row, typical)
        assert row["reason"] > 0.6 * row["width"], row  # the reason takes the row's width, not a last column
    assert re.search(r"<summary>4 more columns, the side estimates[^<]*f_sh err %, direction, blades, holes", text)
