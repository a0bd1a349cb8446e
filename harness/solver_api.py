"""The solver interface: the command contract, the Python-module form, and checking what a solver wrote.

The **command contract**, for any language (``docs/adding-a-solver.md``)::

    <solver> --challenge NAME --video PATH --out DIR --contest-json FILE

writes the challenge's result file into ``DIR`` (each challenge of
:mod:`harness.challenges` declares its own: ``C1.csv`` for C1, ``C2.json`` for
C2, with optional ones beside) and exits 0. ``FILE`` (:data:`CONTEST_JSON`) names
the mute videos of every challenge of the contest, the run's own among them
(:class:`ContestVideos`): a solver may use the others (the same phone filmed them).

The **module form** (baselines in ``solvers/``, and a submission's ``solver.py``)
is a Python module with ``NAME``, ``METHOD``, ``PAPER_SECTION`` (strings) and
one ``solve_<challenge>(video, out_dir)`` per challenge it solves
(``solve_c1``, ``solve_c2``), or ``solve_<challenge>(video, out_dir, contest)``
to receive the :class:`ContestVideos` too. This module, run as
``python -m harness.solver_api MODULE --challenge c1 --video PATH --out DIR [--contest-json FILE]``
(MODULE a dotted name or a ``.py`` file), wraps it into the command contract;
the runner does that inside the sandbox, where this module imports the
standard library only (the registry of challenges is the host's).

The host never imports a solver: :func:`inspect_module` reads its metadata and
which challenges it solves from its syntax tree.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.util
import inspect
import json
import re
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path

#: Exit code of the wrapper when the module does not solve the challenge asked.
EXIT_NOT_SOLVED = 3

#: The name of the contest file a run is given (``/input/contest.json`` in the sandbox).
CONTEST_JSON = "contest.json"

_META = ("NAME", "METHOD", "PAPER_SECTION")


@dataclass(frozen=True)
class ModuleInfo:
    """What a solver module declares, read from its source without running it."""

    name: str
    method: str
    paper_section: str
    challenges: tuple[str, ...]


def inspect_module(path: Path) -> ModuleInfo:
    """Metadata and solved challenges of the solver module at ``path``, from its syntax tree.

    ``NAME`` defaults to the file's stem; a module with no ``solve_<challenge>``
    of a known challenge solves nothing (``challenges == ()``). Nothing is executed.
    """
    from harness import challenges  # the host's registry: never imported inside the sandbox

    known = challenges.names()
    try:
        if path.is_symlink():  # its target is not read on the host
            raise ValueError("a symbolic link")
        tree = ast.parse(path.read_bytes(), filename=str(path))
    except (SyntaxError, ValueError, RecursionError, MemoryError, UnicodeDecodeError):
        return ModuleInfo(path.stem, "", "", known)  # let it run and fail visibly
    meta: dict[str, str] = {}
    funcs: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            funcs.add(node.name)
        elif isinstance(node, ast.Assign) and isinstance(getattr(node.value, "value", None), str):
            for target in node.targets:
                if isinstance(target, ast.Name) and target.id in _META:
                    meta[target.id] = " ".join(node.value.value.split())[:200]
        elif isinstance(node, ast.ImportFrom):  # `from x import solve_c1` counts too
            funcs |= {a.asname or a.name for a in node.names}
    return ModuleInfo(meta.get("NAME", path.stem), meta.get("METHOD", ""), meta.get("PAPER_SECTION", ""),
                      tuple(c for c in known if f"solve_{c}" in funcs))


# ------------------------------------------------------------------------------------------- the contest


@dataclass(frozen=True)
class ContestVideos:
    """What a run knows of its contest (``contest.json``): the mute video of each challenge, as the run sees it.

    Attributes
    ----------
    challenge : str
        The challenge this run solves.
    videos : dict of str to Path
        Each challenge's mute video (the run's own among them), by challenge name.
    f_fr_hz : dict of str to float or None
        Each challenge's frame rate as the organisers publish it (``contest.toml``), None when not known.
    """

    challenge: str
    videos: dict[str, Path] = field(default_factory=dict)
    f_fr_hz: dict[str, float | None] = field(default_factory=dict)

    def video(self, challenge: str) -> Path | None:
        """The mute video of ``challenge``, or None if the contest has none."""
        return self.videos.get(challenge)

    def to_json(self) -> dict:
        """The content of ``contest.json``: ``{"challenge": ..., "videos": {name: {"path": ..., "f_fr_hz": ...}}}``."""
        return {"challenge": self.challenge,
                "videos": {n: {"path": str(p), "f_fr_hz": self.f_fr_hz.get(n)} for n, p in self.videos.items()}}

    @classmethod
    def from_json(cls, data: dict) -> "ContestVideos":
        """Read :meth:`to_json`'s form; ValueError naming what is wrong."""
        try:
            videos = {str(n): v for n, v in data["videos"].items()}
            return cls(str(data["challenge"]), {n: Path(v["path"]) for n, v in videos.items()},
                       {n: (None if v.get("f_fr_hz") is None else float(v["f_fr_hz"])) for n, v in videos.items()})
        except (KeyError, TypeError, AttributeError, ValueError) as exc:
            raise ValueError(f"not a contest.json of the solver contract ({type(exc).__name__}: {exc})") from None


def load_contest_json(path: Path) -> ContestVideos:
    """:class:`ContestVideos` from a ``contest.json`` file; ValueError naming the file if it is not one."""
    try:
        return ContestVideos.from_json(json.loads(Path(path).read_text(encoding="utf-8")))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def takes_contest(solve) -> bool:
    """Whether a ``solve_<challenge>`` accepts a third positional argument (the :class:`ContestVideos`)."""
    try:
        params = list(inspect.signature(solve).parameters.values())
    except (TypeError, ValueError):
        return False
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) >= 3 or any(p.kind == p.VAR_POSITIONAL for p in params)


# ------------------------------------------------------------------------------------------- output checks


def check_results(folder: Path, challenge: str) -> str | None:
    """Why the results of ``challenge`` in ``folder`` are invalid, or None: the scorer's rules.

    One validator for the runner and the scorer: :func:`harness.submissions.check_results`.
    It is imported here, when called: this module also runs inside the sandbox,
    as the wrapper of every module solver, and there imports the standard
    library only. The check itself runs on the host, on the copied files.
    """
    from harness.submissions import check_results as scorer_check

    return scorer_check(folder, challenge)


# ------------------------------------------------------------------------------------------------- wrapper


def load_module(spec: str):
    """Import a solver module from a dotted name or a ``.py`` file path."""
    if spec.endswith(".py"):
        path = Path(spec)
        sys.path.insert(0, str(path.parent))  # its sibling files import as in a script
        module_spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[path.stem] = module
        module_spec.loader.exec_module(module)
        return module
    return importlib.import_module(spec)


def standalone_main(argv: list[str] | None, solve, prog: str, description: str = "") -> int:
    """``--video V --out DIR`` for one solve function: how a solver module runs on its own.

    Used by ``python -m solvers.<name>`` (outside the sandbox, for development).
    A user error (:class:`harness.errors.HarnessError`: no rotor found, video
    too short...) is one line on stderr and exit code 2.
    """
    from harness.errors import EXIT_USER_ERROR, HarnessError

    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--video", required=True, type=Path)
    p.add_argument("--out", required=True, type=Path)
    if takes_contest(solve):
        p.add_argument("--contest-json", type=Path, default=None, help="the contest's mute videos (contest.json)")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        if getattr(args, "contest_json", None) is not None:
            try:
                contest = load_contest_json(args.contest_json)
            except ValueError as exc:
                raise HarnessError(str(exc), hint="see docs/adding-a-solver.md, the contest file") from None
            solve(args.video, args.out, contest)
        else:
            solve(args.video, args.out)
    except HarnessError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return EXIT_USER_ERROR
    return 0


def _challenge_name(text: str) -> str:
    if not re.fullmatch(r"[a-z][a-z0-9_]*", text):
        raise argparse.ArgumentTypeError(f"not a challenge name: {text!r}")
    return text


def main(argv: list[str] | None = None) -> int:
    """``python -m harness.solver_api MODULE --challenge NAME --video PATH --out DIR [--contest-json FILE]``.

    A ``solve_<challenge>`` with three parameters gets the :class:`ContestVideos` of ``FILE`` (without
    ``FILE``: the run's own video alone); one with two gets the video and the folder, as before.
    """
    p = argparse.ArgumentParser(prog="python -m harness.solver_api",
                                description="Run a solver module under the command contract.")
    p.add_argument("module", help="dotted module name or path of a .py file")
    p.add_argument("--challenge", required=True, type=_challenge_name, help="the challenge's name, e.g. c1")
    p.add_argument("--video", required=True, type=Path)
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--contest-json", type=Path, default=None,
                   help="the contest's mute videos (docs/adding-a-solver.md); passed on to a solve function of three")
    args = p.parse_args(argv)
    module = load_module(args.module)
    solve = getattr(module, f"solve_{args.challenge}", None)
    if not callable(solve):
        print(f"solver {args.module}: no solve_{args.challenge}(video, out_dir): it does not solve "
              f"{args.challenge}", file=sys.stderr)
        return EXIT_NOT_SOLVED
    args.out.mkdir(parents=True, exist_ok=True)
    if takes_contest(solve):
        contest = (load_contest_json(args.contest_json) if args.contest_json is not None
                   else ContestVideos(args.challenge, {args.challenge: args.video}))
        solve(args.video, args.out, contest)
    else:
        solve(args.video, args.out)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except SystemExit:
        raise
    except BaseException:
        traceback.print_exc()
        sys.exit(1)
