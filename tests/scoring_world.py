"""A small synthetic world for the scoring tests: references, truth, a contest folder and team folders.

Everything is made with numpy in a temporary folder; nothing depends on the
generator or the reference extraction.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from harness_cli import run_harness  # noqa: F401  (the one helper, imported from here by the scoring tests)

F_FR = 30.0
MODES = {"direct": 58.6, "shadow": 55.0}
F_SH = 35100.0


def ias_profile(t):
    """A fan run-up and run-down with a fluctuation, rev/s (unsigned)."""
    t = np.asarray(t, dtype=float)
    return 8.0 + 4.0 * np.sin(np.pi * t / 10.0) ** 2 + 0.4 * np.sin(2 * np.pi * 1.7 * t)


def shaker_profile(t):
    """A slow sweep through both modes, Hz."""
    return 53.0 + 7.0 * np.asarray(t, dtype=float) / 10.0


def frame_times(n):
    return np.arange(n) / F_FR


def write_csv(path: Path, header: str, columns) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = zip(*columns)
    path.write_text(header + "\n" + "".join(",".join(v if isinstance(v, str) else repr(float(v)) for v in r) + "\n"
                                            for r in rows))
    return path


def make_references(folder: Path, n: int = 300, noise: float = 0.0, seed: int = 0) -> Path:
    """references/: C1_ias.csv, C2_shaker.csv, C2_modes.json (truth plus optional noise)."""
    rng = np.random.default_rng(seed)
    t = frame_times(n)
    write_csv(folder / "C1_ias.csv", "t,ias_hz", [t, ias_profile(t) + noise * rng.standard_normal(n)])
    write_csv(folder / "C2_shaker.csv", "t,f_hz", [t, shaker_profile(t) + noise * rng.standard_normal(n)])
    (folder / "C2_modes.json").write_text(json.dumps({m: f + noise for m, f in MODES.items()}))
    return folder


def make_contest(folder: Path, n: int = 300) -> Path:
    """A synthetic contest folder with contest.toml and truth/ (no videos: scoring does not read them)."""
    t = frame_times(n)
    truth = folder / "truth"
    ias = ias_profile(t)
    write_csv(truth / "C1_frames.csv", "j,t,theta_rev,omega_hz,ias_hz",
              [np.arange(n), t, np.cumsum(ias) / F_FR, -ias, ias])
    f = shaker_profile(t)
    write_csv(truth / "C2_frames.csv", "j,t,f_hz,amp_direct_px,amp_shadow_px", [np.arange(n), t, f, f * 0, f * 0])
    (truth / "C2_params.json").write_text(json.dumps({
        "f_fr_hz": F_FR, "f_sh_hz": F_SH, "scan_direction": "rtl", "audio_lag_s": 0.127,
        "modes": {m: {"f_hz": v, "zeta": 0.01} for m, v in MODES.items()}}))
    (folder / "contest.toml").write_text(
        '[contest]\nname = "tiny-test"\nsynthetic = true\n\n'
        '[c1]\nvideo = "videos/C1.mp4"\nf_fr_hz = 30.0\naudio_lag_s = 0.127\nzebra_marks = 36\n\n'
        '[c2]\nvideo = "videos/C2.mp4"\nf_fr_hz = 30.0\naudio_lag_s = 0.127\n'
        'modes_hz = { direct = 58.6, shadow = 55.0 }\n\n[truth]\ndir = "truth"\n')
    return folder


def c1_team(root: Path, name: str, values=None, t=None, n: int = 300, sign: float = -1.0) -> Path:
    """A team folder with C1.csv (signed speed, as a solver might send it)."""
    t = frame_times(n) if t is None else t
    values = ias_profile(t) if values is None else values
    write_csv(root / name / "C1.csv", "t,ias_hz", [t, sign * np.asarray(values)])
    return root / name


def c2_team(root: Path, name: str, modes=None, shutter_hz=None, track: bool = False, n: int = 300,
            track_bias_hz: float = 0.0) -> Path:
    """A team folder with C2.json (and C2.csv when ``track``)."""
    folder = root / name
    folder.mkdir(parents=True, exist_ok=True)
    obj = {"modes_hz": dict(MODES if modes is None else modes)}
    if shutter_hz is not None:
        obj["shutter_hz"] = shutter_hz
    (folder / "C2.json").write_text(json.dumps(obj))
    if track:
        t = frame_times(n)
        view = np.where(t < t[-1] / 2, "direct", "shadow")
        write_csv(folder / "C2.csv", "t,f_hz,view", [t, shaker_profile(t) + track_bias_hz, view])
    return folder


#: A team name as long as a team.toml's name is kept (80 characters), longer than a 120-column leaderboard's room.
LONG_NAME = "The Extraordinarily Long-Named Team of Rolling-Shutter Enthusiasts from Nowhere!"
#: The reason of a run that crashed, longer than a leaderboard's row (kept whole: under the 600 characters kept).
LONG_REASON = ("Traceback (most recent call last): solver.py line 212 in solve_c1: the fan's hub was not found in "
               "frame 417 because the autofocus blurred the blades beyond the threshold chosen for the zebra tape; "
               "ValueError: cannot unwrap the phase of an empty track; check the rotation centre estimate, the "
               "rolling-shutter column rate, the scan direction and the blade count before trying again with "
               "a lower threshold (see docs/adding-a-solver.md)")


def run_record(folder: Path, challenge: str, status: str = "ok", reason: str | None = None,
               enforcement: str = "cgroup-v2") -> Path:
    """``folder/challenge/run.json`` as ``harness run`` writes it: a run's status, time, memory and enforcement."""
    rec = {"team": folder.name, "kind": "submission", "challenge": challenge, "status": status, "wall_s": 12.3,
           "peak_mem_bytes": 150 * 2 ** 20, "enforcement": enforcement}
    if reason is not None:
        rec["reason"] = reason
    (folder / challenge).mkdir(parents=True, exist_ok=True)
    (folder / challenge / "run.json").write_text(json.dumps(rec))
    return folder


def wide_world(root: Path) -> tuple[Path, Path, Path]:
    """A contest with both bases and teams that fill every column of both leaderboards; (submissions, references,
    contest).

    C1: side estimates scored against the truth, a team with :data:`LONG_NAME`, a run
    under weak limits, a run that crashed with :data:`LONG_REASON`, a series that
    does not cover the video; C2: a track, a shutter rate, a note; and a folder with
    nothing in it.
    """
    refs = make_references(root / "references", noise=0.05)
    contest = make_contest(root / "contest")
    (contest / "truth" / "C1_params.json").write_text(json.dumps(
        {"f_sh_hz": F_SH, "scan_direction": "rtl", "n_blades": 3, "n_holes": 6}))
    subs = root / "submissions"
    t = frame_times(300)
    alpha = c1_team(subs, "alpha", ias_profile(t) * 1.01)
    (alpha / "C1.json").write_text(json.dumps({"f_sh_hz": F_SH * 1.01, "scan_direction": "rtl", "n_blades": 3,
                                               "n_holes": 5}))
    (c1_team(subs, "long", ias_profile(t - 0.08)) / "team.toml").write_text(f'[team]\nname = "{LONG_NAME}"\n')
    c1_team(subs / "weakling", "c1", ias_profile(t) * 1.03)
    run_record(subs / "weakling", "c1", enforcement="rlimit (weak)")
    run_record(subs / "crashy", "c1", status="crashed", reason=LONG_REASON)
    c1_team(subs, "short", ias_profile(t[:200]), t=t[:200])
    c2_team(subs, "delta", track=True, track_bias_hz=0.3, shutter_hz=F_SH * 0.99)
    c2_team(subs, "echo", modes={"direct": 59.5, "shadow": 54.1})
    partial = c2_team(subs, "partial", track=True)
    (partial / "C2.csv").write_text("".join((partial / "C2.csv").read_text().splitlines(keepends=True)[:100]))
    (subs / "empty").mkdir()
    return subs, refs, contest


def overlong_lines(text: str, paths_under: Path, width: int = 120) -> list[str]:
    """The lines of ``text`` wider than ``width``, but for a path under ``paths_under`` that ends its line."""
    def fits(line):
        head, _, last = line.rpartition(" ")
        return len(line) <= width or (len(head) <= width and last.startswith(str(paths_under)))

    return [line for line in text.splitlines() if not fits(line)]
