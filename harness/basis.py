"""What submissions are scored against: the references from the soundtrack, and a synthetic contest's truth.

Both are loaded into a :class:`Basis`: the C1 IAS per frame, the C2 shaker
frequency per frame, the C2 modes, and f_sh when known. These files are the
organisers' own: a malformed one is a :class:`~harness.errors.HarnessError`
(exit code 2), not a team's rejection.

Files read (``docs/scoring.md``):

- references: ``C1_ias.csv`` (``t,ias_hz``), ``C2_shaker.csv`` (``t,f_hz``),
  ``C2_modes.json`` (``{"direct": f, "shadow": f}`` or ``{"modes_hz": {...}, ...}``,
  optional ``"shutter_hz"``; an empty ``modes_hz`` means no mode is known);
  a contest's declared ``[c2].modes_hz`` stands in for a missing ``C2_modes.json``;
- truth: ``C1_frames.csv`` (``t``, ``ias_hz``), ``C2_frames.csv`` (``t``,
  ``f_hz``), ``C2_params.json`` (``modes.<mode>.f_hz``, ``f_sh_hz``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.contest import Contest
from harness.errors import HarnessError
from harness.submissions import C1_SIDE_KEYS

REFERENCE_FILES = ("C1_ias.csv", "C2_shaker.csv", "C2_modes.json")


@dataclass
class Basis:
    """One thing to score against.

    Attributes
    ----------
    name : {"reference", "truth"}
    c1 : dict or None
        ``{"t_s", "ias_hz"}``: frame times and IAS (rev/s, unsigned), finite rows only.
    c2_track : dict or None
        ``{"t_s", "f_hz"}``: frame times and shaker frequency.
    c2_modes : dict or None
        ``{"direct": f_hz, "shadow": f_hz}``.
    shutter_hz : float or None
    c1_known : dict
        What the basis knows of C1 besides the IAS, for scoring the solvers' side
        estimates: any of :data:`C1_SIDE_KEYS` and ``centre`` (``{"t_s", "xy_px"}``,
        the rotation centre per frame). A truth's (``C1_params.json``,
        ``C1_centre.csv``); empty for a reference.
    source : str
        Where it was read from, for messages.
    """

    name: str
    c1: dict[str, np.ndarray] | None = None
    c2_track: dict[str, np.ndarray] | None = None
    c2_modes: dict[str, float] | None = None
    shutter_hz: float | None = None
    c1_known: dict = field(default_factory=dict)
    source: str = ""

    def has(self, challenge: str) -> bool:
        """Whether this basis can score ``challenge``."""
        return self.c1 is not None if challenge == "c1" else (self.c2_modes is not None or self.c2_track is not None)


def _series(path: Path, value_col: str) -> dict[str, np.ndarray]:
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
    return {"t_s": t, value_col: np.abs(v) if value_col == "ias_hz" else v}


def _json(path: Path) -> dict:
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise HarnessError(f"cannot read JSON ({exc})", path=path) from None
    if not isinstance(obj, dict):
        raise HarnessError("expected a JSON object", path=path)
    return obj


def _modes(obj: dict, path: Path) -> dict[str, float]:
    try:
        return {m: float(obj[m]["f_hz"] if isinstance(obj[m], dict) else obj[m]) for m in ("direct", "shadow")}
    except (KeyError, TypeError, ValueError):
        raise HarnessError("needs the direct and shadow mode frequencies", path=path) from None


def _with_series(name: str, folder: Path, c1_file: str, c2_file: str) -> Basis:
    """A basis with the per-frame series of ``folder`` that exist: C1 ``ias_hz``, C2 ``f_hz``."""
    basis = Basis(name, source=str(folder))
    if (folder / c1_file).is_file():
        basis.c1 = _series(folder / c1_file, "ias_hz")
    if (folder / c2_file).is_file():
        basis.c2_track = _series(folder / c2_file, "f_hz")
    return basis


def has_references(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds at least one reference file."""
    return any((Path(folder) / f).is_file() for f in REFERENCE_FILES)


def load_references(folder: str | os.PathLike, contest: Contest | None = None) -> Basis:
    """The references of ``folder`` (what ``harness references`` writes).

    Raises
    ------
    HarnessError
        If the folder holds no reference file, or a malformed one.
    """
    folder = Path(folder)
    if not has_references(folder):
        raise HarnessError(f"no reference files ({', '.join(REFERENCE_FILES)})", path=folder,
                           hint="run `harness references CONTEST_DIR`, or pass --references DIR")
    basis = _with_series("reference", folder, "C1_ias.csv", "C2_shaker.csv")
    if (folder / "C2_modes.json").is_file():
        obj = _json(folder / "C2_modes.json")
        # {"direct": f, "shadow": f}, or harness references' {"declared": ..., "modes_hz": {...} or {}, ...}
        modes = obj["modes_hz"] if isinstance(obj.get("modes_hz"), dict) else obj
        if modes.get("direct") is not None or modes.get("shadow") is not None:
            basis.c2_modes = _modes(modes, folder / "C2_modes.json")
        if obj.get("shutter_hz") is not None:
            basis.shutter_hz = float(obj["shutter_hz"])
    if basis.c2_modes is None and contest is not None and "c2" in contest.challenges \
            and contest.challenges["c2"].modes_hz:
        basis.c2_modes = _modes(contest.challenges["c2"].modes_hz, contest.root / "contest.toml")
    return basis


def _c1_known(folder: Path) -> dict:
    """The truth's C1 side parameters (``C1_params.json``) and centre track (``C1_centre.csv``), where present."""
    out: dict = {}
    path = folder / "C1_params.json"
    if path.is_file():
        try:
            params = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise HarnessError(f"cannot read JSON ({exc})", path=path) from None
        if isinstance(params, dict):
            out.update({k: params[k] for k in C1_SIDE_KEYS if params.get(k) is not None})
    path = folder / "C1_centre.csv"
    if path.is_file():
        import pandas as pd

        try:
            df = pd.read_csv(path)
            out["centre"] = {"t_s": df["t"].to_numpy(float), "xy_px": df[["x_px", "y_px"]].to_numpy(float)}
        except (OSError, ValueError, KeyError) as exc:
            raise HarnessError(f"cannot read the centre track ({exc})", path=path) from None
    return out


def load_truth(folder: str | os.PathLike) -> Basis:
    """The exact truth of a synthetic contest (``truth/``, ``docs/contest-format.md``)."""
    folder = Path(folder)
    basis = _with_series("truth", folder, "C1_frames.csv", "C2_frames.csv")
    basis.c1_known = _c1_known(folder)
    if (folder / "C2_params.json").is_file():
        params = _json(folder / "C2_params.json")
        if "modes" in params:
            basis.c2_modes = _modes(params["modes"], folder / "C2_params.json")
        if params.get("f_sh_hz") is not None:
            basis.shutter_hz = float(params["f_sh_hz"])
    if basis.c1 is None and basis.c2_track is None and basis.c2_modes is None:
        raise HarnessError("no truth files (C1_frames.csv, C2_frames.csv, C2_params.json)", path=folder)
    return basis
