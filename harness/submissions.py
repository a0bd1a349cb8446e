"""Loading a team's folder: result files into arrays, or the reason it is rejected (``docs/submission-format.md``).

Nothing a team sends is trusted: every file is size-checked before it is
read, decoded as strict UTF-8, and parsed by rules that name the row and the
column that break them. A broken file never raises out of :func:`load_team`;
it becomes a rejection reason for that team (and that challenge), so that one
broken team never stops the others. A reason names the file, says what is
wrong and what to do: ``C1.csv: row 10, column ias_hz: nan is not a finite
number; write a number for every frame...``. ``team.toml`` and ``solver.toml``
are read by the typed reader of :mod:`harness.config` against :data:`TEAM_FILE_KEYS`
and :func:`solver_keys`; a broken one rejects the whole folder (:func:`config_problem`).

The same rules judge what a solver writes in the sandbox
(:func:`check_results`, called by the runner through
:func:`harness.solver_api.check_results`), so a run is ``invalid_output``
for exactly the files the scorer would reject, with the same reason.
"""

from __future__ import annotations

import json
import math
import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness import challenges, safe_files
from harness.config import REQUIRED, ConfigError, Key, check, parse_toml

#: Largest result CSV read (bytes): a 1 h video at 240 fps is ~2 MB of CSV.
MAX_CSV_BYTES = 50 * 1024 * 1024
#: Largest JSON or TOML file read (bytes).
MAX_SMALL_FILE_BYTES = 1024 * 1024
#: Most rows a result CSV may have.
MAX_ROWS = 1_000_000
#: Largest magnitude of any number a team sends (s, rev/s, Hz): beyond it, squares could overflow.
MAX_ABS_VALUE = 1e9

TEAM_FILE, RUN_FILE, SOLVER_FILE = "team.toml", "run.json", "solver.toml"
CODE_FILES = ("solver.py", SOLVER_FILE)
CODE_SUBMISSION_REASON = ("code submission: needs `harness run` (sandbox); pass --contest CONTEST_DIR to "
                          "`harness score` to run it first (docs/sandbox.md)")
#: Where the rules are written down, for the hints.
FORMAT_DOC = "docs/submission-format.md"
#: Where ``solver.toml`` is described.
SOLVER_DOC = "docs/adding-a-solver.md"
#: Folder names that are not teams: hidden ones, and ``_template`` and the like.
SKIPPED_PREFIXES = ("_", ".")


class Rejected(Exception):
    """A team's file breaks the submission format; ``str(exc)`` is the reason, one line.

    Parameters
    ----------
    message : str
        The file and what is wrong with it: ``"C1.csv: no data rows"``.
    hint : str, optional
        What to do about it; the reason is then ``"message; hint"``.
    """

    def __init__(self, message: str, hint: str | None = None):
        super().__init__(f"{message}; {hint}" if hint else message)


def clip(text: str, width: int) -> str:
    """``text`` on one line, at most ``width`` characters, keeping its start and its end (the cause is often last);
    control characters escaped."""
    text = safe_files.printable(" ".join(str(text).split()))
    if len(text) <= width:
        return text
    head = (width - 5) // 2
    return f"{text[:head]} ... {text[len(text) - (width - 5 - head):]}"


@dataclass
class TeamEntry:
    """One team's folder, loaded.

    Attributes
    ----------
    team : str
        Folder name (the team's identifier).
    path : Path
    name : str
        Display name (``team.toml``'s ``name``, else the folder name).
    info : dict
        The rest of ``team.toml`` (members, method, section...).
    results : dict
        Challenge name -> its valid result (the challenge's ``load_result``).
    rejected : dict
        Challenge name (or None for the whole folder) -> reason.
    """

    team: str
    path: Path
    name: str
    info: dict[str, Any] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)
    rejected: dict[str | None, str] = field(default_factory=dict)

    @property
    def challenges(self) -> list[str]:
        """The challenges the team entered (scored or rejected), in registry order."""
        found = {c for c in self.rejected if c} | set(self.results)
        return [c for c in challenges.names() if c in found]


# --- reading untrusted files ---------------------------------------------------------------------------------

def read_text(path: Path, max_bytes: int) -> str:
    """The file's text, refusing a link, a hard link or any other than a regular file
    (:func:`harness.safe_files.open_regular`: the link's target is never read nor named), a file larger
    than ``max_bytes`` before reading it, and one that is not UTF-8."""
    try:
        data = safe_files.read_bytes(path, max_bytes)
    except safe_files.TooLarge as exc:
        raise Rejected(exc.message, "write one row per video frame, with fewer digits") from None
    except safe_files.Unsafe as exc:
        raise Rejected(exc.message, exc.hint) from None
    except OSError as exc:
        raise Rejected(f"{path.name}: cannot read ({exc.strerror})", "send it as a readable file") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise Rejected(f"{path.name}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
                       "save it as UTF-8 (plain ASCII digits and commas are UTF-8)") from None
    return text.removeprefix("\ufeff")


#: Most characters of a team's file that a reason quotes.
EXCERPT_CHARS = 60


def excerpt(text: str, width: int = EXCERPT_CHARS) -> str:
    """A short quote of a team's (checked) file for a reason, in quotes: at most ``width`` characters,
    control characters escaped (``'\\x1b[31m...'``), ``...`` where it was cut."""
    shown, size = [], 0
    for c in str(text):
        piece = safe_files.printable(c)
        if size + len(piece) > width:
            return f"'{''.join(shown)}...'"
        shown.append(piece)
        size += len(piece)
    return f"'{''.join(shown)}'"


def parse_csv(text: str, columns: tuple[str, ...], name: str, text_columns: tuple[str, ...] = ()) -> dict:
    """Parse a result CSV with exactly the header ``columns``; numbers must be finite.

    Parameters
    ----------
    text : str
    columns : tuple of str
        The required header, in order.
    name : str
        File name, for the reasons.
    text_columns : tuple of str
        Columns kept as (stripped) strings.

    Returns
    -------
    dict
        Column name -> ndarray (float, or str for ``text_columns``).

    Raises
    ------
    Rejected
    """
    expected = ",".join(columns)
    lines = text.rstrip().splitlines()
    if not lines or not lines[0].strip():
        raise Rejected(f"{name}: empty file", f"write the header {expected} and one row per video frame")
    header = tuple(h.strip() for h in lines[0].split(","))
    if header != columns:
        raise Rejected(f"{name}: header is {excerpt(','.join(header))}, expected {expected!r}",
                       f"make the first line exactly {expected} ({FORMAT_DOC})")
    body = lines[1:]
    if not body:
        raise Rejected(f"{name}: no data rows", f"write one row per video frame under the header {expected}")
    if len(body) > MAX_ROWS:
        raise Rejected(f"{name}: {len(body)} rows, over the {MAX_ROWS} row limit", "write one row per video frame")
    ncol = len(columns)
    rows = [line.split(",") for line in body]
    if set(map(len, rows)) != {ncol}:
        i, r = next((i, r) for i, r in enumerate(rows) if len(r) != ncol)
        raise Rejected(f"{name}: row {i + 2} has {len(r)} fields, expected {ncol}",
                       f"write {ncol} comma-separated fields per row, {expected}")
    cols = list(zip(*rows))
    out = {}
    for j, col in enumerate(columns):
        if col in text_columns:
            out[col] = np.array([v.strip() for v in cols[j]])
            continue
        try:
            values = np.array(cols[j], dtype=float)
        except ValueError:
            values = None
        if values is None or not np.all(np.isfinite(values)):
            for i, v in enumerate(cols[j]):
                try:
                    x = float(v)
                except ValueError:
                    raise Rejected(f"{name}: row {i + 2}, column {col}: {excerpt(v.strip(), 20)} is not a number",
                                   "write plain decimal numbers, with a dot (e.g. 12.5)") from None
                if not math.isfinite(x):
                    raise Rejected(f"{name}: row {i + 2}, column {col}: {v.strip()[:20]} is not a finite number",
                                   "write a number in every row (fill a frame you could not measure, "
                                   "e.g. from its neighbours)")
        big = np.flatnonzero(np.abs(values) > MAX_ABS_VALUE)
        if big.size:
            i = int(big[0])
            raise Rejected(f"{name}: row {i + 2}, column {col}: {values[i]:g} is out of range "
                           f"(|x| <= {MAX_ABS_VALUE:g})", "give times in s and speeds and frequencies in Hz")
        out[col] = values
    return out


def check_times(t_s: np.ndarray, name: str) -> None:
    """Times must be strictly increasing (a repeated time is reported as a duplicated row)."""
    dt = np.diff(t_s)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        what = "duplicated time" if dt[i] == 0 else "times not increasing"
        raise Rejected(f"{name}: {what} at row {i + 3} (t={t_s[i + 1]:g} s after t={t_s[i]:g} s)",
                       "sort the rows by time, one row per time")


def read_json_object(path: Path) -> dict:
    """A small JSON file holding an object."""
    text = read_text(path, MAX_SMALL_FILE_BYTES)
    try:
        obj = json.loads(text, parse_constant=float)  # NaN, Infinity: rejected where a number is read
    except json.JSONDecodeError as exc:
        raise Rejected(f"{path.name}: not valid JSON ({exc.msg} at line {exc.lineno})",
                       "write it with a JSON library (json.dump)") from None
    if not isinstance(obj, dict):
        raise Rejected(f"{path.name}: JSON must be an object, not {type(obj).__name__}",
                       f"write a JSON object, as {FORMAT_DOC} shows")
    return obj


#: The keys of ``team.toml``, at its top level or in a ``[team]`` table.
TEAM_KEYS = (
    Key("name", "string", "display name in the leaderboards", default_doc="the folder's name"),
    Key("members", "strings", "who the team is"),
    Key("method", "string", "the method, in one line"),
    Key("section", "string", "the paper section of the method, if any"),
    Key("paper_section", "string", "the same, as the harness writes it for a baseline"),
    Key("demo", "boolean", "a demo team of the harness (`docs/demo-submissions.md`)"),
    Key("failure", "string", "the failure a demo team shows"),
    Key("baseline", "boolean", "written by the harness beside a baseline's runs"),
)
#: The schema of ``team.toml``.
TEAM_FILE_KEYS = TEAM_KEYS + (Key("team", "table", "the same keys in a `[team]` table", keys=TEAM_KEYS),)


def solver_keys() -> tuple[Key, ...]:
    """The schema of ``solver.toml`` (the challenges of the registry)."""
    return (
        Key("command", "command", "the command run from the team folder (a string is split as a shell does); "
            "the contract's arguments are appended", default=REQUIRED),
        Key("challenges", "strings", "the challenges it solves", default_doc="every challenge",
            choices=challenges.names()),
        Key("name", "string", "the solver's name, shown in the leaderboards", default_doc="the folder's name"),
        Key("method", "string", "the method, in one line"),
    )


def read_team_file(path: Path, keys: tuple[Key, ...], doc: str) -> dict[str, Any]:
    """A team's TOML file (``team.toml``, ``solver.toml``) checked against ``keys``, defaults filled in.

    Raises
    ------
    Rejected
        The file is too large, not UTF-8, not TOML, or a key breaks ``keys``: one line naming the file,
        the key, what was found and what is expected (:mod:`harness.config`), ending with what to read (``doc``).
    """
    hint = f"see {doc}"
    try:
        return check(parse_toml(read_text(path, MAX_SMALL_FILE_BYTES), path.name, hint=hint), keys, path.name,
                     hint=hint)
    except ConfigError as exc:
        raise Rejected(exc.one_line()) from None


def read_solver_toml(path: Path) -> dict[str, Any]:
    """``solver.toml`` checked (:func:`solver_keys`), its ``command`` a list of strings.

    Raises
    ------
    Rejected
    """
    meta = read_team_file(path, solver_keys(), SOLVER_DOC)
    if isinstance(meta["command"], str):
        try:
            meta["command"] = shlex.split(meta["command"])
        except ValueError as exc:
            raise Rejected(f"{path.name}: command: {exc} in {clip(meta['command'], 60)!r}",
                           f'write it as a list of strings, e.g. command = ["./solve", "--fast"]; see {SOLVER_DOC}'
                           ) from None
        if not meta["command"]:
            raise Rejected(f"{path.name}: command: found an empty command, expected a string or a non-empty list "
                           f"of strings", f"see {SOLVER_DOC}")
    return meta


def config_problem(folder: Path) -> str | None:
    """Why a team folder is rejected whatever its results: its ``team.toml`` or its ``solver.toml`` is broken.

    The one rule for the scorer (:func:`load_team`) and the runner, which does
    not run such a folder's code. None when both are fine, or absent.
    """
    try:
        for name, read in ((TEAM_FILE, lambda p: read_team_file(p, TEAM_FILE_KEYS, FORMAT_DOC)),
                           (SOLVER_FILE, read_solver_toml)):
            if (folder / name).exists() or (folder / name).is_symlink():
                read(folder / name)
    except Rejected as exc:
        return str(exc)
    return None


def _json_safe(value: Any) -> Any:
    """A TOML value as JSON can hold it: dates and non-finite floats become strings."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if (isinstance(value, float) and not math.isfinite(value)) or not isinstance(value, (str, int, float, bool)):
        return str(value)
    return value


#: Fields of a run record (``docs/sandbox.md``) kept in a team's ``info["runs"][challenge]`` for display.
RUN_FIELDS = ("status", "wall_s", "cpu_s", "peak_mem_bytes", "enforcement")


def _run_record(path: Path) -> tuple[str | None, str | None, dict]:
    """(challenge named by run.json or None, rejection reason or None, the record) from a run record."""
    rec = read_json_object(path)
    status = rec.get("status")
    challenge = rec.get("challenge") if rec.get("challenge") in challenges.names() else None
    if status == "ok":
        return challenge, None, rec
    reason = rec.get("reason")
    text = f"run {clip(status, 40)}" if isinstance(status, str) else \
        "run.json: no status; write it with `harness run`, or remove it"
    if isinstance(reason, str) and reason.strip():
        text += f": {clip(reason, MAX_REASON_CHARS)}"
    return challenge, text, rec


#: Longest run reason kept from a ``run.json`` (its start and its end are kept).
MAX_REASON_CHARS = 600


def _note_run(entry: TeamEntry, challenge: str | None, rec: dict) -> None:
    """Keep what a run record says about the run (kind, time, memory) in ``entry.info`` for the tables."""
    if rec.get("kind") == "baseline":
        entry.info["kind"] = "baseline"
    if challenge is not None:
        entry.info.setdefault("runs", {})[challenge] = {k: _json_safe(rec.get(k)) for k in RUN_FIELDS if k in rec}


def _listing(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()} if folder.is_dir() else set()


def _load_results(entry: TeamEntry, folder: Path, only: str | None = None) -> None:
    """Load the run record and result files of ``folder`` into ``entry`` (``only``: that challenge's files)."""
    present = _listing(folder)
    entered = [c for c in _entered(present) if only in (None, c)]
    if RUN_FILE in present:
        try:
            challenge, reason, rec = _run_record(folder / RUN_FILE)
            _note_run(entry, challenge or only, rec)
        except Rejected as exc:
            challenge, reason = only, str(exc)
        if reason:
            for c in entered or [only or challenge]:
                entry.rejected[c] = reason
            return
    if not entered:
        if any(c in present for c in CODE_FILES):
            entry.rejected[only] = CODE_SUBMISSION_REASON
        else:
            entry.rejected[only] = _no_results_reason(folder, present, only)
        return
    for name in entered:
        try:
            entry.results[name] = challenges.get(name).load_result(folder, present)
        except Rejected as exc:
            entry.rejected[name] = str(exc)


def _no_results_reason(folder: Path, present: set[str], only: str | None) -> str:
    """Why a folder holds no result: what was expected, and what was found instead."""
    wanted = challenges.get(only).result_file if only else " or ".join(
        c.result_file for c in challenges.registry().values())
    found = sorted(n for n in present if not n.startswith(".") and n != TEAM_FILE)
    seen = f" (found {', '.join(clip(n, 40) for n in found[:5])}{', ...' if len(found) > 5 else ''})" if found else ""
    where = f" in {only}/" if only else ""
    return (f"no result files ({wanted}){where}{seen}; put {wanted} in the folder (names are case-sensitive; "
            f"{FORMAT_DOC})")


def check_results(folder: Path, challenge: str) -> str | None:
    """Why the result files a solver wrote for ``challenge`` into ``folder`` would be rejected, or None.

    The scorer's own rules (the challenge's ``check_result``), but for how
    much of the video the rows cover, judged when scoring. The runner
    calls it (through :func:`harness.solver_api.check_results`) to decide
    ``invalid_output``, so a run's reason reads as the scorer's.
    """
    folder = Path(folder)
    spec = challenges.get(challenge)
    if not (folder / spec.result_file).exists():
        return (f"{spec.result_file}: not written; the solver must write it into its --out folder "
                f"(docs/adding-a-solver.md)")
    try:
        spec.check_result(folder)
    except Rejected as exc:
        return str(exc)
    return None


def load_team(folder: str | os.PathLike) -> TeamEntry:
    """Load a team's folder; never raises for what is in it.

    The folder holds the result files itself, or one result folder per
    challenge named after it, ``c1/`` and ``c2/`` (the layout of ``harness run``'s
    runs), each with its own optional ``run.json``.

    Returns
    -------
    TeamEntry
        With ``results`` holding each valid result and ``rejected`` a reason for
        each broken challenge (key None: the whole folder).
    """
    folder = Path(folder)
    entry = TeamEntry(team=folder.name, path=folder,
                      name=safe_files.printable(" ".join(folder.name.split()))[:80] or folder.name)
    if os.path.islink(folder):
        entry.rejected[None] = (f"the team folder {clip(folder.name, 40)} is a symbolic link; put the files "
                                f"themselves in a folder of that name ({FORMAT_DOC})")
        return entry
    present = _listing(folder)
    unsafe = folder_problem(folder)
    if unsafe:
        for c in _entered(present) or [c for c in challenges.names() if c in present] or [None]:
            entry.rejected[c] = unsafe
        return entry
    split = [c for c in challenges.names() if (folder / c).is_dir()] if not _entered(present) else []
    try:
        why = config_problem(folder)
        if why:
            raise Rejected(why)
        meta = read_team_file(folder / TEAM_FILE, TEAM_FILE_KEYS, FORMAT_DOC) if TEAM_FILE in present else {}
    except Rejected as exc:
        for c in _entered(present) or split or [None]:
            entry.rejected[c] = str(exc)
        return entry
    team_table = meta.get("team", meta)
    if team_table.get("name", "").strip():
        entry.name = safe_files.printable(" ".join(team_table["name"].split()))[:80]
    entry.info = {k: _json_safe(v) for k, v in team_table.items() if k != "name"}
    if split:
        for c in split:
            _load_results(entry, folder / c, only=c)
    else:
        _load_results(entry, folder)
    return entry


def folder_problem(folder: Path, limits: safe_files.Limits = safe_files.Limits()) -> str | None:
    """Why a team's folder is not read at all, or None: it holds a link, a hard link, a device, a FIFO or a
    socket, a name that is not UTF-8, or more than ``limits`` allow (:func:`harness.safe_files.check_folder`,
    the rule ``harness submissions add`` applies to an upload). The reason names the entry, never its target."""
    try:
        safe_files.check_folder(folder, limits)
    except safe_files.Unsafe as exc:
        return f"{exc}; nothing of this folder is read ({FORMAT_DOC})"
    except OSError as exc:
        return f"{clip(folder.name, 40)}: cannot read the folder ({exc.strerror}); make it readable"
    return None


def _entered(present: set[str]) -> list[str]:
    return [c.name for c in challenges.registry().values() if any(f in present for f in c.entry_files)]


def is_team_folder(folder: Path) -> bool:
    """Whether ``folder`` itself is a team's folder: it holds a result, code or run record, or a
    challenge's subfolder (``c1/``, ``c2/``) holding one. The one rule, for the runner and the scorer."""
    marks = {f for c in challenges.registry().values() for f in (c.result_file, *c.entry_files)}
    marks |= {*CODE_FILES, RUN_FILE}
    return folder.is_dir() and any(os.path.lexists(d / f) for d in (folder, *(folder / c for c in challenges.names()))
                                   for f in marks)


def _subfolders(folder: Path) -> list[Path]:
    """The candidate teams of a folder: its folders and links to folders (a link is then rejected as a team)."""
    return sorted(q for q in folder.iterdir() if q.is_dir() and not q.name.startswith(SKIPPED_PREFIXES))


@dataclass(frozen=True)
class TeamFolder:
    """A path known to be one team's folder, even one holding nothing the scorer recognises.

    :func:`team_folders` takes it as it is, never as a group of teams: so a
    team folder picked from a group by someone else (``harness score
    --contest`` picks the teams with nothing to run) is rejected for what it
    lacks instead of vanishing.
    """

    path: Path

    def __fspath__(self) -> str:
        return os.fspath(self.path)


def team_folders(paths: list[str | os.PathLike], depth: int = 3) -> list[Path]:
    """The team folders named by ``paths``: each path is a team folder, or a folder of them.

    A subfolder that is not a team folder itself but holds team folders (as
    ``runs/<contest>/submissions/``) is a group: its subfolders are listed in
    turn, ``depth`` levels down at most. Any other subfolder is a team folder
    (an empty one is then rejected for having no results). Hidden folders
    (starting with ``.``), folders starting with ``_`` (``_template``: not a
    team), and files are skipped; order is by name. A :class:`TeamFolder` is
    a team folder whatever it holds.
    """
    found: list[Path] = []
    for p in paths:
        if isinstance(p, TeamFolder):
            found.append(Path(p.path))
            continue
        p = Path(p)
        if is_team_folder(p):
            found.append(p)
        elif p.is_dir():
            for q in _subfolders(p):
                is_group = depth > 1 and not q.is_symlink() and not is_team_folder(q) and \
                    any(is_team_folder(r) for r in _subfolders(q))
                found.extend(team_folders([q], depth - 1) if is_group else [q])
    return found
