"""The runner: caching, interruption, command-form and module-form solvers, --no-sandbox, the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import av
import numpy as np
import pytest
from harness_cli import run_harness

from harness import cgroups, runner, sandbox
from harness.sandbox import Limits
from test_sandbox_kit import GOOD_C1, GOOD_C2, host_processes_with, leftover_cgroups, make_contest, make_team

needs_bwrap = pytest.mark.needs_sandbox  # tests/conftest.py: fails if bubblewrap cannot run
REPO = Path(__file__).resolve().parents[1]


def harness_cli(*args, env=None):
    base = {"PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    # from "/": `python -m` puts the working directory first on sys.path
    return run_harness(*args, cwd="/", env={**base, **(env or {})}, timeout=120)


@needs_bwrap
def test_cache_hit_rerun_and_invalidation(tmp_path):
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "good", GOOD_C1 + GOOD_C2)
    entries, _ = runner.resolve_entries([str(team)])
    first = runner.run_all(entries, contest, tmp_path / "runs")
    assert [(r.challenge, r.status, r.cached) for r in first] == [("c1", "ok", False), ("c2", "ok", False)]
    again = runner.run_all(entries, contest, tmp_path / "runs")
    assert [r.cached for r in again] == [True, True]
    assert [r.cache_key for r in again] == [r.cache_key for r in first]
    forced = runner.run_all(entries, contest, tmp_path / "runs", rerun=True, challenges=["c1"])
    assert [(r.challenge, r.cached) for r in forced] == [("c1", False)]
    (team / "helper.txt").write_text("a new file of the submission")
    assert [r.cached for r in runner.run_all(entries, contest, tmp_path / "runs")] == [False, False]
    other = runner.run_all(entries, contest, tmp_path / "runs", limits=Limits(wall_s=5))
    assert [r.cached for r in other] == [False, False]


@needs_bwrap
def test_a_solve_function_of_three_gets_the_contest_and_one_of_two_still_runs(tmp_path):
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "both", """
        import json
        def solve_c1(video, out_dir, contest):
            print(json.dumps({"challenge": contest.challenge, "c2": str(contest.video("c2")),
                              "f_fr_hz": contest.f_fr_hz, "none": contest.video("c3")}))
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        def solve_c2(video, out_dir):
            (out_dir / "C2.json").write_text(json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}}))
        """)
    c1, c2 = runner.run_all(runner.resolve_entries([str(team)])[0], contest, tmp_path / "runs")
    assert (c1.status, c2.status) == ("ok", "ok"), (c1, c2)
    assert json.loads((Path(c1.out_dir) / "stdout.log").read_text()) == {
        "challenge": "c1", "c2": "/input/C2_mute.mp4", "f_fr_hz": {"c1": 30.0, "c2": 30.0}, "none": None}
    assert not (Path(c1.out_dir) / ".contest.json").exists()


def test_cache_key_covers_the_other_videos_a_run_sees(tmp_path):
    """A run sees the contest's other mute videos: changing one (or its published frame rate) runs it again."""
    contest = runner.load_contest(make_contest(tmp_path))
    (entry,), _ = runner.resolve_entries([str(make_team(tmp_path, "good", GOOD_C1))])
    video = contest.challenge("c1").mute_video

    def key():
        return runner.cache_key(entry, "c1", video, Limits(), True, runner.contest_videos(contest, "c1"))

    before = key()
    assert key() == before and runner.cache_key(entry, "c1", video, Limits(), True) != before
    other = contest.challenge("c2").mute_video
    other.write_bytes(other.read_bytes() + b"another C2 video")
    assert key() != before
    assert runner.contest_videos(contest, "c1").videos == {"c1": video.resolve(), "c2": other.resolve()}
    toml = contest.root / "contest.toml"  # a C2 given without a mute copy: its file may hold its soundtrack
    toml.write_text(toml.read_text().replace('mute_video = "videos/C2_mute.mp4"\n', ""))
    assert runner.contest_videos(runner.load_contest(contest.root), "c1").videos == {"c1": video.resolve()}


def test_cache_key_covers_the_harness_source(tmp_path, monkeypatch):
    """A change in any harness module (which solvers import) invalidates the cache, version unchanged."""
    import shutil

    import harness

    copy = tmp_path / "harness"
    shutil.copytree(Path(harness.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(harness, "__file__", str(copy / "__init__.py"))
    contest = make_contest(tmp_path)
    entries, _ = runner.resolve_entries([str(make_team(tmp_path, "good", GOOD_C1))])
    video = contest / "videos" / "C1_mute.mp4"
    before = runner.cache_key(entries[0], "c1", video, Limits(), True)
    assert runner.cache_key(entries[0], "c1", video, Limits(), True) == before
    changed = copy / "io" / "probing.py"
    changed.write_text(changed.read_text() + "\n# a change that solvers would see\n")
    assert runner.cache_key(entries[0], "c1", video, Limits(), True) != before


@needs_bwrap
def test_template_submission_runs_on_a_real_video(tmp_path):
    contest = make_contest(tmp_path, limits={"wall_s": 60, "memory_mb": 1024})
    for c in ("C1", "C2"):
        with av.open(str(contest / f"videos/{c}_mute.mp4"), "w") as out:
            s = out.add_stream("mpeg4", rate=30)
            s.width = s.height = 32
            s.pix_fmt = "yuv420p"
            for i in range(6):
                for p in s.encode(av.VideoFrame.from_ndarray(np.full((32, 32, 3), 40 * i, np.uint8), "rgb24")):
                    out.mux(p)
            for p in s.encode():
                out.mux(p)
    entries, _ = runner.resolve_entries([str(REPO / "submissions/_template")])
    records = runner.run_all(entries, contest, tmp_path / "runs", jobs=2)
    assert [(r.challenge, r.status) for r in records] == [("c1", "ok"), ("c2", "ok")], records
    rows = (Path(records[0].out_dir) / "C1.csv").read_text().splitlines()
    assert rows[0] == "t,ias_hz" and len(rows) == 7
    assert records[0].solver == "template" and records[0].method


@needs_bwrap
def test_command_form_submission(tmp_path):
    contest = make_contest(tmp_path)
    team = tmp_path / "subs" / "shell"
    team.mkdir(parents=True)
    (team / "solver.toml").write_text('command = ["./solve.sh"]\nchallenges = ["c1"]\nname = "Shell team"\n')
    (team / "solve.sh").write_text(textwrap.dedent("""\
        #!/bin/sh
        # --challenge c1 --video PATH --out DIR --contest-json FILE
        [ "$1" = --challenge ] && [ "$2" = c1 ] && [ -r "$4" ] && [ "$7" = --contest-json ] || exit 9
        cat "$8"
        printf 't,ias_hz\\n0,12\\n1,13\\n' > "$6/C1.csv"
        """))
    (team / "solve.sh").chmod(0o755)
    entries, _ = runner.resolve_entries([str(team)])
    assert entries[0].command == ("./solve.sh",) and entries[0].challenges == ("c1",)
    (record,) = runner.run_all(entries, contest, tmp_path / "runs")
    assert (record.status, record.solver) == ("ok", "Shell team"), record
    given = json.loads((Path(record.out_dir) / "stdout.log").read_text())
    assert given == {"challenge": "c1", "videos": {c: {"path": f"/input/{c.upper()}_mute.mp4", "f_fr_hz": 30.0}
                                                   for c in ("c1", "c2")}}


@needs_bwrap
def test_parallel_solver_with_multiprocessing_works(tmp_path):
    contest = make_contest(tmp_path, limits={"wall_s": 20, "memory_mb": 512, "processes": 64})
    team = make_team(tmp_path, "pool", """
        import multiprocessing as mp
        def square(x):
            return x * x
        def solve_c1(video, out_dir):
            with mp.Pool(2) as pool:
                values = pool.map(square, range(4))
            (out_dir / "C1.csv").write_text("t,ias_hz\\n" + "".join(f"{i},{v}\\n" for i, v in enumerate(values)))
        """)
    (record,) = runner.run_all(runner.resolve_entries([str(team)])[0], contest, tmp_path / "runs")
    assert record.status == "ok", (record, (Path(record.out_dir) / "stderr.log").read_text())


@needs_bwrap
def test_two_runs_into_one_folder_at_once_take_turns(tmp_path):
    # Two sweep cells of one contest run one entrant into one folder: neither may remove the other's staging
    # folder while it runs; the second finds the first's record and reuses it.
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "slow", """
        import time
        def solve_c1(video, out_dir):
            time.sleep(1.0)
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        """)
    (entry,), _ = runner.resolve_entries([str(team)])
    final, records = tmp_path / "runs" / "c1", []

    def run():
        records.append(runner.run_one(entry, "c1", contest / "videos/C1_mute.mp4", final, Limits(wall_s=60)))

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
        time.sleep(0.3)  # the second starts while the first's solver sleeps
    for t in threads:
        t.join()
    assert [(r.status, r.reason) for r in records] == [("ok", ""), ("ok", "")]
    assert sorted(r.cached for r in records) == [False, True]
    assert sorted(p.name for p in final.parent.iterdir()) == ["c1"]  # no lock, no staging folder left


@needs_bwrap
def test_cancelled_run_leaves_nothing(tmp_path):
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "slow", "import time\ndef solve_c1(video, out_dir):\n    time.sleep(30)\n")
    (entry,), _ = runner.resolve_entries([str(team)])
    final = tmp_path / "runs" / "c1"
    cancel = threading.Event()
    threading.Timer(0.5, cancel.set).start()
    with pytest.raises(KeyboardInterrupt):
        runner.run_one(entry, "c1", contest / "videos/C1_mute.mp4", final, Limits(wall_s=10), cancel=cancel)
    assert not (tmp_path / "runs").exists() or list((tmp_path / "runs").iterdir()) == []
    assert leftover_cgroups(os.getpid()) == []


@needs_bwrap
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_interrupted_command_leaves_no_half_result(tmp_path, sig):
    # the solver outlives any wait below: it is killed by the signal, never by its own end or the wall limit
    contest = make_contest(tmp_path, limits={"wall_s": 300})
    # unique to this run: a solver left over by another run (another checkout's suite) must not pass for ours
    token = f"harness-test-interrupt-{sig}-{os.getpid()}-{time.monotonic_ns()}"
    make_team(tmp_path, "slow", f"""
        import subprocess, sys, time
        def solve_c1(video, out_dir):
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")     # a result that must not be kept
            subprocess.Popen([sys.executable, "-c", "import time; time.sleep(300)", {token!r}])
            time.sleep(300)
        """)
    base = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, "-m", "harness", "run", str(tmp_path / "subs/slow"), "--contest",
                             str(contest), "--out", str(tmp_path / "runs"), "--challenge", "c1"], env=base,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120        # a loaded machine may take long to start the sandbox
    while not host_processes_with(token) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert host_processes_with(token), f"the solver did not start: {proc.poll()=}"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (-9 if sig == signal.SIGKILL else 130), err
    deadline = time.monotonic() + 30         # SIGKILL: bwrap's die-with-parent tears the sandbox down
    while host_processes_with(token) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert host_processes_with(token) == []
    deadline = time.monotonic() + 10
    while sig == signal.SIGKILL and leftover_cgroups(proc.pid) and time.monotonic() < deadline:
        for d in leftover_cgroups(proc.pid):          # a later run sweeps them (once empty and a minute old)
            cgroups._sweep_stale(d.parent, min_age_s=0)
        time.sleep(0.05)
    assert leftover_cgroups(proc.pid) == []
    team_dir = tmp_path / "runs/submissions/slow"
    assert not (team_dir / "c1").exists()
    if sig != signal.SIGKILL:                # a killed harness leaves its hidden staging folder, never read
        assert not team_dir.exists() or list(team_dir.iterdir()) == []


@pytest.mark.slow
def test_no_sandbox_runs_unconfined_but_limited(tmp_path):
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "good", GOOD_C1 + "import time\ndef solve_c2(video, out_dir):\n    time.sleep(30)\n")
    records = runner.run_all(runner.resolve_entries([str(team)])[0], contest, tmp_path / "runs", no_sandbox=True)
    assert [(r.challenge, r.status, r.isolation) for r in records] == [("c1", "ok", "none"), ("c2", "timeout", "none")]
    assert leftover_cgroups(os.getpid()) == []


@pytest.mark.slow
def test_sandbox_unavailable_is_refused_with_install_hint(tmp_path, monkeypatch):
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "good", GOOD_C1)
    monkeypatch.setattr(sandbox, "_probe", (False, "bubblewrap (bwrap) is not installed"))
    (record,) = runner.run_all(runner.resolve_entries([str(team)])[0], contest, tmp_path / "runs")
    assert record.status == "sandbox_unavailable" and "apt-get install bubblewrap" in record.reason
    assert not (tmp_path / "runs").exists()       # nothing written, nothing cached
    fake_path = tmp_path / "bin"                  # a PATH without bwrap
    fake_path.mkdir()
    p = harness_cli("run", str(team), "--contest", str(contest), "--out", str(tmp_path / "runs"),
                    env={"PATH": str(fake_path)})
    assert p.returncode == 2 and "apt-get install bubblewrap" in p.stderr and "--no-sandbox" in p.stderr
    assert not (tmp_path / "runs").exists()
    p = harness_cli("run", str(tmp_path / "subs/other"), "--contest", str(contest), env={"PATH": str(fake_path)})
    assert p.returncode == 0 and "results only" in p.stderr     # result-only folders do not need the sandbox
    p = harness_cli("run", str(team), "--contest", str(contest), "--out", str(tmp_path / "runs"), "--no-sandbox",
                    env={"PATH": str(fake_path)})
    assert p.returncode == 0 and "without isolation" in p.stderr and " ok " in p.stdout, p.stderr


@needs_bwrap
def test_run_cli_table_and_run_json(tmp_path):
    contest = make_contest(tmp_path)
    make_team(tmp_path, "good", GOOD_C1 + GOOD_C2)
    make_team(tmp_path, "crash", "def solve_c2(video, out_dir):\n    raise SystemExit(4)\n")
    p = harness_cli("run", str(tmp_path / "subs"), "--contest", str(contest), "--out", str(tmp_path / "runs"),
                    "-j", "2")
    assert p.returncode == 1, p.stderr                       # a run not ok: exit 1
    assert "results only" in p.stderr                        # subs/other holds results only
    assert "harness run: 1 of 3 runs not ok" in p.stderr
    lines = p.stdout.splitlines()
    assert any(line.split()[:3] == ["crash", "c2", "crashed"] for line in lines), p.stdout
    assert sum(line.split()[2:3] == ["ok"] for line in lines[2:]) == 2
    record = json.loads((tmp_path / "runs/submissions/good/c1/run.json").read_text())
    for key in ("team", "kind", "challenge", "status", "reason", "exit_code", "wall_s", "cpu_s", "peak_mem_bytes",
                "enforcement", "isolation", "out_dir", "cached", "limits", "cache_key", "harness_version"):
        assert key in record
    assert record["status"] == "ok" and record["cpu_s"] > 0 and record["peak_mem_bytes"] > 0


@pytest.mark.slow
@needs_bwrap
def test_solve_command_runs_a_baseline(tmp_path):
    pkg = tmp_path / "lib" / "solvers"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "_shared.py").write_text("VALUE = 10.5\n")
    (pkg / "constant.py").write_text(textwrap.dedent('''\
        """A fake baseline."""
        NAME = "Constant"
        METHOD = "a constant"
        PAPER_SECTION = "none"
        from solvers._shared import VALUE
        def solve_c1(video, out_dir):
            (out_dir / "C1.csv").write_text(f"t,ias_hz\\n0,{VALUE}\\n")
        '''))
    make_contest(tmp_path)
    env = {"PYTHONPATH": os.pathsep.join([str(tmp_path / "lib"), str(REPO)])}
    out = tmp_path / "result"
    p = harness_cli("solve", "constant", "--challenge", "c1", "--video", str(tmp_path / "contest/videos/C1_mute.mp4"),
                    "--out", str(out), env=env)
    assert p.returncode == 0, p.stderr + p.stdout
    assert (out / "C1.csv").read_text() == "t,ias_hz\n0,10.5\n"
    record = json.loads((out / "run.json").read_text())
    assert (record["kind"], record["solver"], record["status"], record["isolation"]) == \
           ("baseline", "Constant", "ok", "bwrap")
    p = harness_cli("solve", "constant", "--challenge", "c2", "--video", str(tmp_path / "contest/videos/C2_mute.mp4"),
                    "--out", str(out), env=env)
    assert p.returncode == 1 and "no solve_c2" in p.stdout
    p = harness_cli("solve", "nope", "--challenge", "c1", "--video", "x", "--out", str(out), env=env)
    assert p.returncode == 2 and "no baseline solver 'nope'" in p.stderr
    p = harness_cli("run", str(tmp_path / "lib/solvers"), "--contest", str(tmp_path / "contest"),
                    "--out", str(tmp_path / "runs"), env=env)
    assert p.returncode == 0 and "constant (baseline)" in p.stdout, p.stdout + p.stderr
    assert (tmp_path / "runs/baselines/constant/c1/C1.csv").is_file()


def test_run_with_a_missing_contest_video_is_a_one_line_error(tmp_path):
    (tmp_path / "contest.toml").write_text('[c1]\nvideo = "videos/C1.mp4"\nmute_video = "videos/C1_mute.mp4"\n'
                                           'f_fr_hz = 30.0\n')
    p = run_harness("run", "c1_best", "--contest", tmp_path, "--out", tmp_path / "runs")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "C1_mute.mp4" in p.stderr
    assert not (tmp_path / "runs").exists()


@needs_bwrap
def test_a_c2_json_without_shutter_hz_is_valid_output(tmp_path):
    contest = make_contest(tmp_path)
    write = "def solve_c2(video, out_dir):\n    (out_dir / 'C2.json').write_text({!r})\n"
    modes = '"modes_hz": {"direct": 58.6, "shadow": 55.0}'
    teams = {"absent": f"{{{modes}}}", "null": f'{{{modes}, "shutter_hz": null}}',
             "negative": f'{{{modes}, "shutter_hz": -1}}'}
    entries = [e for name, text in teams.items()
               for e in runner.resolve_entries([str(make_team(tmp_path, name, write.format(text)))])[0]]
    records = {r.team: r for r in runner.run_all(entries, contest, tmp_path / "runs")}
    assert records["absent"].status == records["null"].status == "ok", records
    assert records["negative"].status == "invalid_output"
    assert records["negative"].reason.startswith("C2.json: shutter_hz must be a positive finite number")


def test_sandbox_paths_in_a_reason_are_given_as_the_host_paths():
    mounts = [("/data/contest/videos/C2_mute.mp4", "/input/C2_mute.mp4"), ("/data/subs/team", "/solver"),
              ("/data/runs/submissions/team/c2", "/out")]
    text = ("exit code 1; last stderr line: harness.errors.HarnessError: /input/C2_mute.mp4: no beam found; "
            'File "/solver/solver.py", line 3; wrote /out/C2.json; /outside and /solvers stay')
    assert runner.host_paths(text, mounts) == (
        "exit code 1; last stderr line: harness.errors.HarnessError: /data/contest/videos/C2_mute.mp4: no beam found; "
        'File "/data/subs/team/solver.py", line 3; wrote /data/runs/submissions/team/c2/C2.json; /outside and '
        "/solvers stay")


@needs_bwrap
def test_a_crash_reason_is_kept_whole_with_host_paths(tmp_path):
    contest = make_contest(tmp_path)
    make_team(tmp_path, "verbose", "def solve_c2(video, out_dir):\n    raise RuntimeError(f'{video}: '"
              " + 'the beam could not be found in any frame, ' * 3 + 'ENDOFCAUSE')\n")
    p = harness_cli("run", str(tmp_path / "subs" / "verbose"), "--contest", str(contest),
                    "--out", str(tmp_path / "runs"))
    assert p.returncode == 1, p.stderr                       # the run crashed: not ok
    video = str(contest / "videos" / "C2_mute.mp4")
    record = json.loads((tmp_path / "runs/submissions/verbose/c2/run.json").read_text())
    assert record["status"] == "crashed" and "/input/" not in record["reason"]
    assert f"RuntimeError: {video}: the beam" in record["reason"] and "ENDOFCAUSE" in record["reason"]
    table = p.stdout.split("reason", 1)[1]
    assert "ENDOFCAUSE" in table and "stderr.log" in table         # wrapped, not cut
    assert max(map(len, p.stdout.splitlines())) < 160
