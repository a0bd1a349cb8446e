"""Figures of the references: C1 like the top right of the paper's Fig. 1, C2 like the top of Fig. 10."""

from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _finish(ax, xlabel: str, ylabel: str, legend_size: float | None = None) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if legend_size:
        ax.legend(fontsize=legend_size)
    ax.grid(alpha=0.3)


def _save(plt, fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def c1_figure(path, t_s, ias_hz, widths_rev, widths_full_rev, n_marks, lag_s) -> None:
    """Reference IAS over time, and the estimated mark widths (relative to 1/N)."""
    plt = _plt()
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 5.5), gridspec_kw={"height_ratios": [3, 1.3]})
    a.plot(t_s, ias_hz, lw=1.0, color="C0")
    a.set_title(f"C1 reference IAS (zebra tape, {n_marks} marks, audio lag {lag_s * 1e3:.0f} ms)")
    _finish(a, "video time t (s)", "IAS (rev/s)")
    m = np.arange(len(widths_rev))
    b.bar(m - 0.2, (np.asarray(widths_full_rev) * n_marks - 1) * 100, width=0.4, label="estimated (all)")
    b.bar(m + 0.2, (np.asarray(widths_rev) * n_marks - 1) * 100, width=0.4, label="used")
    _finish(b, "mark (observed order)", "width - 1/N (%)", legend_size=7)
    _save(plt, fig, path)


def c2_figure(path, t_s, f_hz, f_fr_hz, modes_hz) -> None:
    """Real and aliased shaker frequency over time, with the declared modes."""
    from harness.references.shaker import aliased_hz

    plt = _plt()
    fig, a = plt.subplots(figsize=(8, 4))
    a.plot(t_s, f_hz, color="C0", label="f (real)")
    a.plot(t_s, aliased_hz(f_hz, f_fr_hz), color="C3", label=f"f_alias (at {f_fr_hz:g} fps)")
    for name, f in (modes_hz or {}).items():
        a.axhline(f, color="0.5", ls=":", lw=0.8)
        a.text(t_s[0], f, f" {name} {f:g} Hz", va="bottom", fontsize=7, color="0.3")
    a.set_title("C2 reference: shaker frequency")
    _finish(a, "video time t (s)", "frequency (Hz)", legend_size=8)
    _save(plt, fig, path)
