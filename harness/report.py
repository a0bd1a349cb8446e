"""The HTML report: one self-contained page (figures embedded as base64 PNG) with the leaderboards,
figures like the paper's Fig. 8 (best C1 teams' IAS over the reference, whole video and 1 s close-up)
and Fig. 13 right (instantaneous frequency per view against the shaker), an overview of every team's
score, a small plot for each of the best teams (:data:`DEFAULT_TEAM_PLOTS` per challenge), and each
rejected team with its reason.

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

from harness import leaderboard  # noqa: E402
from harness.basis import Basis  # noqa: E402
from harness.evaluate import TeamScore, ranked  # noqa: E402

#: Per-team plots drawn for this many best teams of each challenge unless told (the overview shows them all).
DEFAULT_TEAM_PLOTS = 20
VIEW_COLOURS = {"direct": "tab:blue", "shadow": "tab:orange"}
MODE_NAMES = ("direct", "shadow")
CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:1.5em auto;max-width:1200px;color:#222;
padding:0 1em}
h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right;white-space:nowrap}
th{background:#f0f0f0;text-align:center;white-space:normal}
.board{overflow-x:auto}td:nth-child(2),td:last-child{text-align:left;white-space:normal}
#table2 td:first-child{text-align:left}
tr.rejected td{color:#a00}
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


def _label(r: TeamScore, metric: str) -> str:
    value = r.metric(metric)
    return f"{r.name} (E={100 * value:.3g} %)" if value is not None else r.name


def figure_c1(records: list[TeamScore], bases: list[Basis], best: int = 8) -> str | None:
    """Fig. 8: the ``best`` C1 teams' IAS over the reference (and truth), whole video and close-up; a data URI."""
    teams = [r for r in ranked(records, "c1") if r.ok][:best]
    curves = [b for b in bases if b.c1 is not None]
    if not teams or not curves:
        return None
    window = teams[0].closeup
    fig, (ax, az) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [2, 1]})
    for a in (ax, az):
        for b, style in zip(curves, ({"color": "k", "lw": 2.0}, {"color": "0.5", "lw": 1.2, "ls": "--"})):
            a.plot(b.c1["t_s"], b.c1["ias_hz"], label=b.name, zorder=3 if b.name == "reference" else 2, **style)
        for r in teams:
            a.plot(r.series["t_s"], r.series["ias_hz"], lw=0.9, label=_label(r, "e"))
        a.set_xlabel("time (s)")
        a.grid(alpha=0.3)
    ax.set_ylabel("IAS (rev/s)")
    ax.set_title("C1: best IAS curves, whole video")
    if window:
        t0, d = window["start_s"], window["duration_s"]
        ax.axvspan(t0, t0 + d, color="0.85", zorder=0)
        az.set_xlim(t0, t0 + d)
        ref = curves[0].c1
        m = (ref["t_s"] >= t0) & (ref["t_s"] <= t0 + d)
        if m.any():
            lo, hi = ref["ias_hz"][m].min(), ref["ias_hz"][m].max()
            pad = 0.25 * (hi - lo) + 0.02 * abs(hi) + 1e-9
            az.set_ylim(lo - pad, hi + pad)
    az.set_title("close-up (1 s window)" if window and abs(window["duration_s"] - 1) < 1e-9 else "close-up")
    az.legend(fontsize=7, loc="best")
    fig.tight_layout()
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


def figure_c2(records: list[TeamScore], bases: list[Basis], best: int = 3) -> str | None:
    """Fig. 13 right: the best C2 teams' instantaneous frequency per view against the shaker; a data URI."""
    teams = [r for r in ranked(records, "c2") if r.ok and r.series is not None][:best]
    tracks = [b for b in bases if b.c2_track is not None]
    if not teams or not tracks:
        return None
    fig, axes = plt.subplots(len(teams), 1, figsize=(10, 2.8 * len(teams)), squeeze=False, sharex=True)
    modes = next((b.c2_modes for b in bases if b.c2_modes), None)
    for a, r in zip(axes[:, 0], teams):
        sh = tracks[0].c2_track
        a.plot(sh["t_s"], sh["f_hz"], color="k", lw=1.5, label=f"shaker ({tracks[0].name})")
        for view, colour in VIEW_COLOURS.items():
            m = r.series["view"] == view
            if m.any():
                a.plot(r.series["t_s"][m], r.series["f_hz"][m], ".", ms=2.5, color=colour, label=f"{view} view")
        if modes:
            for view, f in modes.items():
                a.axhline(f, color=VIEW_COLOURS.get(view, "0.5"), ls=":", lw=1)
        track_e = r.metric("track_e")
        a.set_title(f"{r.name}" + (f" (track E={100 * track_e:.3g} %)" if track_e is not None else ""), fontsize=10)
        a.set_ylabel("frequency (Hz)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best", markerscale=3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    uri = png_data_uri(fig)
    plt.close(fig)
    return uri


def figure_overview(records: list[TeamScore], edges_pct: tuple[float, ...] = (2.0, 10.0, 50.0)) -> str | None:
    """Every scored team at a glance: C1 E and C2 mean mode error (%, log scale) by rank; a data URI.

    Baselines are drawn as open squares, contestants as dots; the C1 panel shows
    Table 2's band edges.
    """
    panels = []
    for challenge, metric, title in (("c1", "e", "C1: E"), ("c2", "mean_rel_mode_err", "C2: mean mode error")):
        rows = [r for r in ranked(records, challenge) if r.ok and r.metric(metric) is not None]
        if rows:
            panels.append((challenge, metric, title, rows))
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 3.2), squeeze=False)
    for a, (challenge, metric, title, rows) in zip(axes[0], panels):
        rank = np.arange(1, len(rows) + 1)
        value = np.array([100 * r.metric(metric) for r in rows])
        base = np.array([r.info.get("kind") == "baseline" for r in rows])
        floor = max(value[value > 0].min() if np.any(value > 0) else 1e-6, 1e-6) / 2
        value = np.maximum(value, floor)  # a perfect score still shows, at the bottom
        a.semilogy(rank[~base], value[~base], ".", color="tab:blue", ms=4, label="teams")
        if base.any():
            a.semilogy(rank[base], value[base], "s", mfc="none", color="tab:red", ms=5, label="baselines")
        if challenge == "c1":
            for edge in edges_pct:
                a.axhline(edge, color="0.6", ls=":", lw=1)
        n_rej = sum(not r.ok for r in ranked(records, challenge))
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


class TeamPlotter:
    """Small per-team plots on one reused figure (a few ms a plot).

    A curve plot (C1 IAS, C2 track) is drawn on the reference's scale, the same
    for every team of a challenge: the axes, ticks and reference curve are drawn
    once and kept as pixels, and each team's plot only draws its own curve over
    them (blitting; a curve far off the reference leaves the frame). A C2 team
    without a track gets its two modes beside the reference's, drawn whole.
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
        self.views = {v: ax.plot([], [], ".", ms=1.5, color=c)[0] for v, c in VIEW_COLOURS.items()}
        self.ref_modes, = ax.plot([], [], "ks", label="reference")
        self.team_modes, = ax.plot([], [], "r^", label="team")
        self.modes = next((b.c2_modes for b in bases if b.c2_modes), {})
        self._backgrounds: dict[str, tuple] = {}

    def close(self) -> None:
        plt.close(self.fig)

    def _clear(self) -> None:
        for line in (self.ref_line, self.team_line, self.ref_modes, self.team_modes, *self.views.values()):
            line.set_data([], [])

    def _background(self, key: str, curve: dict, values: str) -> None:
        """The axes and the reference curve of ``key`` (``c1``, ``c2``) on screen, drawn the first time only."""
        ax, canvas = self.ax, self.fig.canvas
        if key not in self._backgrounds:
            self._clear()
            if ax.get_legend():
                ax.get_legend().remove()
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
            ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
            t, v = curve["t_s"], curve[values]
            self.ref_line.set_data(t, v)
            if values == "ias_hz":
                ylim = (0.0, 1.4 * float(v.max()))
            else:
                pad = 0.2 * float(v.max() - v.min()) + 0.5
                ylim = (float(v.min()) - pad, float(v.max()) + pad)
            ax.set_xlim(float(t[0]), float(t[-1]))
            ax.set_ylim(*ylim)
            ax.set_ylabel("rev/s" if values == "ias_hz" else "Hz", fontsize=7)
            canvas.draw()
            self._backgrounds[key] = (canvas.copy_from_bbox(self.fig.bbox), ax.get_xlim(), ax.get_ylim())
        pixels, xlim, ylim = self._backgrounds[key]
        ax.set_xlim(xlim)  # the scale the pixels were drawn at (a modes plot may have changed it)
        ax.set_ylim(ylim)
        canvas.restore_region(pixels)

    def _blit(self, artists) -> str:
        """Draw ``artists`` over the restored background; the figure's pixels as a PNG data URI."""
        from PIL import Image  # matplotlib's own dependency

        for artist in artists:
            self.ax.draw_artist(artist)
        rgba = np.asarray(self.fig.canvas.buffer_rgba())
        buf = io.BytesIO()
        Image.fromarray(rgba[..., :3]).save(buf, format="png")
        return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")

    def _modes_plot(self, modes: list[float]) -> str:
        ax = self.ax
        self._clear()
        x = np.arange(len(MODE_NAMES))
        self.ref_modes.set_data(x, [self.modes.get(m, np.nan) for m in MODE_NAMES])
        self.team_modes.set_data(x, modes)
        ax.set_xticks(x, MODE_NAMES)
        ax.set_ylabel("Hz", fontsize=7)
        ax.legend(fontsize=6, loc="best")
        ax.relim()
        ax.autoscale(True)  # the curve plots fixed the limits
        ax.set_xlim(-0.5, len(MODE_NAMES) - 0.5)
        uri = png_data_uri(self.fig, dpi=self.DPI)
        self._backgrounds.clear()  # the axes changed: curve plots draw theirs again
        return uri

    def plot(self, r: TeamScore) -> str | None:
        """A data URI of the team's plot, or None when there is nothing to draw."""
        if not r.ok:
            return None
        if r.challenge == "c1":
            ref = next((b.c1 for b in self.bases if b.c1 is not None), None)
            if ref is None:
                return None
            self._background("c1", ref, "ias_hz")
            self._clear()
            self.team_line.set_data(r.series["t_s"], r.series["ias_hz"])
            return self._blit([self.team_line])
        ref = next((b.c2_track for b in self.bases if b.c2_track is not None), None)
        if r.series is None or ref is None:
            return self._modes_plot([r.submitted[f"{m}_hz"] for m in MODE_NAMES])
        self._background("c2", ref, "f_hz")
        self._clear()
        for view, line in self.views.items():
            m = r.series["view"] == view
            line.set_data(r.series["t_s"][m], r.series["f_hz"][m])
        return self._blit(self.views.values())


def _html_table(records: list[TeamScore], challenge: str) -> str:
    headers, rows = leaderboard.table(records, challenge)
    if not rows:
        return "<p>(no entries)</p>"
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join(
        f"<tr class=\"{'rejected' if row[-1].startswith('rejected') else 'ok'}\">"
        + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _img(uri: str | None, ident: str, alt: str) -> str:
    return f'<img class="fig" id="{ident}" alt="{html.escape(alt)}" src="{uri}">' if uri else \
        f'<p id="{ident}-missing">({html.escape(alt)}: nothing to draw)</p>'


def build_html(records: list[TeamScore], bases: list[Basis], table2_html: str = "", title: str = "harness report",
               team_plots: int | None = None, best: int = 8) -> str:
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
    """
    n_plots = DEFAULT_TEAM_PLOTS if team_plots is None else max(team_plots, 0)
    sources = ", ".join(f"{b.name} ({b.source})" for b in bases)
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
             f"<style>{CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>",
             f"<p class=\"meta\">Scored against: {html.escape(sources)}"
             f". Generated {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC}. E in %; see docs/scoring.md.</p>"]
    for challenge, ident in (("c1", "c1-leaderboard"), ("c2", "c2-leaderboard")):
        parts.append(f"<h2>{html.escape(leaderboard.TITLES[challenge])}</h2>"
                     f"<div class=\"board\" id=\"{ident}\">{_html_table(records, challenge)}</div>")
    if table2_html:
        parts.append(f"<h2>Table 2</h2><div id=\"table2\">{table2_html}</div>")
    parts.append("<h2>C1: best IAS curves (as the paper's Fig. 8)</h2>"
                 + _img(figure_c1(records, bases, best), "fig8", "C1 IAS curves"))
    parts.append("<h2>C2: instantaneous frequency per view (as the paper's Fig. 13, right)</h2>"
                 + _img(figure_c2(records, bases), "fig13", "C2 instantaneous frequency"))
    parts.append("<h2>Every team</h2>" + _img(figure_overview(records), "overview", "scores of every team"))
    rejected = [r for r in records if not r.ok]
    parts.append("<h2>Rejected</h2>")
    parts.append("<ul class=\"rejected\" id=\"rejected\">" + "".join(
        f"<li><b>{html.escape(r.name)}</b> ({html.escape(r.challenge or 'folder')}): {html.escape(r.reason or '')}</li>"
        for r in rejected) + "</ul>" if rejected else "<p id=\"rejected\">None.</p>")
    n_teams = max((len(ranked(records, c)) for c in ("c1", "c2")), default=0)
    parts.append("<h2>Teams</h2>" + (f"<p class=\"meta\">A plot for the {n_plots} best of each challenge; the others "
                                     "are in the overview above.</p>" if n_plots < n_teams else "")
                 + "<div class=\"teams\" id=\"teams\">")
    plotter = TeamPlotter(bases)
    try:
        for challenge in ("c1", "c2"):
            for k, r in enumerate(ranked(records, challenge)):
                uri = plotter.plot(r) if k < n_plots else None
                summary = (f"E={100 * r.metric('e'):.3g} %" if challenge == "c1" and r.metric("e") is not None else
                           f"mean mode error {100 * r.metric('mean_rel_mode_err'):.3g} %"
                           if r.metric("mean_rel_mode_err") is not None else "")
                text = summary if r.ok else f"rejected: {r.reason}"
                img = f'<img class="team-plot" alt="{html.escape(r.name)}" src="{uri}">' if uri else ""
                parts.append(f"<div class=\"team\"><b>{html.escape(r.name)}</b> {challenge.upper()}<br>"
                             f"{html.escape(text)}<br>{img}</div>")
    finally:
        plotter.close()
    parts.append("</div></body></html>")
    return "\n".join(parts)

