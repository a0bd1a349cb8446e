"""The paper's Table 2: how many C1 contributions fall in each band of error score E.

The challenge binned is the one declaring a ``table2_metric`` (:mod:`harness.challenges`: C1's E).

Bands are half-open, ``[lo, hi)`` in %: an E exactly on an edge counts in the
band above it. Rejected contributions count in the total and on a line of
their own (so the bands still add up to the total); the paper had none.
The organisers' baselines (records whose ``info.kind`` is ``baseline``) are not
contestants: they are left out unless asked for, and the table says which were.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path

import numpy as np
from tabulate import tabulate

from harness import challenges
from harness.errors import HarnessError

#: The paper's band edges, in %.
PAPER_EDGES_PCT = (2.0, 10.0, 50.0)
TITLE = "Table 2: Distribution of error scores reached by the contestants"


def _fmt_pct(x: float) -> str:
    return f"{x:g}%"


def band_labels(edges_pct: tuple[float, ...] = PAPER_EDGES_PCT) -> list[str]:
    """The row labels of the bands, highest band first (the paper's order)."""
    edges = sorted(edges_pct)
    labels = [f"contributions with E > {_fmt_pct(edges[-1])}"]
    labels += [f"contributions with {_fmt_pct(lo)} < E < {_fmt_pct(hi)}" for lo, hi in zip(edges[-2::-1], edges[:0:-1])]
    labels.append(f"contributions with E < {_fmt_pct(edges[0])}")
    return labels


def distribution(e_values: list[float], n_rejected: int = 0,
                 edges_pct: tuple[float, ...] = PAPER_EDGES_PCT) -> list[tuple[str, int]]:
    """Table 2's rows: ``(label, count)``, total first, then bands from the highest E down.

    Parameters
    ----------
    e_values : list of float
        E of each scored contribution, as fractions.
    n_rejected : int
        Contributions rejected (a ``contributions rejected`` row is added when > 0).
    edges_pct : tuple of float
        Band edges in %, any order, positive.
    """
    edges = np.sort(np.asarray(edges_pct, dtype=float))
    if edges.size == 0 or np.any(edges <= 0) or np.any(np.diff(edges) == 0):
        raise HarnessError(f"band edges must be distinct positive percentages, not {list(edges_pct)}")
    band = np.searchsorted(edges, 100 * np.asarray(e_values, dtype=float), side="right")
    counts = np.bincount(band, minlength=edges.size + 1)[::-1]
    rows = [("total number of contributions", len(e_values) + n_rejected)]
    rows += list(zip(band_labels(tuple(edges)), map(int, counts)))
    if n_rejected:
        rows.append(("contributions rejected", n_rejected))
    return rows


def is_baseline(record: dict) -> bool:
    """Whether a ``scores.json`` record is one of the organisers' baselines (not a contestant)."""
    info = record.get("info")
    return isinstance(info, dict) and info.get("kind") == "baseline"


def baselines_note(records: list[dict], include_baselines: bool = False) -> str:
    """The line saying which C1 baselines :func:`from_records` left out (or counted); empty without baselines."""
    binned, _ = _binned()
    names = [str(r.get("name") or r.get("team")) for r in records if r.get("challenge") == binned and is_baseline(r)]
    if not names:
        return ""
    if include_baselines:
        return f"baselines counted: {', '.join(names)}"
    return f"baselines not counted: {', '.join(names)} (--include-baselines counts them)"


def from_records(records: list[dict], edges_pct: tuple[float, ...] = PAPER_EDGES_PCT,
                 include_baselines: bool = False) -> dict[str, list]:
    """Table 2 against each basis found in ``scores.json`` records: ``{basis: rows}``.

    The paper's Table 2 counts the contestants: baselines are left out unless
    ``include_baselines`` (:func:`baselines_note` says which).
    """
    binned, metric = _binned()
    mine = [r for r in records if r.get("challenge") == binned and (include_baselines or not is_baseline(r))]
    bases = [b for b in ("reference", "truth") if any(isinstance(r.get(b), dict) for r in mine)] or ["reference"]
    out = {}
    for b in bases:
        e = [r[b][metric] for r in mine if r.get("status") == "ok" and isinstance(r.get(b), dict)
             and r[b].get(metric) is not None]
        out[b] = distribution(e, sum(r.get("status") != "ok" for r in mine), edges_pct)
    return out


def _binned() -> tuple[str | None, str | None]:
    """(challenge, metric) that Table 2 bins: the first challenge declaring a ``table2_metric``."""
    spec = next((c for c in challenges.registry().values() if c.table2_metric), None)
    return (spec.name, spec.table2_metric) if spec else (None, None)


def of_records(records: list[dict], tablefmt: str = "plain", edges_pct: tuple[float, ...] = PAPER_EDGES_PCT,
               include_baselines: bool = False, spread: dict[str, list[str]] | None = None) -> str:
    """Table 2 of ``scores.json`` records, rendered, with the line on baselines: what the commands print.

    ``spread``: each basis's bootstrap interval of each row's count (:func:`harness.uncertainty.table2_spread`).
    """
    return render(from_records(records, edges_pct, include_baselines), tablefmt,
                  baselines_note(records, include_baselines), spread)


def load_scores(path: str | os.PathLike) -> list[dict]:
    """The records of a ``scores.json`` (or of a folder holding one)."""
    path = Path(path)
    if path.is_dir():
        path = path / "scores.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise HarnessError(f"cannot read scores ({exc})", path=path, hint="run `harness score` first") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("records"), list):
        raise HarnessError("not a scores.json (no \"records\" list)", path=path)
    return doc["records"]


#: The heading of a column of Table 2's bootstrap spread.
SPREAD_TITLE = "95 % bootstrap"


def render(tables: dict[str, list], tablefmt: str = "plain", note: str = "",
           spread: dict[str, list[str]] | None = None) -> str:
    """Table 2 in the paper's layout; one column of counts per basis (labelled when there are several).

    ``note``: a line under the caption (:func:`baselines_note`). ``spread``: per basis, the
    bootstrap interval of each row's count (``"lo-hi"``, rows in the table's order, total first;
    a rejected row gets none), shown in a column after that basis's counts.
    """
    names = list(tables)
    labels = [label for label, _ in tables[names[0]]]
    spread = spread or {}
    rows = []
    for k, label in enumerate(labels):
        row = [label]
        for b in names:
            row.append(dict(tables[b]).get(label, 0))
            if b in spread:
                row.append(spread[b][k] if k < len(spread[b]) else "")
        rows.append(row)
    if len(names) == 1:
        headers = () if tablefmt == "plain" and not spread else \
            ["", "contributions"] + ([SPREAD_TITLE] if names[0] in spread else [])
    else:
        headers = [""] + [h for b in names for h in
                          [f"against {b}"] + ([f"{SPREAD_TITLE} ({b})"] if b in spread else [])]
    body = tabulate(rows, headers, tablefmt=tablefmt, disable_numparse=True)
    if tablefmt == "html":
        return f"{body}\n<p><i>{TITLE}</i></p>\n" + (f"<p>{html.escape(note)}</p>\n" if note else "")
    caption = f"*{TITLE}*" if tablefmt in ("github", "pipe") else TITLE
    if note and tablefmt in ("github", "pipe"):
        note = note.replace("|", "\\|")
    return f"{body}\n\n{caption}\n" + (f"\n{note}\n" if note else "")
