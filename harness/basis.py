"""What submissions are scored against: the references from the soundtrack, and a synthetic contest's truth.

Both are loaded into a :class:`Basis`, which holds what it knows of each
challenge; each challenge of :mod:`harness.challenges` reads its own files
(``load_reference``, ``load_truth``; the files are listed in ``docs/scoring.md``)
with the readers here. These files are the organisers' own: a malformed one is
a :class:`~harness.errors.HarnessError` (exit code 2), not a team's rejection.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness import challenges
from harness.contest import Contest
from harness.errors import HarnessError


@dataclass
class Basis:
    """One thing to score against: what it knows of each challenge.

    Attributes
    ----------
    name : {"reference", "truth"}
    data : dict
        Challenge name -> what this basis knows of it (the challenge's own type,
        e.g. :class:`harness.challenges.c1.C1Known`); a challenge it knows
        nothing of is absent.
    source : str
        Where it was read from, for messages.
    """

    name: str
    data: dict[str, Any] = field(default_factory=dict)
    source: str = ""

    def get(self, challenge: str) -> Any | None:
        """What this basis knows of ``challenge``, or None."""
        return self.data.get(challenge)

    def has(self, challenge: str) -> bool:
        """Whether this basis can score ``challenge``."""
        return bool(self.data.get(challenge))


def read_series(path: Path, value_col: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t_s, values)`` of an organisers' CSV with columns ``t`` and ``value_col``: finite rows, increasing times.

    Raises
    ------
    HarnessError
        If the file cannot be read, lacks a column, has fewer than two rows, or is zero everywhere.
    """
    import pandas as pd  # here: the command line imports this module and should start fast

    try:
        df = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise HarnessError(f"cannot read ({exc})", path=path) from None
    for col in ("t", value_col):
        if col not in df.columns:
            raise HarnessError(f"no column {col!r} (columns: {', '.join(map(str, df.columns))})", path=path)
    t = pd.to_numeric(df["t"], errors="coerce").to_numpy(float)
    v = pd.to_numeric(df[value_col], errors="coerce").to_numpy(float)
    keep = np.isfinite(t) & np.isfinite(v)
    t, v = t[keep], v[keep]
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise HarnessError("needs at least two rows with strictly increasing times", path=path)
    if not np.any(v):
        raise HarnessError(f"{value_col} is zero everywhere: E would be undefined", path=path)
    return t, v


def read_json(path: Path) -> dict:
    """An organisers' JSON file holding an object; HarnessError naming the file otherwise."""
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise HarnessError(f"cannot read JSON ({exc})", path=path) from None
    if not isinstance(obj, dict):
        raise HarnessError("expected a JSON object", path=path)
    return obj


def reference_files() -> tuple[str, ...]:
    """Every file a references folder may hold, over the challenges."""
    return tuple(f for c in challenges.registry().values() for f in c.reference_files)


def has_references(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds at least one reference file."""
    return any((Path(folder) / f).is_file() for f in reference_files())


def load_references(folder: str | os.PathLike, contest: Contest | None = None) -> Basis:
    """The references of ``folder`` (what ``harness references`` writes), completed by what ``contest`` declares.

    Raises
    ------
    HarnessError
        If the folder holds no reference file, or a malformed one.
    """
    folder = Path(folder)
    if not has_references(folder):
        raise HarnessError(f"no reference files ({', '.join(reference_files())})", path=folder,
                           hint="run `harness references CONTEST_DIR`, or pass --references DIR")
    return _loaded("reference", folder, lambda c: c.load_reference(folder, contest))


def load_truth(folder: str | os.PathLike) -> Basis:
    """The exact truth of a synthetic contest (``truth/``, ``docs/contest-format.md``)."""
    folder = Path(folder)
    basis = _loaded("truth", folder, lambda c: c.load_truth(folder))
    if not basis.data:
        files = [f for c in challenges.registry().values() for f in c.truth_files]
        raise HarnessError(f"no truth files ({', '.join(files)})", path=folder)
    return basis


def _loaded(name: str, folder: Path, load) -> Basis:
    basis = Basis(name, source=str(folder))
    for challenge in challenges.registry().values():
        known = load(challenge)
        if known is not None:
            basis.data[challenge.name] = known
    return basis
