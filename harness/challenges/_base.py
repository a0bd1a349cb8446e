"""What a challenge is to the harness: the base of the modules of :mod:`harness.challenges`.

A challenge declares what a solver writes for it and how that is checked,
read, scored and shown; the runner, the scorer, the leaderboards, Table 2 and
the report loop over the registry and ask each challenge (``docs/architecture.md``,
"Adding a challenge"). Nothing outside :mod:`harness.challenges` branches on a
challenge's name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from harness.config import Key
from harness.errors import HarnessError

if TYPE_CHECKING:  # for the annotations only: these modules import the registry
    from harness.basis import Basis
    from harness.contest import Contest
    from harness.evaluate import ScoreOptions, TeamScore


@dataclass(frozen=True)
class Column:
    """One column of a leaderboard: the metric (or claim) it shows, its title, and how a value is written."""

    key: str
    title: str
    fmt: Callable[[Any], str]


@dataclass(frozen=True)
class Figure:
    """A figure of the report: its element id, its heading, the text shown without it, and a PNG data URI or None."""

    ident: str
    heading: str
    alt: str
    uri: str | None


# Formatters of the leaderboards' cells: an empty cell for a value not known.

def pct(x: float | None) -> str:
    """A fraction as a percentage, 3 significant digits."""
    return "" if x is None else f"{100 * x:.3g}"


def signed_pct(x: float | None) -> str:
    """A signed fraction as a percentage, 3 significant digits."""
    return "" if x is None else f"{100 * x:+.3g}"


def num(fmt: str) -> Callable[[float | None], str]:
    """A number in the format ``fmt``."""
    return lambda x: "" if x is None else format(x, fmt)


def ms(x: float | None) -> str:
    """A time in s as signed ms, one decimal."""
    return "" if x is None else f"{1000 * x:+.1f}"


def right(x: bool | None) -> str:
    """A claim checked against the truth: ``right`` or ``wrong``."""
    return "" if x is None else ("right" if x else "wrong")


class Challenge:
    """One challenge: subclass it in ``harness/challenges/<name>.py`` and set ``CHALLENGE = MyChallenge()``.

    Attributes (class attributes of a subclass)
    ----------
    name : str
        Identifier: the ``contest.toml`` table, the runs' folder, ``--challenge NAME``,
        a solver module's ``solve_<name>`` and a team folder's ``<name>/`` subfolder.
    label : str
        How people write it (``"C1"``).
    title : str
        The leaderboard's heading.
    result_file : str
        The file a solver must write (``docs/adding-a-solver.md``).
    optional_files : tuple of str
        The files it may write besides; the runner keeps them.
    entry_files : tuple of str
        The files whose presence in a team folder means the team entered this
        challenge (``result_file`` and any that cannot stand without it).
    sort_metric : str
        The metric the leaderboard ranks by, smaller first.
    case_metrics : tuple of str
        The columns ``harness rank`` ranks by across cases, first found first: ``<metric>_vs_<basis>``
        (a ``scores.json`` record's metric against a basis, or a sweep's column).
    metrics : tuple of str
        Every metric a record holds against a basis, in the CSV's order.
    interval_metrics : tuple of str
        The metrics that carry a 95 % interval, ``<metric>_lo`` and ``<metric>_hi`` beside them
        against each basis (:mod:`harness.uncertainty`; a record's ``intervals`` says how each was made).
    columns : tuple of Column
        The leaderboard's metric columns.
    estimate_columns : tuple of Column
        Columns shown only when some record has a value (side estimates a truth can score).
    submitted_columns : tuple of Column
        What the team claimed, shown before the metrics (keys of ``TeamScore.submitted``).
    submitted_keys : tuple of str
        The claims written to ``leaderboard.csv`` (``submitted.<key>``).
    summary_metric : tuple of (str, str)
        The metric of the report's overview and of a team's card, and its label.
    table2_metric : str or None
        The metric Table 2 bins the contributions by (paper Sec. 3.5: C1's E); None for the others.
    breaking : tuple of (str, float)
        Metrics (against the truth) and the magnitude past which a method is said to break on a
        condition (``harness sweep``'s breaking points, ``docs/sweep.md``): the first of them whose
        ``abs`` value reaches its limit breaks it.
    reference_files, truth_files : tuple of str
        The files of a references folder and of a truth folder this challenge reads.
    reference_column : str or None
        The value column of its reference and of a solver's time series (``t,<column>``) when its
        reference is computed from the soundtrack (``harness references``); None otherwise.
    video_stem : str
        The stem of the contest's video files (``videos/<stem>.mp4``, ``<stem>_mute.mp4``).
    synthesis_module : str or None
        The module that synthesises this challenge's video and truth (``params_for``,
        ``generate``: :mod:`harness.synth.contest`), or None if it cannot be synthesised.
    config_keys : tuple of harness.config.Key
        The keys of its ``contest.toml`` table besides those of every challenge
        (:data:`harness.contest.CHALLENGE_KEYS`); any other key is refused. ``harness contest new``
        writes those the organisers declare (C1: ``zebra_marks``).
    """

    name: str = ""
    label: str = ""
    title: str = ""
    result_file: str = ""
    optional_files: tuple[str, ...] = ()
    entry_files: tuple[str, ...] = ()
    sort_metric: str = ""
    case_metrics: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()
    interval_metrics: tuple[str, ...] = ()
    columns: tuple[Column, ...] = ()
    estimate_columns: tuple[Column, ...] = ()
    submitted_columns: tuple[Column, ...] = ()
    submitted_keys: tuple[str, ...] = ()
    summary_metric: tuple[str, str] = ("", "")
    table2_metric: str | None = None
    breaking: tuple[tuple[str, float], ...] = ()
    reference_files: tuple[str, ...] = ()
    truth_files: tuple[str, ...] = ()
    reference_column: str | None = None
    video_stem: str = ""
    synthesis_module: str | None = None
    config_keys: tuple[Key, ...] = ()

    # ------------------------------------------------------------------------------- synthesis

    @property
    def synthesizable(self) -> bool:
        """Whether the synthetic contest can make this challenge's video and truth."""
        return self.synthesis_module is not None

    def synthesis(self):
        """The module that synthesises this challenge (``params_for``, ``generate``: :mod:`harness.synth.contest`)."""
        import importlib

        if self.synthesis_module is None:
            raise HarnessError(f"challenge {self.name} cannot be synthesised", hint="leave it out of --challenge")
        return importlib.import_module(self.synthesis_module)

    # ------------------------------------------------------------------------------- a team's results

    def load_result(self, folder: Path, present: set[str]) -> Any:
        """The team's result for this challenge, read from ``folder`` (whose entries are ``present``).

        Raises
        ------
        harness.submissions.Rejected
            With the reason (the file, what is wrong, what to do).
        """
        raise NotImplementedError

    def check_result(self, folder: Path) -> None:
        """Raise :class:`~harness.submissions.Rejected` if what a solver wrote into ``folder`` breaks the format.

        The scorer's rules but for how much of the video is covered (judged when
        scoring); the runner calls it to decide ``invalid_output``.
        """
        self.load_result(folder, {p.name for p in folder.iterdir()})

    # ------------------------------------------------------------------------------- what is scored against

    def load_reference(self, folder: Path, contest: Contest | None) -> Any | None:
        """What a references folder (``harness references``) holds for this challenge, or None."""
        return None

    def load_truth(self, folder: Path) -> Any | None:
        """What a synthetic contest's truth folder holds for this challenge, or None."""
        return None

    def compute_reference(self, source: Path, options, *, lag_ms, fps: float | None, spec=None,
                          contest_toml: Path | None = None, **common):
        """The reference from the soundtrack of ``source``, to write (:mod:`harness.references.compute` calls it).

        ``options``: a :class:`harness.references.compute.ReferenceOptions`. ``spec`` and
        ``contest_toml``: the contest's declaration of the challenge, in the contest form.
        Returns a :class:`harness.references.outputs.Computed`.
        """
        raise HarnessError(f"challenge {self.name} has no reference from a soundtrack")

    def reference_summary(self, meta: dict) -> str:
        """One line saying what the reference holds (its ``meta.json`` record), without the lag."""
        return f"{self.label}: {meta['frames']['written']} frames"

    # ------------------------------------------------------------------------------- scoring

    def score(self, rec: TeamScore, result: Any, bases: list[Basis], options: ScoreOptions) -> TeamScore:
        """Fill ``rec`` (metrics against each usable basis, claims, notes, series) or reject it; returns it."""
        raise NotImplementedError

    def reference_share(self, bases: list[Basis]) -> dict | None:
        """How much of a team's ranking metric against the reference is the reference's own error, or None.

        Returns ``{"value": float, "method": str}`` in the unit of :attr:`sort_metric`:
        with a truth, the reference's own metric against it; else an estimate from the
        reference's own data. Teams within it of the best are tied with the best.
        """
        return None

    # ------------------------------------------------------------------------------- the report

    def figures(self, records: list[TeamScore], bases: list[Basis], best: int) -> list[Figure]:
        """The report's figures of this challenge (the ``best`` teams drawn where a figure shows several)."""
        return []

    def card_summary(self, r: TeamScore) -> str:
        """A scored team's line in the report's cards: its summary metric, in %."""
        metric, label = self.summary_metric
        value = r.metric(metric)
        return "" if value is None else f"{label} {100 * value:.3g} %"

    def team_plot(self, plotter, r: TeamScore) -> str | None:
        """A scored team's small plot on the report's :class:`harness.report.TeamPlotter`, or None."""
        return None
