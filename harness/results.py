"""The results folder of ``harness score``: leaderboards, scores, Table 2 and the report, written atomically.

::

    results/leaderboard.md    both leaderboards, markdown
    results/leaderboard.csv   one row per team and challenge, raw metric values
    results/scores.json       the records (docs/scoring.md)
    results/table2.md         the paper's Table 2
    results/report.html       the self-contained report

The folder is replaced as a whole (:func:`harness.atomic.replaced_dir`): a file
of an earlier scoring that this one does not write (``report.html`` after
``--no-report``) does not survive, and an interrupted write leaves the earlier
set complete.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

from harness import atomic, leaderboard, table2
from harness.basis import Basis
from harness.evaluate import TeamScore

#: Every file ``harness score`` may write in its results folder (a folder holding others is not replaced).
OUTPUT_NAMES = ("leaderboard.md", "leaderboard.csv", "scores.json", "table2.md", "report.html")


def check_out_dir(out_dir: str | os.PathLike) -> None:
    """Refuse early an ``out_dir`` that :func:`write_results` would refuse (a file, the current folder, other files).

    Raises
    ------
    HarnessError
    """
    atomic.check_replaceable(os.path.realpath(out_dir), OUTPUT_NAMES)


def write_results(records: list[TeamScore], bases: list[Basis], out_dir: str | os.PathLike,
                  edges_pct: tuple[float, ...] = table2.PAPER_EDGES_PCT, with_report: bool = True,
                  team_plots: int | None = None, best: int = 8, meta: dict | None = None,
                  title: str = "harness report", include_baselines: bool = False,
                  assessment=None) -> dict[str, Path]:
    """Write every output of a scoring as ``out_dir``, replacing the earlier set whole (:func:`atomic.replaced_dir`).

    Table 2 counts the contestants only, unless ``include_baselines``. ``assessment``
    (:func:`harness.uncertainty.assess`) adds the bootstrap's results: ``scores.json``'s
    ``uncertainty``, Table 2's spread, the report's blob plot and significance map.

    Returns
    -------
    dict
        Output name (``leaderboard.md``...) -> final path.

    Raises
    ------
    HarnessError
        ``out_dir`` holds files that are not outputs of ``harness score`` (they would be deleted).
    """
    out_dir = Path(out_dir)
    doc = leaderboard.scores_document(records, meta, assessment)
    spread = _spread(assessment, doc["records"], edges_pct, include_baselines)
    names = ["leaderboard.md", "leaderboard.csv", "scores.json", "table2.md"] + (["report.html"] if with_report else [])
    with atomic.replaced_dir(out_dir, OUTPUT_NAMES) as stage:
        shares = assessment.shares if assessment is not None else None
        atomic.write_text(stage / "leaderboard.md", leaderboard.to_markdown(records, shares=shares))
        atomic.write_text(stage / "leaderboard.csv", leaderboard.to_csv(records))
        atomic.write_json(stage / "scores.json", doc)
        atomic.write_text(stage / "table2.md", table2.of_records(doc["records"], "github", edges_pct, include_baselines,
                                                                 spread))
        if with_report:
            atomic.write_text(stage / "report.html", report_html(records, bases, edges_pct, title=title,
                                                                 team_plots=team_plots, best=best,
                                                                 include_baselines=include_baselines,
                                                                 assessment=assessment))
    return {n: out_dir / n for n in names}


def _spread(assessment, docs: list[dict], edges_pct: tuple[float, ...], include_baselines: bool) -> dict | None:
    """Table 2's bootstrap spread (:func:`harness.uncertainty.table2_spread`), None without an assessment."""
    if assessment is None:
        return None
    from harness.uncertainty import table2_spread

    return table2_spread(assessment, docs, edges_pct, include_baselines) or None


def report_html(records: list[TeamScore], bases: list[Basis], edges_pct: tuple[float, ...] = table2.PAPER_EDGES_PCT,
                *, title: str = "harness report", team_plots: int | None = None, best: int = 8,
                include_baselines: bool = False, assessment=None) -> str:
    """The ``report.html`` of a scoring, with its Table 2 (:func:`harness.report.build_html`).

    Parameters
    ----------
    records : list of TeamScore
    bases : list of Basis
        What the records were scored against, reference first.
    edges_pct : tuple of float
        Table 2's band edges, in %.
    title : str
    team_plots : int, optional
        Per-team plots for this many best teams of each challenge (default: the report's).
    best : int
        Teams drawn in the C1 figure.
    include_baselines : bool
        Count the baselines in Table 2.
    assessment : harness.uncertainty.Assessment, optional
        The bootstrap: Table 2's spread, the blob plots and significance maps.

    Returns
    -------
    str
        The self-contained HTML page.
    """
    from harness import report  # matplotlib: only when a report is wanted

    ordered = [r.to_json() for r in leaderboard.in_order(records)]  # as scores.json: the baselines note's order
    table2_html = table2.of_records(ordered, "html", edges_pct, include_baselines,
                                    _spread(assessment, ordered, edges_pct, include_baselines))
    return report.build_html(records, bases, table2_html, title=title, team_plots=team_plots, best=best,
                             assessment=assessment)


def console_summary(records: list[TeamScore], paths: dict[str, Path] | None = None,
                    edges_pct: tuple[float, ...] = table2.PAPER_EDGES_PCT, include_baselines: bool = False,
                    wide: bool = False, assessment=None) -> str:
    """What ``harness score`` prints: both leaderboards, Table 2, and where the results (and report) are.

    The leaderboards fit :data:`leaderboard.CONSOLE_WIDTH` columns
    (:func:`leaderboard.render_narrow`), and so does every other line but for
    the file path that ends it; ``wide``: every column (:func:`leaderboard.render`).
    """
    width = leaderboard.CONSOLE_WIDTH
    docs = [r.to_json() for r in records]
    shares = assessment.shares if assessment is not None else {}
    text = leaderboard.render(records, shares=shares) if wide else leaderboard.render_narrow(records, width, shares)
    text += "\n" + table2.render(table2.from_records(docs, edges_pct, include_baselines), "plain")
    note = table2.baselines_note(docs, include_baselines)
    text += f"\n{textwrap.fill(note, width)}\n" if note else ""
    if paths:
        first = next(iter(paths.values()))
        text += f"\nresults: {', '.join(paths)} in {first.parent}/\n"
        if "report.html" in paths:
            text += f"report: {paths['report.html']}\n"
    return text
