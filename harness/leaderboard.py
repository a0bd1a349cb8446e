"""Leaderboards from score records: text (tabulate), markdown, CSV and the ``scores.json`` document.

One leaderboard per challenge of :mod:`harness.challenges`, in registry order,
each ranked by its challenge's metric (:func:`harness.evaluate.ranked`: C1 by E,
C2 by the mean relative mode error) with the columns it declares; rejected
teams come last with their reason. The side estimates (C1's f_sh, scan
direction, blade and hole counts, centre track; C2's f_sh relative error) get
columns when some record has them. When records were scored against
several bases (reference and truth), each metric shows both values side by
side in one cell, ``reference / truth``; the CSV has one column per basis.
"""

from __future__ import annotations

import csv
import io
import re
import textwrap

from tabulate import tabulate

from harness import challenges
from harness.cgroups import WEAK
from harness.evaluate import TeamScore, ranked

SCORES_SCHEMA = "harness.scores/1"
SHORT = {"reference": "ref", "truth": "truth"}


def bases_of(records: list[TeamScore]) -> list[str]:
    """The basis names the records were scored against, in order of first appearance."""
    seen: list[str] = []
    for r in records:
        seen.extend(b for b in r.against if b not in seen)
    return seen


def estimate_columns(rows: list[TeamScore], challenge: str, bases: list[str]) -> list[challenges.Column]:
    """The side-estimate columns of ``challenge`` that some of ``rows`` has a value in."""
    return [c for c in challenges.get(challenge).estimate_columns
            if any(r.metric(c.key, b) is not None for r in rows for b in bases)]


def pair_label(bases: list[str]) -> str:
    """What a metric's cell holds with several bases, as its header says: ``ref / truth``."""
    return " / ".join(SHORT.get(b, b) for b in bases)


def _metric_headers(columns: list[challenges.Column], bases: list[str]) -> list[str]:
    return [f"{c.title} ({pair_label(bases)})" if len(bases) > 1 else c.title for c in columns]


def _metric_cells(r: TeamScore, columns: list[challenges.Column], bases: list[str]) -> list[str]:
    return [" / ".join(c.fmt(r.metric(c.key, b)) or "-" for b in bases) if r.ok else "" for c in columns]


def interval_cell(r: TeamScore, column: challenges.Column, basis: str) -> str:
    """A metric's 95 % interval ``lo-hi`` in the column's format, empty when it has none."""
    lo, hi = r.metric(f"{column.key}_lo", basis), r.metric(f"{column.key}_hi", basis)
    return "" if lo is None or hi is None else f"{column.fmt(lo)}-{column.fmt(hi)}"


def rank_cell(r: TeamScore, basis: str) -> str:
    """The 95 % interval of the team's bootstrap rank (``2-5``), its group (``g1``) and ``=best`` when tied."""
    k = r.ranking.get(basis) or {}
    parts = []
    if k.get("rank_lo") is not None:
        lo, hi = k["rank_lo"], k["rank_hi"]
        parts.append(f"{lo:g}-{hi:g}" if lo != hi else f"{lo:g}")
        parts.append(f"g{k['group']}")
    if k.get("tied_with_best"):
        parts.append("=best")
    return " ".join(parts)


def uncertainty_columns(rows: list[TeamScore], spec, bases: list[str]) -> tuple[challenges.Column | None, bool]:
    """The sort metric's column when some row has its interval, and whether some row has a bootstrap rank."""
    metric = next((c for c in spec.columns if c.key == spec.sort_metric), None)
    with_ci = metric is not None and any(r.metric(f"{metric.key}_lo", b) is not None for r in rows for b in bases)
    return (metric if with_ci else None), any(r.ranking.get(b) for r in rows for b in bases)


def table(records: list[TeamScore], challenge: str, estimates: bool = True) -> tuple[list[str], list[list[str]]]:
    """The leaderboard of ``challenge`` as (headers, rows of strings), ranked.

    ``estimates=False`` leaves out the side estimates' columns (:func:`estimate_table` has them).
    With a bootstrap (:mod:`harness.uncertainty`), the ranking metric's 95 % interval
    and the rank's (:func:`rank_cell`) follow the team's name.
    """
    rows_in = ranked(records, challenge)
    bases = bases_of(rows_in) or ["reference"]
    spec = challenges.get(challenge)
    ci_col, with_rank = uncertainty_columns(rows_in, spec, bases)
    headers = ["rank", "team", *(c.title for c in spec.submitted_columns)]
    columns = list(spec.columns) + (estimate_columns(rows_in, challenge, bases) if estimates else [])
    headers += _metric_headers(columns, bases)
    pair = f" ({pair_label(bases)})" if len(bases) > 1 else ""
    headers += [f"{ci_col.title} 95 %{pair}"] if ci_col else []
    headers += [f"rank 95 %, group{pair}"] if with_rank else []
    with_runs = any(challenge in r.info.get("runs", {}) for r in rows_in)
    headers += ["run"] if with_runs else []
    headers.append("status")
    rows = []
    for rank, r in zip(ranks(rows_in), rows_in):
        row = [rank, display_name(r)]
        row += [c.fmt(r.submitted.get(c.key)) for c in spec.submitted_columns]
        row += _metric_cells(r, columns, bases)
        row += [" / ".join(interval_cell(r, ci_col, b) or "-" for b in bases) if r.ok else ""] if ci_col else []
        row += [" / ".join(rank_cell(r, b) or "-" for b in bases) if r.ok else ""] if with_rank else []
        row += [run_cell(r.info.get("runs", {}).get(challenge))] if with_runs else []
        row.append("ok" + (f" ({'; '.join(r.notes)})" if r.notes else "") if r.ok else f"rejected: {r.reason}")
        rows.append(row)
    return headers, rows


def estimate_table(records: list[TeamScore], challenge: str) -> tuple[list[str], list[list[str]]]:
    """The side estimates of ``challenge``'s scored teams: (headers, rows), ranked; no rows when no team has one."""
    rows_in = ranked(records, challenge)
    bases = bases_of(rows_in) or ["reference"]
    columns = estimate_columns(rows_in, challenge, bases)
    if not columns:
        return [], []
    rows = [[rank, display_name(r)] + _metric_cells(r, columns, bases)
            for rank, r in zip(ranks(rows_in), rows_in) if r.ok]
    return ["rank", "team"] + _metric_headers(columns, bases), rows


def ranks(rows: list[TeamScore]) -> list[str]:
    """The rank column of ranked rows: 1, 2, ... for the scored ones, ``-`` for the rejected ones."""
    out, rank = [], 0
    for r in rows:
        out.append(str(rank := rank + 1) if r.ok else "-")
    return out


def display_name(r: TeamScore) -> str:
    """The team's display name, marked when it is one of the harness' baselines."""
    return f"{r.name} [baseline]" if r.info.get("kind") == "baseline" else r.name


def run_cell(run: dict | None) -> str:
    """How a sandboxed run went, in a few characters: wall time and peak memory of the run that made the results,
    and ``rlimit (weak)`` when no cgroup limited it (``--allow-weak-limits``)."""
    if not run:
        return ""
    parts = []
    if isinstance(run.get("wall_s"), (int, float)):
        parts.append(f"{run['wall_s']:.1f} s")
    if isinstance(run.get("peak_mem_bytes"), (int, float)):
        parts.append(f"{run['peak_mem_bytes'] / 2**20:.0f} MiB")
    if run.get("enforcement") == WEAK:
        parts.append(WEAK)
    return ", ".join(parts)


def rejected_folders(records: list[TeamScore]) -> list[TeamScore]:
    """Folders rejected before any challenge could be read (challenge None)."""
    return sorted((r for r in records if r.challenge is None), key=lambda r: r.team)


def in_order(records: list[TeamScore]) -> list[TeamScore]:
    """Every record in the leaderboards' order: each challenge's ranked, in registry order, then folders rejected whole."""
    return [r for c in challenges.names() for r in ranked(records, c)] + rejected_folders(records)


def share_line(spec, share: dict | None) -> str:
    """What is said under a leaderboard of the reference's share (:meth:`~harness.challenges.Challenge.reference_share`)."""
    if not share:
        return ""
    metric = next((c for c in spec.columns if c.key == spec.sort_metric), None)
    value = metric.fmt(share["value"]) if metric else f"{share['value']:.3g}"
    title = metric.title if metric else spec.sort_metric
    return (f"reference's own error: {title} {value} ({share['method']}); teams within it of the best against the "
            "reference are tied with the best (=best)")


def render(records: list[TeamScore], tablefmt: str = "simple", shares: dict | None = None) -> str:
    """Both leaderboards (and the folders rejected whole) in one tabulate format.

    ``shares``: challenge -> the reference's share, said under its leaderboard (:func:`share_line`).
    """
    markdown = tablefmt in ("github", "pipe")
    heading = (lambda s: f"## {s}") if markdown else (lambda s: s)

    def grid(rows, headers):
        if markdown:  # a "|" in a team's name or reason would split the cell
            rows = [[c.replace("|", "\\|") for c in row] for row in rows]
        return tabulate(rows, headers, tablefmt=tablefmt, disable_numparse=True)

    parts = []
    for spec in challenges.registry().values():
        headers, rows = table(records, spec.name)
        body = grid(rows, headers) if rows else "(no entries)"
        line = share_line(spec, (shares or {}).get(spec.name))
        parts.append(f"{heading(spec.title)}\n\n{body}" + (f"\n\n{line}" if line else ""))
    whole = rejected_folders(records)
    if whole:
        rows = [[r.name, f"rejected: {r.reason}"] for r in whole]
        parts.append(f"{heading('Rejected folders')}\n\n" + grid(rows, ["team", "status"]))
    return "\n\n".join(parts) + "\n"


#: Width of the leaderboards ``harness score`` prints unless told ``--wide``.
CONSOLE_WIDTH = 120
#: The line under each narrow leaderboard.
WIDE_HINT = "(--wide shows every column; leaderboard.md, leaderboard.csv and scores.json have them all)"
#: A team name is cut (ending in ``...``) to no fewer characters than this; the claims' columns go first.
MIN_NAME_CHARS = 12


def weak_limits(run: dict | None) -> bool:
    """Whether a run's limits were weakly enforced: by rlimits, without a cgroup (``enforcement`` :data:`WEAK`)."""
    return (run or {}).get("enforcement") == WEAK


def status_word(r: TeamScore, challenge: str) -> str:
    """``ok`` or ``rejected``, with ``, rlimit (weak)`` when the run's limits were weakly enforced (:data:`WEAK`)."""
    weak = f", {WEAK}" if weak_limits(r.info.get("runs", {}).get(challenge)) else ""
    return ("ok" if r.ok else "rejected") + weak


def narrow_table(records: list[TeamScore], challenge: str,
                 claims: bool = True) -> tuple[list[str], list[list[str]], list[list[str]]]:
    """The narrow leaderboard of ``challenge``: rank, team, the ranking metric per basis, status.

    Parameters
    ----------
    records : list of TeamScore
    challenge : str
    claims : bool
        The challenge's ``submitted_columns`` too (C2: the direct and shadow frequencies).

    Returns
    -------
    headers : list of str
    rows : list of list of str
        One per record, ranked. The ranking metric is the challenge's column of its
        ``sort_metric``; the status is :func:`status_word`.
    under : list of list of str
        For each row, the texts to show under it: the reason of a rejection, the notes of a score.
    """
    rows_in = ranked(records, challenge)
    bases = bases_of(rows_in) or ["reference"]
    spec = challenges.get(challenge)
    metric = next(c for c in spec.columns if c.key == spec.sort_metric)
    submitted = spec.submitted_columns if claims else ()
    headers = ["rank", "team", *(c.title for c in submitted)]
    headers += [f"{metric.title} {SHORT.get(b, b)}" if len(bases) > 1 else metric.title for b in bases] + ["status"]
    rows, under = [], []
    for rank, r in zip(ranks(rows_in), rows_in):
        row = [rank, " ".join(display_name(r).split())] + [c.fmt(r.submitted.get(c.key)) for c in submitted]
        row += [(metric.fmt(r.metric(metric.key, b)) or "-") if r.ok else "" for b in bases]
        rows.append(row + [status_word(r, challenge)])
        under.append([f"note: {n}" for n in r.notes] if r.ok else [f"rejected: {r.reason}"])
    return headers, rows, under


def _cut(text: str, width: int) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def _widest(text: str) -> int:
    return max(map(len, text.splitlines()), default=0)


def narrow_grid(headers: list[str], rows: list[list[str]], under: list[list[str]], width: int = CONSOLE_WIDTH,
                name_col: int = 1) -> str:
    """A table in ``width`` columns with the names cut to fit, each row followed by its ``under`` texts.

    The names (column ``name_col``, left-aligned like the last column; the others
    right-aligned) are cut to make the table fit, to :data:`MIN_NAME_CHARS` at
    the fewest: the table is wider than ``width`` only when its other columns are.
    The texts under a row are wrapped to ``width``, indented under the name.
    """
    align = ["right"] * len(headers)
    align[name_col] = align[-1] = "left"

    def grid(body):
        return tabulate(body, headers, tablefmt="simple", disable_numparse=True, colalign=align)

    text = grid(rows)
    over = _widest(text) - width
    if over > 0:
        keep = max(max(len(row[name_col]) for row in rows) - over, MIN_NAME_CHARS)
        text = grid([[*row[:name_col], _cut(row[name_col], keep), *row[name_col + 1:]] for row in rows])
    lines = [line.rstrip() for line in text.splitlines()]
    indent = " " * ([m.start() for m in re.finditer("-+", lines[1])][name_col] + 2)
    out = lines[:2]
    for line, texts in zip(lines[2:], under):
        out.append(line)
        for t in texts:
            out += textwrap.wrap(t, width, initial_indent=indent, subsequent_indent=indent, break_on_hyphens=False)
    return "\n".join(out)


def render_narrow(records: list[TeamScore], width: int = CONSOLE_WIDTH, shares: dict | None = None) -> str:
    """Both leaderboards (and the folders rejected whole) in ``width`` columns: what ``harness score`` prints.

    Each leaderboard has its ranking metric only (:func:`narrow_table`), and
    :data:`WIDE_HINT` under it; the reasons and notes are on lines of their own
    under their rows; the reference's share (``shares``, :func:`share_line`) on
    a line under the table. :func:`render` has every column.
    """
    parts = []
    for spec in challenges.registry().values():
        body = "(no entries)"
        for claims in (True, False):
            headers, rows, under = narrow_table(records, spec.name, claims)
            if rows:
                body = narrow_grid(headers, rows, under, width) + "\n" + textwrap.fill(WIDE_HINT, width)
                if _widest(body) <= width:
                    break
        line = share_line(spec, (shares or {}).get(spec.name))
        body += f"\n{textwrap.fill(line, width)}" if line else ""
        parts.append(f"{spec.title}\n\n{body}")
    whole = rejected_folders(records)
    if whole:
        rows = [[" ".join(r.name.split()), "rejected"] for r in whole]
        parts.append("Rejected folders\n\n" + narrow_grid(["team", "status"], rows,
                                                            [[f"rejected: {r.reason}"] for r in whole], width, 0))
    return "\n\n".join(parts) + "\n"


def to_markdown(records: list[TeamScore], title: str = "Leaderboards", shares: dict | None = None) -> str:
    """``leaderboard.md``: both leaderboards as GitHub markdown tables."""
    return f"# {title}\n\nE is in % (stored as a fraction in scores.json); see docs/scoring.md.\n\n" \
        + render(records, "github", shares)


def csv_columns(records: list[TeamScore]) -> list[str]:
    """The columns of ``leaderboard.csv``: identity, then ``<basis>.<metric>`` for each basis, then claims."""
    specs = list(challenges.registry().values())
    cols = ["team", "name", "challenge", "status", "reason", "kind"]
    for b in bases_of(records):
        cols += [f"{b}.{name}" for c in specs for m in c.metrics
                 for name in ((m, f"{m}_lo", f"{m}_hi") if m in c.interval_metrics else (m,))]
    cols += [f"{b}.{k}" for b in bases_of(records) if any(r.ranking.get(b) for r in records)
             for k in ("rank_median", "rank_lo", "rank_hi", "group", "tied_with_best")]
    return cols + [f"submitted.{k}" for c in specs for k in c.submitted_keys]


def _cell(value) -> str:
    """A CSV cell: empty for None, full precision for floats, ``true``/``false`` for a claim right or wrong."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


def to_csv(records: list[TeamScore]) -> str:
    """``leaderboard.csv``: one row per record, each challenge's rows ranked, then folders rejected whole.

    Metrics are raw values (E and relative errors as fractions); empty where not applicable.
    """
    cols = csv_columns(records)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for r in in_order(records):
        flat = {"team": r.team, "name": r.name, "kind": r.info.get("kind", "team"), "challenge": r.challenge or "",
                "status": r.status,
                "reason": r.reason or ""}
        for b, metrics in r.against.items():
            flat.update({f"{b}.{m}": v for m, v in metrics.items()})
        for b, rank in r.ranking.items():
            flat.update({f"{b}.{k}": v for k, v in rank.items()})
        flat.update({f"submitted.{k}": v for k, v in r.submitted.items()})
        writer.writerow([_cell(flat.get(c)) for c in cols])
    return buf.getvalue()


def scores_document(records: list[TeamScore], meta: dict | None = None, assessment=None) -> dict:
    """The content of ``scores.json``: ``{"schema", "meta", "records": [...], "uncertainty"}``, records in
    leaderboard order; ``uncertainty`` is the bootstrap's (:meth:`harness.uncertainty.Assessment.to_json`) or None."""
    return {"schema": SCORES_SCHEMA, "meta": meta or {}, "records": [r.to_json() for r in in_order(records)],
            "uncertainty": assessment.to_json() if assessment is not None else None}
