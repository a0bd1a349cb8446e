"""The HTML report: one self-contained page (figures embedded as base64 PNG) with the leaderboards,
figures like the paper's Fig. 8 (best C1 teams' IAS over the reference, whole video and 1 s close-up)
and Fig. 13 right (instantaneous frequency per view against the shaker), a small plot per team, and
each rejected team with its reason.

Figures use matplotlib's Agg backend. Per-team plots reuse one figure (about 10 ms each).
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


class TeamPlotter:
    """Small per-team plots on one reused figure whose lines get new data (about 25 ms a plot)."""

    def __init__(self, bases: list[Basis]):
        self.bases = bases
        self.fig, self.ax = plt.subplots(figsize=(3.6, 1.8))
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

    def close(self) -> None:
        plt.close(self.fig)

    def _show(self, curve: dict | None, values: str, team_t=None, team_v=None, views=None, modes=None) -> None:
        for line in (self.ref_line, self.team_line, self.ref_modes, self.team_modes, *self.views.values()):
            line.set_data([], [])
        ax = self.ax
        if modes is not None:
            x = np.arange(len(MODE_NAMES))
            self.ref_modes.set_data(x, [self.modes.get(m, np.nan) for m in MODE_NAMES])
            self.team_modes.set_data(x, modes)
            ax.set_xticks(x, MODE_NAMES)
            ax.set_ylabel("Hz", fontsize=7)
            ax.legend(fontsize=6, loc="best")
        else:
            if ax.get_legend():
                ax.get_legend().remove()
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
            ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
            self.ref_line.set_data(curve["t_s"], curve[values])
            if views is None:
                self.team_line.set_data(team_t, team_v)
            else:
                for view, line in self.views.items():
                    m = views == view
                    line.set_data(team_t[m], team_v[m])
            ax.set_ylabel("rev/s" if values == "ias_hz" else "Hz", fontsize=7)
        ax.relim()
        ax.autoscale_view()
        if modes is not None:
            ax.set_xlim(-0.5, len(MODE_NAMES) - 0.5)

    def plot(self, r: TeamScore) -> str | None:
        """A data URI of the team's plot, or None when there is nothing to draw."""
        if not r.ok:
            return None
        if r.challenge == "c1":
            ref = next((b.c1 for b in self.bases if b.c1 is not None), None)
            if ref is None:
                return None
            self._show(ref, "ias_hz", r.series["t_s"], r.series["ias_hz"])
        else:
            ref = next((b.c2_track for b in self.bases if b.c2_track is not None), None)
            if r.series is not None and ref is not None:
                self._show(ref, "f_hz", r.series["t_s"], r.series["f_hz"], views=r.series["view"])
            else:
                self._show(None, "f_hz", modes=[r.submitted[f"{m}_hz"] for m in MODE_NAMES])
        return png_data_uri(self.fig, dpi=72)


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
        Draw per-team plots for at most this many teams of each challenge (None: all; 0: none).
    best : int
        Teams in the Fig. 8 figure.
    """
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
    rejected = [r for r in records if not r.ok]
    parts.append("<h2>Rejected</h2>")
    parts.append("<ul class=\"rejected\" id=\"rejected\">" + "".join(
        f"<li><b>{html.escape(r.name)}</b> ({html.escape(r.challenge or 'folder')}): {html.escape(r.reason or '')}</li>"
        for r in rejected) + "</ul>" if rejected else "<p id=\"rejected\">None.</p>")
    parts.append("<h2>Teams</h2><div class=\"teams\" id=\"teams\">")
    plotter = TeamPlotter(bases)
    try:
        for challenge in ("c1", "c2"):
            for k, r in enumerate(ranked(records, challenge)):
                uri = plotter.plot(r) if team_plots is None or k < team_plots else None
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

