"""Print pip constraints pinning every dependency of pyproject.toml to its floor: ``name==X`` for ``name>=X``.

``make test-floors`` installs the harness with these constraints into a venv of
its own, so that the tests run against exactly the lowest versions the
project declares (``python tools/floors.py [--extras test] > floors.txt``).
A dependency without a ``>=`` floor is refused: every one must have one.
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: ``name[extra]>=1.2.3`` (environment markers and other clauses after a comma or semicolon are not allowed).
_FLOOR = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(\[[^\]]*\])?\s*>=\s*([0-9][0-9A-Za-z.]*)\s*$")


def floors(requirements: list[str]) -> list[str]:
    """``name==floor`` for each requirement ``name>=floor`` (``name[extra]==floor``: the extra's dependencies too).

    Raises
    ------
    ValueError
        A requirement that is not of the form ``name>=version``.
    """
    pins = []
    for req in requirements:
        m = _FLOOR.match(req)
        if not m:
            raise ValueError(f"{req!r} has no single '>=' floor: write it as name>=VERSION")
        pins.append(f"{m.group(1)}{m.group(2) or ''}=={m.group(3)}")
    return pins


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pyproject", default=str(ROOT / "pyproject.toml"))
    parser.add_argument("--extras", action="append", default=[], help="optional-dependency groups to pin too")
    args = parser.parse_args(argv)
    project = tomllib.loads(Path(args.pyproject).read_text(encoding="utf-8"))["project"]
    reqs = list(project["dependencies"])
    for extra in args.extras:
        reqs += project["optional-dependencies"][extra]
    try:
        print("\n".join(floors(reqs)))
    except ValueError as exc:
        print(f"tools/floors.py: {args.pyproject}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
