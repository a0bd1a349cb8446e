"""Shared helpers of the sandbox and runner tests (no tests here): a fake contest with secrets around it.

Layout made in a temporary folder::

    contest/contest.toml, videos/C1.mp4 (with "soundtrack"), videos/C1_mute.mp4, C2..., truth/
    references/C1_ias.csv       the organisers' references
    subs/other/C1.csv           another team's results
    subs/<team>/solver.py       the submissions under test

Every secret file holds a token that must never show up in what a solver prints or writes.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

from harness.tomlwrite import dumps as toml_dumps

SECRETS = {
    "contest/videos/C1.mp4": "TOKEN-ORIGINAL-VIDEO-C1",
    "contest/videos/C2.mp4": "TOKEN-ORIGINAL-VIDEO-C2",
    "contest/truth/C1_frames.csv": "TOKEN-TRUTH",
    "contest/contest.secret": "TOKEN-CONTEST-FOLDER",
    "references/C1_ias.csv": "TOKEN-REFERENCE",
    "subs/other/C1.csv": "TOKEN-OTHER-TEAM",
}

#: Small limits: every hostile run ends in a few seconds.
TEST_LIMITS = {"wall_s": 4, "cpu_s": 1, "memory_mb": 256, "processes": 32, "output_mb": 4, "log_mb": 1, "tmp_mb": 64}

GOOD_C1 = '''
def solve_c1(video, out_dir):
    data = open(video, "rb").read()
    assert data.startswith(b"MUTE-VIDEO"), data[:20]
    (out_dir / "C1.csv").write_text("t,ias_hz\\n0.0,10.5\\n0.033,10.6\\n")
'''

GOOD_C2 = '''
def solve_c2(video, out_dir):
    import json
    (out_dir / "C2.json").write_text(json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}, "shutter_hz": 35100.0}))
'''


def make_contest(root: Path, limits: dict | None = None) -> Path:
    """Write the fake contest and its secrets under ``root``; returns the contest folder."""
    for rel, token in SECRETS.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(f"{token}\n")
    for c in ("C1", "C2"):
        (root / f"contest/videos/{c}_mute.mp4").write_bytes(b"MUTE-VIDEO " + b"\0" * 1000)
    table = {"contest": {"name": "fake", "synthetic": True}}
    for c in ("c1", "c2"):
        table[c] = {"video": f"videos/{c.upper()}.mp4", "mute_video": f"videos/{c.upper()}_mute.mp4", "f_fr_hz": 30.0}
    table["truth"] = {"dir": "truth"}
    table["limits"] = dict(TEST_LIMITS if limits is None else limits)
    (root / "contest/contest.toml").write_text(toml_dumps(table))
    return root / "contest"


def make_team(root: Path, name: str, source: str, **files: str) -> Path:
    """A team folder ``root/subs/<name>`` with ``solver.py`` (dedented ``source``) and extra files."""
    team = root / "subs" / name
    team.mkdir(parents=True, exist_ok=True)
    (team / "solver.py").write_text(textwrap.dedent(source))
    for fname, text in files.items():
        p = team / fname
        p.write_text(textwrap.dedent(text))
        if fname.endswith(".sh"):
            p.chmod(0o755)
    return team


def host_processes_with(token: str) -> list[int]:
    """Host pids whose command line contains ``token``."""
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if token.encode() in (d / "cmdline").read_bytes():
                    found.append(int(d.name))
            except OSError:
                pass
    return found


def leftover_cgroups(pid: int | None = None) -> list[Path]:
    """Run cgroups of harness process ``pid`` (any harness process if None) still present.

    The leaf a harness moves itself into under cgroup v2 (``harness-<pid>-main``) is not a run's: it stays.
    """
    pattern = f"harness-{pid if pid is not None else '*'}-[0-9]*"
    return [p for root in Path("/sys/fs/cgroup").iterdir() if root.is_dir() for p in root.rglob(pattern)]


def tree(root: Path) -> set[str]:
    """Every path under ``root``, relative."""
    return {str(p.relative_to(root)) for p in root.rglob("*")}
