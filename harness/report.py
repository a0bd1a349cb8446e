"""The HTML report: one self-contained page (figures embedded as base64 PNG) with the leaderboards,
each challenge's figures (:meth:`harness.challenges.Challenge.figures`: C1's as the paper's Fig. 8,
best teams' IAS over the reference, whole video and 1 s close-up; C2's as Fig. 13 right,
instantaneous frequency per view against the shaker), an overview of every team's score, a small
plot for each of the best teams (:data:`DEFAULT_TEAM_PLOTS` per challenge), and each rejected team
with its reason.

Figures use matplotlib's Agg backend. Per-team plots reuse one figure and draw only the team's curve
over pixels kept from the first (:class:`TeamPlotter`, a few ms each).
"""

from __future__ import annotations

import base64
import html
import io
from datetime import datetime, timezone

import matplotlib

matplotlib.use("Agg")
import matplotlib.ticker  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harness import challenges, leaderboard  # noqa: E402
from harness.basis import Basis  # noqa: E402
from harness.evaluate import TeamScore, ranked  # noqa: E402

#: Per-team plots drawn for this many best teams of each challenge unless told (the overview shows them all).
DEFAULT_TEAM_PLOTS = 20
CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:1.5em auto;max-width:1320px;color:#222;
padding:0 1em}
h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right;white-space:nowrap}
th{background:#f0f0f0;text-align:center;white-space:normal}
.board{overflow-x:auto}td.name{text-align:left;white-space:normal;overflow-wrap:anywhere;min-width:8em}
td.status{text-align:left}td.reason,td.notes{text-align:left;white-space:normal}
.fill{width:0;min-width:100%}
.clamp{display:-webkit-box;-webkit-box-orient:vertical;-webkit-line-clamp:2;line-clamp:2;overflow:hidden}
.board p.meta{margin:.3em 0}
tr.notes td{border-top:none;color:#555}
details.more summary{cursor:pointer;color:#555;font-size:.85em}
#table2 td:first-child{text-align:left}
tr.rejected td{color:#a00}tr.rejected a{color:inherit}
img.fig{max-width:100%;border:1px solid #ddd}
.teams{display:flex;flex-wrap:wrap;gap:.5em}
.team{border:1px solid #ddd;padding:.3em;font-size:.8em;width:330px}
.team img{width:320px}
ul.rejected li{color:#a00}
.meta{color:#666;font-size:.85em}
"""


def png_data_uri(fig, dpi: int = 90) -> str:
    """The figure as a ``data:image/png;base64,...`` URI."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def figure_overview(records: list[TeamScore], edges_pct: tuple[float, ...] = (2.0, 10.0, 50.0)) -> str | None:
    """Every scored team at a glance: each challenge's summary metric (%, log scale) by rank; a data URI.

    Baselines are drawn as open squares, contestants as dots; the panel of the
    challenge Table 2 bins (C1) shows Table 2's band edges.
    """
    panels = []
    for spec in challenges.registry().values():
        metric, label = spec.summary_metric
        rows = [r for r in ranked(records, spec.name) if r.ok and r.metric(metric) is not None]
        if rows:
            panels.append((spec, metric, f"{spec.label}: {label}", rows))
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 3.2), squeeze=False)
    for a, (spec, metric, title, rows) in zip(axes[0], panels):
        rank = np.arange(1, len(rows) + 1)
        value = np.array([100 * r.metric(metric) for r in rows])
        base = np.array([r.info.get("kind") == "baseline" for r in rows])
        floor = max(value[value > 0].min() if np.any(value > 0) else 1e-6, 1e-6) / 2
        value = np.maximum(value, floor)  # a perfect score still shows, at the bottom
        a.semilogy(rank[~base], value[~base], ".", color="tab:blue", ms=4, label="teams")
        if base.any():
            a.semilogy(rank[base], value[base], "s", mfc="none", color="tab:red", ms=5, label="baselines")
        if spec.table2_metric == metric:
            for edge in edges_pct:
                a.axhline(edge, color="0.6", ls=":", lw=1)
        n_rej = sum(not r.ok for r in ranked(records, spec.name))
        a.set_title(f"{title} of {len(rows)} teams by rank" + (f" ({n_rej} rejected, not shown)" if n_rej else ""),
                    fontsize=10)
        a.set_xlabel("rank")
        a.set_ylabel("%")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7, loc="upper left")
    fig.subplots_adjust(left=0.07 * 2 / len(panels), right=0.98, bottom=0.15, top=0.9, wspace=0.18)  # no tight_layout
    uri = png_data_uri(fig, dpi=72)
    plt.close(fig)
    return uri


#: Teams drawn in a blob plot and a significance map (the best; the others are in scores.json).
STABILITY_TEAMS = 30


def figure_blob(stability, teams: int = STABILITY_TEAMS) -> str | None:
    """The blob plot of a ranking (challengeR's): each team's bootstrap rank frequencies; a data URI.

    One column per team (the best ``teams``, by point score), a disc at each
    rank it takes with area proportional to how often, a cross at its median
    rank and a line over its 95 % rank interval.
    """
    if stability.ranks is None:
        return None
    k = min(teams, len(stability.teams))
    freq = stability.ranks["frequency"][:k]
    fig, ax = plt.subplots(figsize=(max(4.0, 0.32 * k + 1.5), 3.6))
    x, y = np.nonzero(freq)
    ax.scatter(x + 1, y + 1, s=300 * freq[x, y], color="tab:blue", alpha=0.6, lw=0)
    lo, hi = stability.ranks["interval"][:, :k]
    ax.vlines(np.arange(1, k + 1), lo, hi, color="k", lw=0.8)
    ax.plot(np.arange(1, k + 1), stability.ranks["median"][:k], "kx", ms=5)
    ax.plot([0.5, k + 0.5], [0.5, k + 0.5], color="0.7", lw=0.8, ls=":")
    ax.set_xticks(np.arange(1, k + 1), [_short(r.name) for r in stability.teams[:k]], rotation=70, fontsize=7)
    ax.set_ylabel("rank in the resamples")
    ax.set_ylim(0.5, max(k, int(np.max(hi))) + 0.5)
    ax.invert_yaxis()
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.12, right=0.98, top=0.97, bottom=0.25)  # no tight_layout: it measures every label
    uri = png_data_uri(fig, dpi=72)
    plt.close(fig)
    return uri


def figure_significance(stability, teams: int = STABILITY_TEAMS, level: float = 0.95) -> str | None:
    """The significance map of a ranking: ``P(row team's score < column team's)`` for the best ``teams``;
    cells of at least ``level`` (the row is significantly better) are outlined; a data URI."""
    if stability.p_better is None:
        return None
    k = min(teams, len(stability.teams))
    p = stability.p_better[:k, :k]
    fig, ax = plt.subplots(figsize=(max(4.0, 0.28 * k + 2.5), max(3.5, 0.28 * k + 1.5)))
    im = ax.imshow(p, cmap="RdBu", vmin=0, vmax=1)
    rows, cols = np.nonzero(p >= level)
    ax.scatter(cols, rows, marker="s", s=max(4.0, 2400 / k ** 2), facecolors="none", edgecolors="k", lw=0.6)
    names = [_short(r.name) for r in stability.teams[:k]]
    ax.set_xticks(np.arange(k), names, rotation=70, fontsize=7)
    ax.set_yticks(np.arange(k), names, fontsize=7)
    fig.colorbar(im, ax=ax, label="P(row better than column)")
    fig.subplots_adjust(left=0.2, right=0.95, top=0.97, bottom=0.2)  # no tight_layout: it measures every label
    uri = png_data_uri(fig, dpi=72)
    plt.close(fig)
    return uri


def _short(name: str, width: int = 16) -> str:
    return name if len(name) <= width else name[:width - 1] + "~"


def _stability_html(assessment) -> str:
    """The report's section on the rankings' stability: per challenge and basis, blob plot and significance map."""
    parts = []
    for (challenge, basis), s in assessment.stability.items():
        if s.ranks is None:
            continue
        spec = challenges.get(challenge)
        k = min(STABILITY_TEAMS, len(s.teams))
        n_groups = int(s.groups.max()) if s.groups is not None and s.groups.size else 0
        parts.append(f"<h3>{html.escape(spec.label)} against {html.escape(basis)}</h3>"
                     f"<p class=\"meta\">{assessment.samples} resamples of the frames in blocks of {s.block_frames} "
                     f"frames ({s.block_frames * s.period_s:.3g} s), seed {assessment.seed}; {len(s.teams)} teams in "
                     f"{n_groups} groups that cannot be told apart at {100 * assessment.level:g} %"
                     + (f"; the best {k} drawn" if k < len(s.teams) else "") + ".</p>"
                     + _img(figure_blob(s), f"{challenge}-{basis}-blob", f"{spec.label} blob plot")
                     + _img(figure_significance(s, level=assessment.level), f"{challenge}-{basis}-significance",
                            f"{spec.label} significance map"))
    if not parts:
        return ""
    return ("<h2 id=\"stability\">Ranking stability</h2><p class=\"meta\">Blob plot: how often each team takes each "
            "rank when the frames are resampled (disc area), its median rank (cross) and 95 % interval (line). "
            "Significance map: P(row team's error &lt; column team's) over the same resamples; outlined: at least "
            "95 %.</p>" + "".join(parts))


class TeamPlotter:
    """Small per-team plots on one reused figure (a few ms a plot), drawn for the challenges.

    A challenge's :meth:`~harness.challenges.Challenge.team_plot` calls one of
    :meth:`curve_plot` (a team's curve over the reference's), :meth:`points_plot`
    (groups of points over the reference's curve) or :meth:`modes_plot` (a few
    named values beside the reference's). The curve plots of a challenge share
    the reference's scale: the axes, ticks and reference curve are drawn once
    and kept as pixels, and each team's plot only draws its own artists over
    them (blitting; a curve far off the reference leaves the frame).
    """

    DPI = 72

    def __init__(self, bases: list[Basis]):
        self.bases = bases
        self.fig, self.ax = plt.subplots(figsize=(3.6, 1.8), dpi=self.DPI)
        self.fig.subplots_adjust(left=0.14, right=0.98, top=0.96, bottom=0.16)
        ax = self.ax
        ax.tick_params(labelsize=6)
        ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))  # few tick labels: they are most of the time
        self.ref_line, = ax.plot([], [], color="k", lw=1.2)
        self.team_line, = ax.plot([], [], color="tab:red", lw=0.7)
        self.points: dict[str, matplotlib.lines.Line2D] = {}
        self.ref_modes, = ax.plot([], [], "ks", label="reference")
        self.team_modes, = ax.plot([], [], "r^", label="team")
        self._backgrounds: dict[str, tuple] = {}

    def close(self) -> None:
        plt.close(self.fig)

    def _clear(self) -> None:
        for line in (self.ref_line, self.team_line, self.ref_modes, self.team_modes, *self.points.values()):
            line.set_data([], [])

    def _background(self, key: str, t_s: np.ndarray, ref: np.ndarray, ylim: tuple[float, float], unit: str) -> None:
        """The axes and the reference curve of ``key`` (a challenge) on screen, drawn the first time only."""
        ax, canvas = self.ax, self.fig.canvas
        if key not in self._backgrounds:
            self._clear()
            if ax.get_legend():
                ax.get_legend().remove()
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
            ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
            self.ref_line.set_data(t_s, ref)
            ax.set_xlim(float(t_s[0]), float(t_s[-1]))
            ax.set_ylim(*ylim)
            ax.set_ylabel(unit, fontsize=7)
            canvas.draw()
            self._backgrounds[key] = (canvas.copy_from_bbox(self.fig.bbox), ax.get_xlim(), ax.get_ylim())
        pixels, xlim, ylim = self._backgrounds[key]
        ax.set_xlim(xlim)  # the scale the pixels were drawn at (a modes plot may have changed it)
        ax.set_ylim(ylim)
        canvas.restore_region(pixels)
        self._clear()

    def _blit(self, artists) -> str:
        """Draw ``artists`` over the restored background; the figure's pixels as a PNG data URI."""
        from PIL import Image  # matplotlib's own dependency

        for artist in artists:
            self.ax.draw_artist(artist)
        rgba = np.asarray(self.fig.canvas.buffer_rgba())
        buf = io.BytesIO()
        Image.fromarray(rgba[..., :3]).save(buf, format="png")
        return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")

    def curve_plot(self, key: str, ref_t_s, ref, t_s, values, *, ylim: tuple[float, float], unit: str) -> str:
        """A team's curve ``(t_s, values)`` over the reference curve of ``key``; a PNG data URI."""
        self._background(key, ref_t_s, ref, ylim, unit)
        self.team_line.set_data(t_s, values)
        return self._blit([self.team_line])

    def points_plot(self, key: str, ref_t_s, ref, groups: dict, *, ylim: tuple[float, float], unit: str) -> str:
        """Groups of points ``{label: (t_s, values, colour)}`` over the reference curve of ``key``; a PNG data URI."""
        self._background(key, ref_t_s, ref, ylim, unit)
        for label, (t, v, colour) in groups.items():
            if label not in self.points:
                self.points[label], = self.ax.plot([], [], ".", ms=1.5, color=colour)
            self.points[label].set_data(t, v)
        return self._blit([self.points[label] for label in groups])

    def modes_plot(self, names, ref_values, team_values, unit: str) -> str:
        """A few named values of a team (triangles) beside the reference's (squares); a PNG data URI."""
        ax = self.ax
        self._clear()
        x = np.arange(len(names))
        self.ref_modes.set_data(x, ref_values)
        self.team_modes.set_data(x, team_values)
        ax.set_xticks(x, names)
        ax.set_ylabel(unit, fontsize=7)
        ax.legend(fontsize=6, loc="best")
        ax.relim()
        ax.autoscale(True)  # the curve plots fixed the limits
        ax.set_xlim(-0.5, len(names) - 0.5)
        uri = png_data_uri(self.fig, dpi=self.DPI)
        self._backgrounds.clear()  # the axes changed: curve plots draw theirs again
        return uri

    def plot(self, r: TeamScore) -> str | None:
        """A data URI of the team's plot, or None when there is nothing to draw."""
        return challenges.get(r.challenge).team_plot(self, r) if r.ok else None


def _html_grid(headers: list[str], rows: list[str]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def _html_table(records: list[TeamScore], challenge: str, anchors: dict[tuple, str]) -> str:
    """A leaderboard without the side estimates (below it in a ``<details>``), fitting a 1400 px window.

    A rejected team's reason takes the width of the row's metric columns, cut to
    two lines: it is whole in a tooltip and in the list of rejected teams, whose
    ids are ``anchors[(team, challenge)]``. A scored team's notes get a row under it.
    """
    headers, rows = leaderboard.table(records, challenge, estimates=False)
    if not rows:
        return "<p>(no entries)</p>"
    bases = leaderboard.bases_of(ranked(records, challenge))
    pair = f" ({leaderboard.pair_label(bases)})" if len(bases) > 1 else ""
    caption = f"<p class=\"meta\">Each metric: {' / '.join(bases)}.</p>" if pair else ""
    body = []
    for r, row in zip(ranked(records, challenge), rows):
        cells = f"<td>{html.escape(row[0])}</td><td class=\"name\">{html.escape(row[1])}</td>"
        status = "ok" if r.ok else "rejected"  # the run column says when its limits were weak
        if r.ok:
            cells += "".join(f"<td>{html.escape(c)}</td>" for c in row[2:-1])
            body.append(f"<tr class=\"ok\">{cells}<td class=\"status\">{html.escape(status)}</td></tr>")
            body += [f"<tr class=\"notes\"><td></td><td class=\"notes\" colspan=\"{len(headers) - 1}\">"
                     f"<div class=\"fill\">note: {html.escape(note)}</div></td></tr>" for note in r.notes]
            continue
        reason = html.escape(r.reason or "")
        run = row[headers.index("run")] if "run" in headers else ""
        status += f" (run {run})" if run else ""
        body.append(f"<tr class=\"rejected\">{cells}<td class=\"reason\" colspan=\"{len(headers) - 2}\">"
                    f"<div class=\"fill clamp\" title=\"{reason}\"><a href=\"#{anchors[(r.team, r.challenge)]}\">"
                    f"{html.escape(status)}</a>: {reason}</div></td></tr>")
    text = caption + _html_grid([h.removesuffix(pair) for h in headers], body)
    side_headers, side_rows = leaderboard.estimate_table(records, challenge)
    if side_rows:
        hidden = [h.removesuffix(pair) for h in side_headers[2:]]
        side = [f"<tr>{''.join(f'<td>{html.escape(c)}</td>' for c in row)}</tr>" for row in side_rows]
        text += (f"<details class=\"more\"><summary>{len(hidden)} more column{'s' if len(hidden) > 1 else ''}, "
                 f"the side estimates (never ranked): {html.escape(', '.join(hidden))}. Every column is also in "
                 f"leaderboard.csv.</summary>{_html_grid(side_headers[:2] + hidden, side)}</details>")
    return text


def _img(uri: str | None, ident: str, alt: str) -> str:
    return f'<img class="fig" id="{ident}" alt="{html.escape(alt)}" src="{uri}">' if uri else \
        f'<p id="{ident}-missing">({html.escape(alt)}: nothing to draw)</p>'


def build_html(records: list[TeamScore], bases: list[Basis], table2_html: str = "", title: str = "harness report",
               team_plots: int | None = None, best: int = 8, assessment=None) -> str:
    """The whole report as one HTML string.

    Parameters
    ----------
    records : list of TeamScore
    bases : list of Basis
        What the records were scored against (reference first), for the curves.
    table2_html : str
        Table 2, as an HTML fragment.
    team_plots : int, optional
        Draw per-team plots for this many best teams of each challenge (None:
        :data:`DEFAULT_TEAM_PLOTS`; 0: none; ``len(records)`` or more: all). The
        other teams are listed without a plot; the overview figure shows every one.
    best : int
        Teams in the Fig. 8 figure.
    assessment : harness.uncertainty.Assessment, optional
        The bootstrap: the reference's share under each leaderboard, the blob plots and significance maps.
    """
    n_plots = DEFAULT_TEAM_PLOTS if team_plots is None else max(team_plots, 0)
    sources = ", ".join(f"{b.name} ({b.source})" for b in bases)
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
             f"<style>{CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>",
             f"<p class=\"meta\">Scored against: {html.escape(sources)}"
             f". Generated {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC}. E in %; see docs/scoring.md.</p>"]
    specs = list(challenges.registry().values())
    rejected = [r for r in records if not r.ok]
    anchors = {(r.team, r.challenge): f"why-{k}" for k, r in enumerate(rejected)}
    for spec in specs:
        share = leaderboard.share_line(spec, assessment.shares.get(spec.name)) if assessment is not None else ""
        parts.append(f"<h2>{html.escape(spec.title)}</h2><div class=\"board\" id=\"{spec.name}-leaderboard\">"
                     f"{_html_table(records, spec.name, anchors)}"
                     + (f"<p class=\"meta\" id=\"{spec.name}-reference-share\">{html.escape(share)}</p>" if share
                        else "") + "</div>")
    if table2_html:
        parts.append(f"<h2>Table 2</h2><div id=\"table2\">{table2_html}</div>")
    for spec in specs:
        for fig in spec.figures(records, bases, best):
            parts.append(f"<h2>{html.escape(fig.heading)}</h2>" + _img(fig.uri, fig.ident, fig.alt))
    if assessment is not None:
        parts.append(_stability_html(assessment))
    parts.append("<h2>Every team</h2>" + _img(figure_overview(records), "overview", "scores of every team"))
    parts.append("<h2>Rejected</h2>")
    parts.append("<ul class=\"rejected\" id=\"rejected\">" + "".join(
        f"<li id=\"{anchors[(r.team, r.challenge)]}\"><b>{html.escape(r.name)}</b> "
        f"({html.escape(r.challenge or 'folder')}): {html.escape(r.reason or '')}</li>"
        for r in rejected) + "</ul>" if rejected else "<p id=\"rejected\">None.</p>")
    n_teams = max((len(ranked(records, spec.name)) for spec in specs), default=0)
    parts.append("<h2>Teams</h2>" + (f"<p class=\"meta\">A plot for the {n_plots} best of each challenge; the others "
                                     "are in the overview above.</p>" if n_plots < n_teams else "")
                 + "<div class=\"teams\" id=\"teams\">")
    plotter = TeamPlotter(bases)
    try:
        for spec in specs:
            for k, r in enumerate(ranked(records, spec.name)):
                uri = plotter.plot(r) if k < n_plots else None
                text = spec.card_summary(r) if r.ok else f"rejected: {r.reason}"
                img = f'<img class="team-plot" alt="{html.escape(r.name)}" src="{uri}">' if uri else ""
                parts.append(f"<div class=\"team\"><b>{html.escape(r.name)}</b> {spec.label}<br>"
                             f"{html.escape(text)}<br>{img}</div>")
    finally:
        plotter.close()
    parts.append("</div></body></html>")
    return "\n".join(parts)

