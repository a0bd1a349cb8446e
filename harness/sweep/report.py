"""A sweep's ``report.html``: each entrant's metric against each axis, heatmaps, and breaking points.

An entrant *breaks* on a condition when one of its challenge's breaking metrics (``Challenge.breaking``,
against the truth) reaches its limit, or when it gives no scored result there (its run crashed, timed out,
was rejected). Its **badness** on a cell is the largest ``|metric| / limit`` (infinite without a result);
per axis value, the median over the seeds and the other axes' values. The **breaking point** on an axis
is the first value, in the spec's order, whose median badness reaches 1, interpolated between the grid
values around it (linearly in log badness, and in log value on a log axis); "holds over the whole range"
when none does.
"""

from __future__ import annotations

import html
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from harness import challenges as registry
from harness.atomic import write_text
from harness.sweep.outputs import metric_column, rows
from harness.sweep.spec import Axis, Spec

HOLDS = "holds over the whole range"
#: The share of the decode-only frame rate every run should reach (``docs/sweep.md``, "Speed").
SPEED_TARGET = 0.8


def badness(row: dict[str, Any], breaking: tuple[tuple[str, float], ...]) -> float:
    """The largest ``|metric| / limit`` of a row (``inf`` without a scored result)."""
    if row.get("status") != "ok":
        return math.inf
    worst = 0.0
    for metric, limit in breaking:
        v = row.get(metric_column(metric, "truth"))
        if v is None:
            return math.inf
        worst = max(worst, abs(float(v)) / limit)
    return worst


def is_numeric(values) -> bool:
    """Whether an axis's values are numbers; a knob such as ``background`` takes names (a categorical axis)."""
    return all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in values)


def fmt(value, digits: int = 4) -> str:
    """An axis value as the report writes it: a number to ``digits`` significant digits, a name as it is."""
    return format(value, f".{digits}g") if is_numeric([value]) else str(value)


def is_log(values) -> bool:
    """Whether an axis is drawn on a log scale: positive numbers spanning a decade or more."""
    if not is_numeric(values):
        return False
    v = np.asarray([float(x) for x in values])
    return bool(v.size > 1 and np.all(v > 0) and v.max() / v.min() >= 10)


def by_value(table: list[dict], axis: Axis, entrant: str, key) -> dict[Any, list[float]]:
    """``key(row)`` of ``entrant``'s rows grouped by their value on ``axis``."""
    groups: dict[Any, list[float]] = defaultdict(list)
    for r in table:
        if r["entrant"] == entrant and axis.label in r:
            groups[r[axis.label]].append(key(r))
    return groups


def breaking_point(values: list[float], bad: list[float], log_axis: bool) -> tuple[float | None, str]:
    """The first value where the median badness ``bad`` reaches 1, interpolated, and a sentence saying it.

    Parameters
    ----------
    values : list of float
        The axis values, in the spec's order.
    bad : list of float
        Median badness at each (``inf``: no result).
    log_axis : bool
        Interpolate in log value.

    Returns
    -------
    (float or None, str)
        The point (None when it holds) and its description.
    """
    for k, (v, b) in enumerate(zip(values, bad)):
        if not b >= 1:
            continue
        if k == 0:
            return float(v), f"broken from the first value ({v:.4g})"
        v0, b0 = float(values[k - 1]), bad[k - 1]
        if not math.isfinite(b) or b0 <= 0:
            return float(v), f"breaks between {v0:.4g} and {v:.4g} (no result at {v:.4g})"
        u = (0 - math.log(b0)) / (math.log(b) - math.log(b0)) if b != b0 else 1.0
        if log_axis and v0 > 0 and v > 0:
            point = math.exp(math.log(v0) + u * (math.log(v) - math.log(v0)))
        else:
            point = v0 + u * (float(v) - v0)
        return point, f"{point:.4g} (between {v0:.4g} and {v:.4g})"
    return None, HOLDS


def broken_values(values: list, bad: list[float]) -> tuple[None, str]:
    """On a categorical axis (names, not an order): the values where the median badness reaches 1.

    Returns
    -------
    (None, str)
        No point (there is nothing to interpolate between names) and the sentence listing those values.
    """
    broken = [fmt(v) for v, b in zip(values, bad) if b >= 1]
    return None, f"broken with {', '.join(broken)}" if broken else HOLDS


def breaking_points(spec: Spec, records: list[dict]) -> list[dict[str, Any]]:
    """Per challenge, axis and entrant: ``{"challenge", "axis", "entrant", "point", "text", "values", "badness"}``."""
    table = rows(records)
    out = []
    for name in spec.challenges:
        breaking = registry.get(name).breaking
        mine = [r for r in table if r["challenge"] == name]
        entrants = list(dict.fromkeys(r["entrant"] for r in mine))
        for axis in spec.axes_of(name):
            for entrant in entrants:
                groups = by_value(mine, axis, entrant, lambda r: badness(r, breaking))
                values = [v for v in axis.values if v in groups]
                med = [float(np.median(groups[v])) for v in values]
                point, text = (breaking_point(values, med, axis.log or is_log(values)) if is_numeric(values)
                               else broken_values(values, med))
                out.append({"challenge": name, "axis": axis.label, "entrant": entrant, "point": point, "text": text,
                            "values": values, "badness": med})
    return out


# ------------------------------------------------------------------------------------------ figures


def axis_figure(table: list[dict], axis: Axis, challenge: str) -> str | None:
    """Each entrant's breaking metrics against ``axis``: median over seeds and the other axes, min-max band."""
    from harness.report import plt, png_data_uri

    breaking = registry.get(challenge).breaking
    mine = [r for r in table if r["challenge"] == challenge and axis.label in r]
    entrants = list(dict.fromkeys(r["entrant"] for r in mine))
    if not mine or not breaking:
        return None
    fig, axes = plt.subplots(1, len(breaking), figsize=(5.2 * len(breaking), 3.6), squeeze=False)
    for ax, (metric, limit) in zip(axes[0], breaking):
        col = metric_column(metric, "truth")
        for entrant in entrants:
            groups = by_value(mine, axis, entrant, lambda r: abs(r[col]) if r.get(col) is not None
                              and r.get("status") == "ok" else math.nan)
            xs = [v for v in axis.values if v in groups]
            ys = [np.asarray(groups[v], float) for v in xs]
            if not is_numeric(axis.values):          # names: drawn at their places in the spec's order
                xs = [axis.values.index(v) for v in xs]
            med = [np.nanmedian(y) if np.isfinite(y).any() else math.nan for y in ys]
            line, = ax.plot(xs, med, "o-", label=entrant, ms=4)
            lo = [np.nanmin(y) if np.isfinite(y).any() else math.nan for y in ys]
            hi = [np.nanmax(y) if np.isfinite(y).any() else math.nan for y in ys]
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
            failed = [x for x, y in zip(xs, ys) if not np.isfinite(y).any()]
            if failed:
                ax.plot(failed, [limit * 30] * len(failed), "x", color=line.get_color(), ms=8)
        ax.axhline(limit, color="k", ls="--", lw=0.8)
        if not is_numeric(axis.values):
            ax.set_xticks(range(len(axis.values)), [fmt(v) for v in axis.values])
        ax.set_yscale("log")
        if is_log(axis.values):
            ax.set_xscale("log")
        ax.set_xlabel(axis.label)
        ax.set_ylabel(f"|{metric}| vs truth (limit {limit:g}; x: no result)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{challenge}: against {axis.label} (median over seeds, band min-max)", fontsize=10)
    fig.tight_layout()
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


def heatmap_figure(table: list[dict], a: Axis, b: Axis, challenge: str) -> str | None:
    """Per entrant, the median badness on the grid of two axes swept together (log colour; 1 = breaks)."""
    from harness.report import plt, png_data_uri

    breaking = registry.get(challenge).breaking
    mine = [r for r in table if r["challenge"] == challenge and a.label in r and b.label in r]
    entrants = list(dict.fromkeys(r["entrant"] for r in mine))
    if not mine:
        return None
    fig, axes = plt.subplots(1, len(entrants), figsize=(3.4 * len(entrants), 3.2), squeeze=False)
    for ax, entrant in zip(axes[0], entrants):
        grid = np.full((len(b.values), len(a.values)), np.nan)
        for i, vb in enumerate(b.values):
            for j, va in enumerate(a.values):
                bad = [badness(r, breaking) for r in mine if r["entrant"] == entrant and r[a.label] == va
                       and r[b.label] == vb]
                if bad:
                    grid[i, j] = min(float(np.median(bad)), 1e3)
        im = ax.imshow(np.log10(np.maximum(grid, 1e-4)), origin="lower", cmap="RdYlGn_r", vmin=-2, vmax=2,
                       aspect="auto")
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                if np.isfinite(grid[i, j]):
                    ax.text(j, i, "fail" if grid[i, j] >= 1e3 else f"{grid[i, j]:.2g}", ha="center", va="center",
                            fontsize=6)
        ax.set_xticks(range(len(a.values)), [fmt(v, 3) for v in a.values], fontsize=7)
        ax.set_yticks(range(len(b.values)), [fmt(v, 3) for v in b.values], fontsize=7)
        ax.set_xlabel(a.label, fontsize=8)
        ax.set_ylabel(b.label, fontsize=8)
        ax.set_title(entrant, fontsize=9)
    fig.colorbar(im, ax=list(axes[0]), label="log10 badness (0: breaks)")
    fig.suptitle(f"{challenge}: badness = max |metric| / limit", fontsize=10)
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


# ------------------------------------------------------------------------------------------ the page


def _img(uri: str | None, alt: str) -> str:
    return f'<img class="fig" alt="{html.escape(alt)}" src="{uri}">' if uri else ""


def page(spec: Spec, records: list[dict]) -> str:
    """The report's HTML."""
    from harness.report import CSS

    table = rows(records)
    failed = [r for r in records if r.get("status") != "ok"]
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>harness sweep: {html.escape(spec.name)}"
             f"</title><style>{CSS}</style></head><body>",
             f"<h1>harness sweep: {html.escape(spec.name)}</h1>",
             f"<p class='meta'>{len(records)} cells ({len(failed)} failed), {len(table)} runs; base preset "
             f"{html.escape(spec.contest or spec.preset)}, seeds {', '.join(map(str, spec.seeds))}; entrants "
             f"{html.escape(', '.join(Path(e).name for e in spec.entrants))}. Breaking: "
             + "; ".join(f"{c}: " + " or ".join(f"|{m}| &ge; {lim:g}" for m, lim in registry.get(c).breaking)
                         for c in spec.challenges) + " (against the truth).</p>",
             "<h2 id='breaking'>Breaking points</h2><table><tr><th>challenge</th><th>axis</th><th>entrant</th>"
             "<th>breaking point</th><th>median badness per value</th></tr>"]
    for bp in breaking_points(spec, records):
        bads = ", ".join(f"{fmt(v, 3)}: {'fail' if not math.isfinite(b) else format(b, '.2g')}"
                         for v, b in zip(bp["values"], bp["badness"]))
        parts.append(f"<tr><td>{bp['challenge']}</td><td>{html.escape(bp['axis'])}</td>"
                     f"<td class='name'>{html.escape(bp['entrant'])}</td><td>{html.escape(bp['text'])}</td>"
                     f"<td class='reason'>{bads}</td></tr>")
    parts.append("</table>")
    for name in spec.challenges:
        axes = spec.axes_of(name)
        parts.append(f"<h2 id='{name}'>{html.escape(registry.get(name).label)}</h2>")
        for axis in axes:
            parts.append(_img(axis_figure(table, axis, name), f"{name} against {axis.label}"))
        pairs = [(a, b) for i, a in enumerate(axes) for b in axes[i + 1:]] if spec.grid == "product" else []
        for a, b in pairs:
            parts.append(_img(heatmap_figure(table, a, b, name), f"{name}: {a.label} x {b.label}"))
    parts += speed_section(table)
    if failed:
        parts.append("<h2 id='failed'>Failed cells</h2><ul class='rejected'>")
        parts += [f"<li>{html.escape(r['cell_id'])} {html.escape(str(r.get('point')))} seed {r['seed']}: "
                  f"{html.escape(r.get('reason', ''))}</li>" for r in failed]
        parts.append("</ul>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def slow_runs(table: list[dict], key: str = "fps_ratio", target: float = SPEED_TARGET) -> list[dict]:
    """The rows of ``sweep.csv`` whose ``key`` ratio is below ``target``, slowest first."""
    return sorted((r for r in table if r.get(key) is not None and r[key] < target), key=lambda r: r[key])


def _g(value, spec: str) -> str:
    return "" if value is None else format(value, spec)


def speed_section(table: list[dict]) -> list[str]:
    """The report's speed section: the runs below :data:`SPEED_TARGET` of the decode-only entrant's frame
    rate (``fps_ratio``: both sandboxed runs, start-up included), and how many are below it against the
    in-process decode (``fps_ratio_inproc``: no start-up on that side)."""
    slow, slow_inproc = slow_runs(table), slow_runs(table, "fps_ratio_inproc")
    parts = [f"<h2 id='speed'>Speed</h2><p>{len(slow)} of {len(table)} runs below {SPEED_TARGET:g} of the "
             "decode-only frame rate of their video (<code>fps_ratio</code>: the decode-only entrant, a sandboxed "
             "run that decodes every frame and nothing else; both rates count the sandbox's and the interpreter's "
             f"start). Against the worker's in-process decode (<code>fps_ratio_inproc</code>, no start-up): "
             f"{len(slow_inproc)} below.</p>"]
    if slow:
        parts.append("<table><tr><th>cell</th><th>entrant</th><th>frames/s</th><th>decode-only frames/s</th>"
                     "<th>ratio</th><th>in-process decode frames/s</th><th>ratio to it</th></tr>")
        parts += [f"<tr><td>{html.escape(r['cell_id'])}</td><td class='name'>{html.escape(r['entrant'])}</td>"
                  f"<td>{r['fps']:.3g}</td><td>{r['decode_fps']:.3g}</td><td>{r['fps_ratio']:.2f}</td>"
                  f"<td>{_g(r.get('decode_fps_inproc'), '.3g')}</td>"
                  f"<td>{_g(r.get('fps_ratio_inproc'), '.2f')}</td></tr>"
                  for r in slow]
        parts.append("</table>")
    return parts


def write(out_dir: Path, spec: Spec, records: list[dict]) -> Path:
    return write_text(Path(out_dir) / "report.html", page(spec, records))
