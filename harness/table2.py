"""The paper's Table 2: how many C1 contributions fall in each band of error score E.

Bands are half-open, ``[lo, hi)`` in %: an E exactly on an edge counts in the
band above it. Rejected contributions count in the total and on a line of
their own (so the bands still add up to the total); the paper had none.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from tabulate import tabulate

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


def from_records(records: list[dict], edges_pct: tuple[float, ...] = PAPER_EDGES_PCT) -> dict[str, list]:
    """Table 2 against each basis found in ``scores.json`` records: ``{basis: rows}``."""
    c1 = [r for r in records if r.get("challenge") == "c1"]
    bases = [b for b in ("reference", "truth") if any(isinstance(r.get(b), dict) for r in c1)] or ["reference"]
    out = {}
    for b in bases:
        e = [r[b]["e"] for r in c1 if r.get("status") == "ok" and isinstance(r.get(b), dict)
             and r[b].get("e") is not None]
        out[b] = distribution(e, sum(r.get("status") != "ok" for r in c1), edges_pct)
    return out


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


def render(tables: dict[str, list], tablefmt: str = "plain") -> str:
    """Table 2 in the paper's layout; one column of counts per basis (labelled when there are several)."""
    names = list(tables)
    labels = [label for label, _ in tables[names[0]]]
    rows = [[label] + [dict(tables[b]).get(label, 0) for b in names] for label in labels]
    if len(names) == 1:
        headers = () if tablefmt == "plain" else ["", "contributions"]
    else:
        headers = [""] + [f"against {b}" for b in names]
    body = tabulate(rows, headers, tablefmt=tablefmt, disable_numparse=True)
    if tablefmt == "html":
        return f"{body}\n<p><i>{TITLE}</i></p>\n"
    caption = f"*{TITLE}*" if tablefmt in ("github", "pipe") else TITLE
    return f"{body}\n\n{caption}\n"
