"""Ranking teams over several cases (videos, contests, sweep cells): challengeR's three schemes and their agreement.

Input is a **long table**: one row per case and entrant, ``cell_id`` (the
case), ``entrant`` (the team), ``challenge``, ``status`` and metric columns
(``e_vs_truth``...): a sweep's ``sweep.csv``, or the records of several
``scores.json`` (:func:`rows_of_scores`). :func:`case_matrix` makes a
cases x entrants matrix of one metric (smaller is better, ``inf`` where an
entrant lacks the case or failed it). A missing case ranks last in that case,
and counts as the worst value seen in it in the means, medians and tests. Then:

- aggregate-then-rank: the mean, and the median, over the cases, ranked;
- rank-then-aggregate: the rank within each case (ties share their mean rank), averaged, ranked;
- test-based: a one-sided Wilcoxon signed-rank test of every ordered pair over
  the cases (``A < B``), Holm-corrected over all pairs; an entrant's score is
  how many others it beats at 5 %, more first;
- their agreement: Kendall's tau between each pair of schemes;
- a bootstrap over the cases (resampled with replacement, seed given): each
  entrant's rank distribution under the two aggregate schemes, and Kendall's
  tau between the full ranking and each resample's (the test-based scheme is
  not bootstrapped: a resample of few cases repeats them, which the test
  would take for independent evidence).

References: M. Wiesenfarth et al., Scientific Reports 11 (2021) 2369 (challengeR);
S. Holm, Scand. J. Statist. 6 (1979) 65-70.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness import bootstrap as bs
from harness.errors import HarnessError

#: The schemes, in the order they are reported.
SCHEMES = ("mean-then-rank", "median-then-rank", "rank-then-mean", "test-based")
#: Significance level of the test-based scheme.
ALPHA = 0.05
#: The schemes' column headers in the terminal, where the table must fit 120 columns (ranking.md has the names).
SCHEME_HEADERS = {"mean-then-rank": "mean>rank", "median-then-rank": "median>rank", "rank-then-mean": "rank>mean",
                  "test-based": "tests"}
#: Width of the printed text.
TERMINAL_COLUMNS = 120


#: Unit suffixes kept last in a long table's metric column (``rms_hz`` -> ``rms_vs_truth_hz``), as ``sweep.csv``.
UNITS = ("_hz", "_s", "_px")


def case_column(metric: str, basis: str) -> str:
    """A long table's column of ``metric`` against ``basis``: ``e`` -> ``e_vs_truth``, ``rms_hz`` ->
    ``rms_vs_truth_hz`` (the unit stays last, as in ``sweep.csv``)."""
    unit = next((u for u in UNITS if metric.endswith(u)), "")
    return f"{metric[:len(metric) - len(unit)]}_vs_{basis}{unit}"


def rows_of_scores(records: list[dict], case: str) -> list[dict]:
    """A ``scores.json``'s records as long-table rows of case ``case``, metric columns named by :func:`case_column`."""
    out = []
    for r in records:
        if not r.get("challenge"):
            continue
        row = {"cell_id": case, "entrant": r.get("team"), "challenge": r["challenge"], "status": r.get("status")}
        for basis in ("reference", "truth"):
            for metric, value in (r.get(basis) or {}).items():
                row[case_column(metric, basis)] = value
        out.append(row)
    return out


def case_matrix(rows: list[dict], metric: str) -> tuple[list[str], list[str], np.ndarray]:
    """The cases x entrants matrix of ``metric``: (cases, entrants, values), ``inf`` where missing or not ok."""
    cases = sorted({str(r["cell_id"]) for r in rows})
    entrants = sorted({str(r["entrant"]) for r in rows})
    ci = {c: k for k, c in enumerate(cases)}
    ei = {e: k for k, e in enumerate(entrants)}
    values = np.full((len(cases), len(entrants)), np.inf)
    for r in rows:
        v = r.get(metric)
        try:
            v = float(v) if v not in (None, "") else np.nan
        except (TypeError, ValueError):
            v = np.nan
        if str(r.get("status", "ok")) == "ok" and np.isfinite(v):
            values[ci[str(r["cell_id"])], ei[str(r["entrant"])]] = v
    return cases, entrants, values


def rank_of(score: np.ndarray) -> np.ndarray:
    """Ranks of scores (1 the smallest, ties sharing their mean rank), along the last axis."""
    return bs.average_ranks(score, axis=-1)


def _finite(values: np.ndarray) -> np.ndarray:
    """``inf`` (missing) as the worst value seen in its case, so that the means, medians and tests stay finite."""
    seen = np.where(np.isfinite(values), values, -np.inf).max(axis=1, keepdims=True)
    worst = np.where(np.isfinite(seen), seen, 1.0)
    return np.where(np.isfinite(values), values, worst)


def holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment of the p-values ``p`` (any shape; NaN left NaN)."""
    flat = p.ravel()
    ok = np.flatnonzero(~np.isnan(flat))
    order = ok[np.argsort(flat[ok], kind="stable")]
    m = order.size
    adj = np.maximum.accumulate(flat[order] * (m - np.arange(m)))
    out = flat.copy()
    out[order] = np.minimum(adj, 1.0)
    return out.reshape(p.shape)


def wins(values: np.ndarray, alpha: float = ALPHA) -> tuple[np.ndarray, np.ndarray]:
    """The test-based scheme: how many others each entrant beats, and the Holm-adjusted p-values.

    ``p[a, b]``: one-sided Wilcoxon signed-rank test over the cases that ``a``'s
    values are smaller than ``b``'s (NaN on the diagonal, and for two entrants
    equal on every case).
    """
    from scipy.stats import wilcoxon

    x = _finite(values)
    n = x.shape[1]
    d = x[:, :, None] - x[:, None, :]  # cases x a x b
    p = np.full((n, n), np.nan)
    off = ~np.eye(n, dtype=bool) & np.any(d != 0, axis=0)
    if off.any() and x.shape[0] > 0:
        with np.errstate(all="ignore"):
            p[off] = wilcoxon(d[:, off], axis=0, alternative="less", zero_method="zsplit").pvalue
    adj = holm(p)
    return np.sum(adj < alpha, axis=1), adj


def schemes(values: np.ndarray, alpha: float = ALPHA) -> dict[str, np.ndarray]:
    """Each scheme's rank of each entrant (1 the best), from the cases x entrants ``values``."""
    x = _finite(values)
    n_wins, _ = wins(values, alpha)
    return {"mean-then-rank": rank_of(np.mean(x, axis=0)), "median-then-rank": rank_of(np.median(x, axis=0)),
            "rank-then-mean": rank_of(np.mean(rank_of(values), axis=0)), "test-based": rank_of(-n_wins.astype(float))}


def agreement(ranks: dict[str, np.ndarray]) -> dict[str, float | None]:
    """Kendall's tau between each pair of schemes' rankings (``"A vs B"``); None when undefined (one entrant)."""
    from scipy.stats import kendalltau

    names = list(ranks)
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            tau = kendalltau(ranks[a], ranks[b]).statistic
            out[f"{a} vs {b}"] = None if not np.isfinite(tau) else float(tau)
    return out


def case_bootstrap(values: np.ndarray, samples: int, rng: np.random.Generator,
                   level: float = bs.LEVEL) -> dict[str, dict]:
    """The bootstrap over the cases of the two aggregate schemes (mean-then-rank, rank-then-mean).

    Returns
    -------
    dict
        Scheme -> ``rank_median`` and ``rank_lo`` / ``rank_hi`` (per entrant), and
        ``tau_median``: the median Kendall tau between the full ranking and a resample's.
    """
    from scipy.stats import kendalltau

    x = _finite(values)
    n_cases = x.shape[0]
    pick = rng.integers(0, n_cases, size=(samples, n_cases))
    full = schemes(values)
    out = {}
    a = (1 - level) / 2
    for name, ranks in (("mean-then-rank", rank_of(x[pick].mean(axis=1))),
                        ("rank-then-mean", rank_of(rank_of(values[pick]).mean(axis=1)))):
        taus = np.array([kendalltau(full[name], r).statistic for r in ranks]) if x.shape[1] > 1 else np.array([])
        taus = taus[np.isfinite(taus)]
        out[name] = {"rank_median": np.median(ranks, axis=0).tolist(),
                     "rank_lo": np.quantile(ranks, a, axis=0, method="inverted_cdf").tolist(),
                     "rank_hi": np.quantile(ranks, 1 - a, axis=0, method="inverted_cdf").tolist(),
                     "tau_median": float(np.median(taus)) if taus.size else None}
    return out


# ---------------------------------------------------------------------------------------------- harness rank

@dataclass(frozen=True)
class Ranked:
    """What :func:`rank` returns: the ``ranking.json`` document, the text to print (within 120 columns; the same
    tables as ``ranking.md`` with short headers), the paths written."""

    doc: dict
    text: str
    paths: dict


#: The columns a long-format CSV must have.
LONG_COLUMNS = ("cell_id", "entrant", "challenge", "status")


def read_rows(paths: list) -> list[dict]:
    """Long-table rows of every input: a CSV (``sweep.csv``) as it is, each ``scores.json`` as one case named by
    its path. Raises HarnessError naming the file that cannot be read."""
    import csv

    from harness.table2 import load_scores

    rows: list[dict] = []
    seen: set[Path] = set()
    for p in map(Path, paths):
        if p.resolve() in seen:
            raise HarnessError("is given twice: each input is its own case", path=p, hint="name each file once")
        seen.add(p.resolve())
        if p.suffix.lower() == ".csv" and p.is_file():
            try:
                with p.open(newline="", encoding="utf-8") as fh:
                    reader = csv.DictReader(fh)
                    missing = [c for c in LONG_COLUMNS if c not in (reader.fieldnames or [])]
                    if missing:
                        raise HarnessError(f"lacks the column(s) {', '.join(missing)}", path=p,
                                           hint="a long table has cell_id, entrant, challenge, status and metric "
                                                "columns (one row per case and entrant), as sweep.csv")
                    rows += list(reader)
            except (OSError, UnicodeDecodeError, csv.Error) as exc:
                raise HarnessError(f"cannot read the CSV ({exc})", path=p) from None
        else:
            rows += rows_of_scores(load_scores(p), str(p))
    return rows


def rank(results: list, out_dir, *, seed: int = bs.DEFAULT_SEED, samples: int = bs.DEFAULT_SAMPLES,
         metric: str | None = None) -> Ranked:
    """Rank the entrants of several cases per challenge, and write ``ranking.json`` and ``ranking.md`` in ``out_dir``.

    Parameters
    ----------
    results : list of path-like
        ``scores.json`` files (or folders holding one), one case each, or long-format CSVs (``sweep.csv``).
    out_dir : path-like
        Where ``ranking.json`` and ``ranking.md`` are written (created; those two files replaced).
    seed, samples : int
        The bootstrap over the cases.
    metric : str, optional
        The column to rank by (smaller first); default per challenge its first ``case_metrics`` present.

    Returns
    -------
    Ranked

    Raises
    ------
    HarnessError
        An input that cannot be read, a metric no row has, no case at all.
    """
    from tabulate import tabulate

    from harness import challenges
    from harness.atomic import write_json, write_text

    if samples < 0:
        raise HarnessError(f"--bootstrap {samples} is negative", hint="give 0 or more resamples")
    rows = read_rows(results)
    doc: dict = {"schema": "harness.ranking/1", "seed": seed, "samples": samples, "alpha": ALPHA,
                 "inputs": [str(p) for p in results], "challenges": {}}
    text, printed = [], []
    for ci, spec in enumerate(challenges.registry().values()):
        mine = [r for r in rows if r.get("challenge") == spec.name]
        if not mine:
            continue
        columns = {k for r in mine for k, v in r.items() if v not in (None, "")}
        col = metric if metric is not None else next((c for c in spec.case_metrics if c in columns), None)
        if col is None or col not in columns:
            if metric is not None:
                raise HarnessError(f"no {spec.label} row has a value in column {metric!r}",
                                   hint=f"name one of: {', '.join(sorted(columns - set(LONG_COLUMNS)))}")
            continue
        cases, entrants, values = case_matrix(mine, col)
        ranks = schemes(values)
        n_wins, _ = wins(values)
        boot = case_bootstrap(values, samples, np.random.default_rng([seed, ci])) if samples > 0 else {}
        out = {"metric": col, "cases": cases, "entrants": entrants,
               "mean": np.mean(_finite(values), axis=0).tolist(), "median": np.median(_finite(values), axis=0).tolist(),
               "missing": np.sum(~np.isfinite(values), axis=0).tolist(), "wins": n_wins.tolist(),
               "ranks": {k: v.tolist() for k, v in ranks.items()}, "agreement": agreement(ranks), "bootstrap": boot}
        doc["challenges"][spec.name] = out
        order = np.argsort(ranks["mean-then-rank"], kind="stable")
        table = [[entrants[k], f"{values[np.isfinite(values[:, k]), k].mean():.4g}"
                  if np.isfinite(values[:, k]).any() else "-", int(np.sum(~np.isfinite(values[:, k])))]
                 + [f"{ranks[s][k]:g}" for s in SCHEMES] for k in order]
        headers = ["entrant", f"mean {col}", "missing", *SCHEMES]
        if boot:
            b = boot["mean-then-rank"]
            headers.append("mean rank 95 %")
            for row, k in zip(table, order):
                row.append(f"{b['rank_lo'][k]:g}-{b['rank_hi'][k]:g}")
        agree = "; ".join(f"{k}: {'-' if v is None else f'{v:.2f}'}" for k, v in out["agreement"].items())
        stable = "; ".join(f"{k}: {v['tau_median']:.2f}" for k, v in boot.items() if v["tau_median"] is not None)
        title = f"{spec.title}: {len(entrants)} entrants over {len(cases)} cases, ranked by {col}"
        notes = [f"Kendall's tau between schemes: {agree}"]
        if stable:
            notes.append(f"median Kendall's tau, full ranking vs bootstrap over cases: {stable}")
        text.append(f"{title}\n\n{tabulate(table, headers, tablefmt='github', disable_numparse=True)}\n\n"
                    + "".join(f"{n}\n" for n in notes))
        short = ["entrant", "mean", "missing", *(SCHEME_HEADERS[h] for h in SCHEMES), *headers[len(SCHEMES) + 3:]]
        printed.append("\n".join([textwrap.fill(title, TERMINAL_COLUMNS, break_on_hyphens=False), "",
                                   tabulate(table, short, disable_numparse=True, maxcolwidths=[40] + [None] * 7), "",
                                   *(textwrap.fill(n, TERMINAL_COLUMNS, subsequent_indent="  ", break_on_hyphens=False) for n in notes)]) + "\n")
    if not doc["challenges"]:
        raise HarnessError("no case to rank: no row has a challenge known here with a metric column",
                           path=results[0], hint="pass scores.json files or a long table such as sweep.csv")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    body = "\n".join(text)
    write_json(out_dir / "ranking.json", doc)
    write_text(out_dir / "ranking.md", f"# Ranking over cases\n\n{body}")
    return Ranked(doc, "\n".join(printed), {"ranking.json": out_dir / "ranking.json", "ranking.md": out_dir / "ranking.md"})
