"""The contest folder: reading ``contest.toml`` (format in ``docs/contest-format.md``).

A contest folder holds what the organisers know::

    contest.toml          what the organisers know (this module reads it)
    videos/C1.mp4         C1 video with its soundtrack (organisers only)
    videos/C1_mute.mp4    what contestants get
    videos/C2.mp4, videos/C2_mute.mp4
    truth/                exact ground truth (synthetic contests only)

Nothing in ``contest.toml`` is something the solvers are meant to find.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness import challenges as registry
from harness.config import REQUIRED, Key, check, parse_toml
from harness.errors import HarnessError
from harness.sandbox import LIMIT_KEYS

#: What every error about ``contest.toml`` ends with.
FORMAT_HINT = "see docs/contest-format.md"

#: The ``[contest]`` table.
CONTEST_KEYS = (
    Key("name", "string", "the contest's name (runs go to `runs/<name>/`; the report's title)",
        default_doc="the folder's name"),
    Key("synthetic", "boolean", "a `truth/` folder holds the exact answers (`harness synth`)", default=False),
    Key("seed", "integer", "seed of every random draw of the synthesis", lo=0),
    Key("preset", "string", "the synthesis preset (`docs/variants.md`)"),
    Key("harness_version", "string", "the version of the harness that wrote the folder"),
)

#: The keys of every challenge's table (``[c1]``, ``[c2]``...), before the challenge's own (``Challenge.config_keys``).
CHALLENGE_KEYS = (
    Key("video", "string", "the video with its soundtrack (organisers only), relative to the folder",
        default=REQUIRED),
    Key("mute_video", "string", "the video contestants get, relative to the folder", default_doc="`video`"),
    Key("f_fr_hz", "number", "declared frame rate", unit="Hz", default=REQUIRED, lo=0, lo_open=True, hi=10000),
    Key("audio_lag_s", "number", "audio lag: the reference at video time t is read at audio time t + lag "
        "(`docs/conventions.md`)", unit="s", default=0.0, lo=-10, hi=10),
)

#: The ``[truth]`` table.
TRUTH_KEYS = (Key("dir", "string", "the truth folder (synthetic contests), relative to the folder"),)


def contest_keys() -> tuple[Key, ...]:
    """The schema of ``contest.toml``: ``[contest]``, a table per challenge, ``[truth]``, ``[limits]``."""
    tables = [Key("contest", "table", "what the contest is", keys=CONTEST_KEYS)]
    tables += [Key(c.name, "table", f"challenge {c.label}: its videos and what the organisers know of it",
                   keys=CHALLENGE_KEYS + tuple(c.config_keys)) for c in registry.registry().values()]
    tables += [Key("truth", "table", "where the exact ground truth is", keys=TRUTH_KEYS),
               Key("limits", "table", "sandbox limits of each solver run (`docs/sandbox.md`)", keys=LIMIT_KEYS)]
    return tuple(tables)


@dataclass(frozen=True)
class ChallengeSpec:
    """One challenge of a contest, as ``contest.toml`` declares it.

    Attributes
    ----------
    name : str
        The challenge's name (:mod:`harness.challenges`), its table in ``contest.toml``.
    video : Path
        The video with its soundtrack (organisers only), absolute.
    mute_video : Path
        The video contestants get, absolute.
    f_fr_hz : float
        Declared frame rate.
    audio_lag_s : float
        Audio lag (``docs/conventions.md``: the reference at video time t is read at audio time t + lag).
    zebra_marks : int or None
        C1: number of marks on the zebra tape.
    modes_hz : dict or None
        C2: declared resonance frequencies ``{"direct": f, "shadow": f}``, when the organisers know them.
    extra : dict
        Any other key of the challenge's table, kept as read.
    """

    name: str
    video: Path
    mute_video: Path
    f_fr_hz: float
    audio_lag_s: float
    zebra_marks: int | None = None
    modes_hz: dict[str, float] | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Contest:
    """A contest folder, loaded from its ``contest.toml``."""

    root: Path
    name: str
    synthetic: bool
    challenges: dict[str, ChallengeSpec]
    truth_dir: Path | None
    limits: dict[str, Any]
    raw: dict[str, Any]

    def challenge(self, name: str) -> ChallengeSpec:
        """The spec of challenge ``name``; HarnessError if the contest has no such challenge."""
        try:
            return self.challenges[name]
        except KeyError:
            raise HarnessError(f"the contest has no challenge {name!r} (it has {', '.join(self.challenges) or 'none'})",
                               path=self.root / "contest.toml", hint="add a [" + name + "] table") from None


def load_contest(root: str | os.PathLike) -> Contest:
    """Load the contest folder ``root`` (or the path of its ``contest.toml``).

    Raises
    ------
    HarnessError
        If the folder or its ``contest.toml`` is missing or malformed.
    """
    root = Path(root)
    toml_path = root if root.name == "contest.toml" else root / "contest.toml"
    root = toml_path.parent.resolve()
    if not toml_path.is_file():
        raise HarnessError("no contest.toml here", path=toml_path.parent,
                           hint="point at a contest folder, e.g. one made by `harness synth OUT --preset tiny`")
    try:
        text = toml_path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise HarnessError(f"not UTF-8 text (byte offset {exc.start})", path=toml_path,
                           hint="save it as UTF-8") from None
    raw = parse_toml(text, str(toml_path), hint=FORMAT_HINT)
    table = check(raw, contest_keys(), str(toml_path), hint=FORMAT_HINT)
    meta = table.get("contest", {"synthetic": False})
    common = {k.name for k in CHALLENGE_KEYS}
    challenges = {}
    for name in registry.names():
        if name not in table:
            continue
        t = table[name]
        challenges[name] = ChallengeSpec(
            name=name,
            video=root / t["video"],
            mute_video=root / t.get("mute_video", t["video"]),
            f_fr_hz=t["f_fr_hz"],
            audio_lag_s=t["audio_lag_s"],
            zebra_marks=t.get("zebra_marks"),
            modes_hz=t.get("modes_hz"),
            extra={k: v for k, v in t.items() if k not in common | {"zebra_marks", "modes_hz"}},
        )
    if not challenges:
        tables = " or ".join(f"[{name}]" for name in registry.names())
        raise HarnessError(f"no {tables} table", path=toml_path, hint=FORMAT_HINT)
    truth = table.get("truth", {}).get("dir")
    return Contest(
        root=root,
        name=meta.get("name", root.name),
        synthetic=meta["synthetic"],
        challenges=challenges,
        truth_dir=(root / truth) if truth else None,
        limits=dict(raw.get("limits", {})),
        raw=raw,
    )

