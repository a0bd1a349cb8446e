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
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness import challenges as registry
from harness.errors import HarnessError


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


def _require(table: dict, key: str, where: str, path: Path):
    if key not in table:
        raise HarnessError(f"missing key {key!r} in [{where}]", path=path, hint="see docs/contest-format.md")
    return table[key]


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
        raw = tomllib.loads(toml_path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise HarnessError(f"not valid TOML ({exc})", path=toml_path, hint="see docs/contest-format.md") from None
    meta = raw.get("contest", {})
    challenges = {}
    for name in registry.names():
        if name not in raw:
            continue
        t = dict(raw[name])
        where = name
        video = root / _require(t, "video", where, toml_path)
        mute = root / t.get("mute_video", _require(t, "video", where, toml_path))
        modes = t.pop("modes_hz", None)
        challenges[name] = ChallengeSpec(
            name=name,
            video=video,
            mute_video=mute,
            f_fr_hz=float(_require(t, "f_fr_hz", where, toml_path)),
            audio_lag_s=float(t.get("audio_lag_s", 0.0)),
            zebra_marks=int(t["zebra_marks"]) if "zebra_marks" in t else None,
            modes_hz={k: float(v) for k, v in modes.items()} if modes else None,
            extra={k: v for k, v in t.items()
                   if k not in ("video", "mute_video", "f_fr_hz", "audio_lag_s", "zebra_marks")},
        )
    if not challenges:
        tables = " or ".join(f"[{name}]" for name in registry.names())
        raise HarnessError(f"no {tables} table", path=toml_path, hint="see docs/contest-format.md")
    truth = raw.get("truth", {}).get("dir")
    return Contest(
        root=root,
        name=str(meta.get("name", root.name)),
        synthetic=bool(meta.get("synthetic", False)),
        challenges=challenges,
        truth_dir=(root / truth) if truth else None,
        limits=dict(raw.get("limits", {})),
        raw=raw,
    )

