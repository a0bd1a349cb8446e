"""A sweep's spec: the base conditions, the challenges, the axes, the seeds and the entrants (``docs/sweep.md``).

A spec is a TOML file (or an embedded preset, :data:`PRESETS`)::

    name = "noise"
    preset = "tiny"                 # the base: a synthesis preset...
    # contest = "contest/"          # ...or a contest folder's synthesis parameters (its truth)
    challenges = ["c1"]             # optional: every challenge an entrant solves
    seeds = 2                       # seeds 0 and 1 (or a list: [3, 7])
    duration_s = 4.0                # optional: each video's duration; scale likewise
    entrants = ["c1_best", "teams/alice"]   # baselines by name, team folders (relative to the spec)

    [base]                          # optional: knobs set on the base conditions of every cell
    "c1.background" = "checker"

    [axes]
    noise_std_dn = {from = 2, to = 64, steps = 6, log = true}
    "c1.video_crf" = [18, 30, 40]   # CHALLENGE.KNOB: that challenge only

An axis is any synthesis knob (a field of the challenge's parameters, :func:`harness.synth.contest.knob_names`);
without a ``CHALLENGE.`` prefix it applies to every challenge of the spec that has it. The cells of a
challenge are every combination of the values of its axes (``grid = "product"``, the default), or each
axis alone with the other knobs at the base (``grid = "each"``), times the seeds.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness import challenges as registry
from harness.errors import HarnessError
from harness.synth import contest as synth

#: How the axes combine: every combination, or one axis at a time.
GRIDS = ("product", "each")
#: Largest number of values on one axis and of cells in one sweep (a typo such as ``steps = 1000`` is refused).
MAX_STEPS, MAX_CELLS = 200, 20000

#: The embedded specs (``harness sweep --preset NAME``): TOML text, read like a file.
PRESETS: dict[str, str] = {
    "robustness": """\
# Every baseline across the conditions that break it, one axis at a time, at tiny scale (docs/sweep.md;
# figures and breaking points in docs/benchmarks.md, "Robustness sweep"). Axes from mild to harsh. The C1
# background is a checkerboard (it does not turn: a camera roll is measurable against it).
name = "robustness"
preset = "tiny"
challenges = ["c1", "c2"]
grid = "each"
seeds = 1
entrants = ["c1_best", "c1_single_frame", "c1_frame_to_frame", "c1_recursive", "c2_unfold"]

[base]
"c1.background" = "checker"

[axes]
"c1.video_crf" = [26, 34, 42, 51]
"c1.noise_std_dn" = [32, 64, 96, 128]
"c1.exposure_s" = [0.01, 0.02, 0.027, 0.033]
"c1.flicker_depth" = [0.05, 0.1, 0.2, 0.3, 0.4]
"c1.shake_rms_px" = [1.2, 2.4, 3.6, 4.8, 6.0]
"c1.roll_rms_deg" = [1.0, 2.0]
"c2.noise_std_dn" = [2, 6, 12]
"c2.video_crf" = [30, 36, 40]
""",
}


@dataclass(frozen=True)
class Axis:
    """One swept knob.

    Attributes
    ----------
    knob : str
        A field of the challenge's synthesis parameters.
    challenge : str or None
        Only this challenge (``CHALLENGE.KNOB``); None: every challenge of the spec that has the knob.
    values : tuple
        The grid values, in the order given.
    log : bool
        Whether the values were spaced geometrically (the report draws the axis on a log scale when the
        values span a decade or more, whatever this says).
    """

    knob: str
    challenge: str | None
    values: tuple
    log: bool = False

    @property
    def label(self) -> str:
        """The name as the spec writes it, and the column of ``sweep.csv``."""
        return f"{self.challenge}.{self.knob}" if self.challenge else self.knob

    def applies_to(self, challenge: str) -> bool:
        return self.challenge in (None, challenge) and self.knob in synth.knob_names(challenge)


@dataclass(frozen=True)
class Spec:
    """A parsed sweep spec (see the module's docstring)."""

    name: str
    preset: str
    challenges: tuple[str, ...]
    axes: tuple[Axis, ...]
    seeds: tuple[int, ...]
    entrants: tuple[str, ...]
    scale: float | None = None
    duration_s: float | None = None
    contest: str | None = None
    grid: str = "product"
    source: str = ""
    base: tuple[tuple[str | None, str, Any], ...] = ()

    def base_knobs(self, challenge: str) -> dict[str, Any]:
        """The knobs the spec's ``[base]`` sets on ``challenge``'s base conditions."""
        return {knob: v for c, knob, v in self.base if c in (None, challenge) and knob in synth.knob_names(challenge)}

    def axes_of(self, challenge: str) -> tuple[Axis, ...]:
        """The axes that apply to ``challenge``."""
        return tuple(a for a in self.axes if a.applies_to(challenge))

    def to_json(self) -> dict[str, Any]:
        """The spec as ``sweep.json`` records it."""
        d = dataclasses.asdict(self)
        d["axes"] = [{"label": a.label, "knob": a.knob, "challenge": a.challenge, "values": list(a.values),
                      "log": a.log} for a in self.axes]
        d["base"] = {f"{c}.{k}" if c else k: v for c, k, v in self.base}
        return d


def axis_values(label: str, raw: Any, where: str) -> tuple[tuple, bool]:
    """An axis' values from a list or a ``{from, to, steps, log}`` table, and whether they are log-spaced."""
    if isinstance(raw, list):
        if not raw:
            raise HarnessError(f"axis {label}: an empty list of values", path=where, hint="give at least one value")
        return tuple(raw), False
    if isinstance(raw, dict):
        missing = {"from", "to", "steps"} - set(raw)
        extra = set(raw) - {"from", "to", "steps", "log"}
        if missing or extra:
            raise HarnessError(f"axis {label}: {'missing ' + ', '.join(sorted(missing)) if missing else ''}"
                               f"{'unknown ' + ', '.join(sorted(extra)) if extra else ''}", path=where,
                               hint="write {from = A, to = B, steps = N, log = true|false}")
        lo, hi, n, log = float(raw["from"]), float(raw["to"]), raw["steps"], bool(raw.get("log", False))
        if not isinstance(n, int) or not 1 <= n <= MAX_STEPS:
            raise HarnessError(f"axis {label}: steps = {n!r} is not a whole number in [1, {MAX_STEPS}]", path=where,
                               hint="give the number of grid values")
        if log and not (lo > 0 and hi > 0):
            raise HarnessError(f"axis {label}: a log axis needs from and to > 0", path=where,
                               hint="use log = false, or positive bounds")
        if n == 1:
            return (lo,), log
        if log:  # to 12 significant digits: 32, not 31.999999999999996
            return tuple(float(f"{lo * (hi / lo) ** (k / (n - 1)):.12g}") for k in range(n)), True
        return tuple(float(f"{lo + (hi - lo) * k / (n - 1):.12g}") for k in range(n)), False
    raise HarnessError(f"axis {label}: {raw!r} is neither a list nor a {{from, to, steps}} table", path=where,
                       hint='write [1, 2, 4] or {from = 1, to = 4, steps = 3, log = true}')


def _typed(values: tuple, default: Any, label: str, where: str) -> tuple:
    """The values in the knob's type: whole numbers for an integer knob (rounded, duplicates dropped)."""
    if isinstance(default, bool) or not isinstance(default, (int, float)):
        return values
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise HarnessError(f"axis {label}: {v!r} is not a finite number", path=where,
                               hint="the knob is a number")
        v = int(round(v)) if isinstance(default, int) else float(v)
        if v not in out:
            out.append(v)
    return tuple(out)


def parse(doc: dict[str, Any], where: str, base_dir: Path) -> Spec:
    """A :class:`Spec` from a parsed TOML document (``where`` names it in errors, ``base_dir`` anchors folders)."""
    known = {"name", "preset", "contest", "challenges", "seeds", "scale", "duration_s", "entrants", "axes", "grid",
             "base"}
    extra = sorted(set(doc) - known)
    if extra:
        raise HarnessError(f"unknown key {', '.join(extra)}", path=where, hint=f"keys: {', '.join(sorted(known))}")
    entrants = tuple(doc.get("entrants") or ())
    if not entrants:
        raise HarnessError("no entrants", path=where, hint='list baselines by name and team folders: '
                                                         'entrants = ["c1_best", "teams/alice"]')
    resolved = [_entrant(e, base_dir, where) for e in entrants]
    entrants = tuple(name for name, _ in resolved)
    solved = dict(resolved)  # each entrant (a baseline's name, a team folder's path): the challenges it solves
    challenges = _challenges(doc.get("challenges"), solved, where)
    preset = doc.get("preset", "tiny")
    if preset not in synth.PRESETS:
        raise HarnessError(f"unknown preset {preset!r}", path=where, hint=f"choose one of {', '.join(synth.PRESETS)}")
    contest = doc.get("contest")
    if contest is not None:
        contest = str((base_dir / contest).resolve())
        if not Path(contest, "contest.toml").is_file():
            raise HarnessError("is not a contest folder (no contest.toml)", path=contest,
                               hint="give a synthetic contest folder made by harness synth")
    seeds = doc.get("seeds", 1)
    seeds = tuple(range(seeds)) if isinstance(seeds, int) else tuple(seeds)
    if not seeds or any(not isinstance(s, int) or s < 0 for s in seeds):
        raise HarnessError(f"seeds = {doc.get('seeds')!r}: give a count >= 1 or a list of seeds >= 0", path=where)
    scale, duration = doc.get("scale"), doc.get("duration_s")
    synth.check_options(scale=scale, duration_s=duration)
    base = []
    for label, value in (doc.get("base") or {}).items():
        challenge, knob, _ = _knob(label, challenges, where, "base")
        base.append((challenge, knob, value))
    axes = []
    for label, raw in (doc.get("axes") or {}).items():
        challenge, knob, having = _knob(label, challenges, where, "axis")
        values, log = axis_values(label, raw, where)
        default = getattr(synth.challenge_module(having[0]).params_for("tiny"), knob)
        axes.append(Axis(knob, challenge, _typed(values, default, label, where), log))
    grid = doc.get("grid", "product")
    if grid not in GRIDS:
        raise HarnessError(f"grid = {grid!r}", path=where, hint=f"choose one of {', '.join(GRIDS)}")
    spec = Spec(name=str(doc.get("name") or Path(where).stem), preset=preset, challenges=challenges,
                axes=tuple(axes), seeds=seeds, entrants=entrants, scale=scale, duration_s=duration, contest=contest,
                grid=grid, source=where, base=tuple(base))
    for c in challenges:
        if spec.base_knobs(c):
            base_params(spec, c)  # a [base] value the synthesis refuses: said now, not in every cell
    n_cells = sum(len(points(spec, c)) for c in challenges) * len(seeds)
    if n_cells > MAX_CELLS:
        raise HarnessError(f"{n_cells} cells is over {MAX_CELLS}", path=where, hint="fewer axes, values or seeds")
    return spec


def _challenges(given, solved: dict[str, tuple[str, ...]], where: str) -> tuple[str, ...]:
    """The spec's challenges: those ``given``, else every challenge that can be synthesised and that an entrant
    solves (``solved``: each entrant's challenges). A challenge no entrant solves would be cells synthesised and
    timed for no row: refused when named, left out when not; an entrant that solves none of them, refused."""
    known = synth.synthesizable()
    wanted = tuple(given) if given else tuple(c for c in known if any(c in cs for cs in solved.values()))
    for c in wanted:
        if c not in known:
            raise HarnessError(f"challenge {c!r} cannot be synthesised", path=where,
                               hint=f"choose among {', '.join(known)}")
        if not any(c in cs for cs in solved.values()):
            raise HarnessError(f"no entrant solves challenge {c!r}", path=where,
                               hint=f"add an entrant that solves it, or leave {c!r} out of challenges")
    if not wanted:
        raise HarnessError(f"no entrant solves a challenge that can be synthesised ({', '.join(known)})",
                           path=where, hint="list entrants that solve one, e.g. c1_best")
    for name, cs in solved.items():
        if not set(cs) & set(wanted):
            raise HarnessError(f"entrant {Path(name).name!r} solves none of the spec's challenges "
                               f"({', '.join(wanted)}): it would have no row", path=where,
                               hint=f"add {' or '.join(repr(c) for c in cs)} to challenges, or drop the entrant")
    return wanted


def _knob(label: str, challenges: tuple[str, ...], where: str, what: str) -> tuple[str | None, str, list[str]]:
    """An axis' or a base entry's ``[CHALLENGE.]KNOB``: the challenge (None: every one having the knob), the
    knob, and the spec's challenges that have it."""
    head, _, knob = label.rpartition(".")
    challenge = head or None
    if challenge is not None and challenge not in challenges:
        raise HarnessError(f"{what} {label}: challenge {challenge!r} is not in challenges", path=where,
                           hint=f"use one of {', '.join(challenges)}, or no prefix")
    having = [c for c in challenges if challenge in (None, c) and knob in synth.knob_names(c)]
    if not having:
        raise HarnessError(f"{what} {label}: no challenge of the spec has a knob {knob!r}", path=where,
                           hint="name a field of harness/synth/c1.py C1Params or c2.py C2Params")
    return challenge, knob, having


def points(spec: Spec, challenge: str) -> list[dict[Axis, Any]]:
    """The grid points of ``challenge``: axis -> value, every combination (``product``) or one axis at a time
    (``each``; the other knobs at the base); without axes, the base alone."""
    axes = spec.axes_of(challenge)
    if spec.grid == "each" and axes:
        return [{a: v} for a in axes for v in a.values]
    return [dict(zip(axes, combo)) for combo in itertools.product(*(a.values for a in axes))]


def _entrant(name: str, base_dir: Path, where: str) -> tuple[str, tuple[str, ...]]:
    """A baseline's name as it is, a team folder as an absolute path; and the challenges it solves."""
    from harness import runner

    if name in runner.baseline_names():
        return name, runner.baseline_entry(name).challenges
    folder = (base_dir / name).resolve()
    entry = runner.submission_entry(folder) if folder.is_dir() else None
    if entry is not None:
        return str(folder), entry.challenges
    raise HarnessError(f"entrant {name!r} is neither a baseline nor a team folder with code", path=where,
                       hint=f"baselines: {', '.join(runner.baseline_names())}")


def load(path: str | os.PathLike) -> Spec:
    """Read a spec file.

    Raises
    ------
    HarnessError
        Unreadable TOML, an unknown key, knob, challenge, preset or entrant, a bad axis.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise HarnessError(f"cannot read ({exc.strerror})", path=path, hint="give a sweep spec (TOML)") from None
    except tomllib.TOMLDecodeError as exc:
        raise HarnessError(f"not valid TOML ({exc})", path=path, hint="fix the syntax (docs/sweep.md)") from None
    return parse(doc, str(path), path.resolve().parent)


def preset(name: str) -> Spec:
    """An embedded spec (:data:`PRESETS`)."""
    if name not in PRESETS:
        raise HarnessError(f"unknown sweep preset {name!r}", hint=f"choose one of {', '.join(PRESETS)}")
    return parse(tomllib.loads(PRESETS[name]), f"preset {name}", Path.cwd())


def base_params(spec: Spec, challenge: str):
    """The base parameters of ``challenge``: its preset's (at the spec's scale and duration), or those of the
    spec's contest folder (its truth's parameter file), with the spec's ``[base]`` knobs set.

    Raises
    ------
    HarnessError
        A ``[base]`` value the parameters refuse.
    """
    params = _unset_base_params(spec, challenge)
    knobs = spec.base_knobs(challenge)
    try:
        return synth.with_knobs(params, knobs) if knobs else params
    except (ValueError, TypeError) as exc:
        raise HarnessError(f"[base] {challenge}: {exc}", path=spec.source,
                           hint="give values the synthesis accepts (docs/synthetic-c1.md, -c2.md)") from None


def _unset_base_params(spec: Spec, challenge: str):
    if spec.contest is None:
        return synth.challenge_module(challenge).params_for(spec.preset, scale=spec.scale, duration_s=spec.duration_s)
    import json

    from harness.contest import load_contest

    truth = load_contest(spec.contest).truth_dir
    for name in registry.get(challenge).truth_files:
        if name.endswith(".json") and (truth / name).is_file():
            doc = json.loads((truth / name).read_text())
            params = synth.params_from_dict(challenge, doc.get("params", doc))
            changes = {k: v for k, v in (("duration_s", spec.duration_s),) if v is not None}
            return dataclasses.replace(params, **changes)
    raise HarnessError(f"no {challenge} parameters in the truth folder", path=truth,
                       hint="give a synthetic contest made by harness synth, or a preset")
