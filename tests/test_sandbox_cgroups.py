"""Run cgroups the way the kernel delegates them (cgroup v2 on a fake tree), refusal without limits, systemd scopes.

The v2 cases run on the fake hierarchy of ``cgroup_fake.py``, which keeps the
no-internal-process rule (EBUSY) and delegation (EACCES); the real v1 path is
exercised by the other sandbox tests on hosts that have it.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import textwrap
from pathlib import Path

import pytest

from harness import cgroups, cli, runner, sandbox
from harness.cgroups import WEAK, Cgroup
from harness.sandbox import MB, Limits, View
from cgroup_fake import fake_host
from test_sandbox_kit import GOOD_C1, make_contest, make_team

needs_bwrap = pytest.mark.needs_sandbox  # tests/conftest.py: fails if bubblewrap cannot run

USER_SCOPE = "/user.slice/user-1000.slice/user@1000.service/app.slice/harness.scope"
LIMITS = Limits(memory_bytes=100 * MB, processes=7)
PID = os.getpid()


def written(host, name: str) -> list[Path]:
    """The cgroups whose file ``name`` the code tried to write, in order."""
    return [p.parent for p, _ in host.fs.writes if p.name == name]


def test_v2_the_harness_moves_into_a_leaf_and_runs_are_its_siblings(tmp_path):
    host = fake_host(tmp_path, USER_SCOPE, delegated=(USER_SCOPE,))
    own, fs = tmp_path / USER_SCOPE.lstrip("/"), host.fs
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "cgroup-v2", cg.why
    leaf = own / f"harness-{PID}-main"
    assert fs.procs(leaf) == [str(PID)] and fs.procs(own) == []
    assert (own / "cgroup.subtree_control").read_text().split() == ["memory", "pids"]
    d = cg.dirs["v2"]
    assert d.parent == own and re.fullmatch(rf"harness-{PID}-\d+", d.name)
    assert (d / "memory.max").read_text() == str(100 * MB) and (d / "pids.max").read_text() == "7"
    assert (d / "memory.swap.max").read_text() == "0"
    assert cg.command(["prog"]) == ["/bin/sh", "-c", cgroups._JOIN, "harness-join", str(d / "cgroup.procs"), "--",
                                    "prog"]
    assert not [p for p, _ in fs.writes if p.parent == tmp_path]        # the root: never written
    again = Cgroup.create(LIMITS, host)                                # a second run of the same process
    assert again.enforcement == "cgroup-v2" and again.dirs["v2"].parent == own and again.dirs["v2"] != d
    assert written(host, "cgroup.procs") == [leaf] and written(host, "cgroup.subtree_control") == [own]
    (d / "cpu.stat").write_text("usage_usec 1500000\nuser_usec 1000000\n")
    (d / "memory.peak").write_text("12345\n")
    (d / "memory.events").write_text("low 0\nhigh 0\nmax 3\noom 1\noom_kill 1\n")
    (d / "pids.events").write_text("max 2\n")
    assert (cg.cpu_s(), cg.peak_mem_bytes(), cg.oom_kills(), cg.fork_refusals(), cg.pids()) == (1.5, 12345, 1, 2, set())
    for c in (cg, again):
        assert c.kill_all() == 0
        c.destroy()
    assert sorted(p.name for p in own.iterdir() if p.is_dir()) == [leaf.name]  # the harness still lives in its leaf


def test_v2_other_processes_in_the_own_cgroup_refuse_the_run_and_change_nothing(tmp_path):
    host = fake_host(tmp_path, USER_SCOPE, delegated=(USER_SCOPE,), own_procs=(PID, 999999))
    own = tmp_path / USER_SCOPE.lstrip("/")
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "refused" and cg.dirs == {}
    assert f"own cgroup {USER_SCOPE} holds other processes (999999, {PID})" in cg.why
    assert sorted(host.fs.procs(own)) == sorted([str(PID), "999999"])  # moved back
    assert [p for p in own.iterdir() if p.is_dir()] == []               # and its leaf removed


def test_v2_a_harness_already_in_a_leaf_uses_the_leaf_parent(tmp_path):
    """Started by a harness that moved itself (its leaf ``harness-<other pid>-main``): no process is moved."""
    started_in = f"{USER_SCOPE}/harness-12345-main"
    host = fake_host(tmp_path, started_in, delegated=(USER_SCOPE,))
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "cgroup-v2", cg.why
    assert cg.dirs["v2"].parent == tmp_path / USER_SCOPE.lstrip("/")
    assert written(host, "cgroup.procs") == [] and written(host, "cgroup.subtree_control") == []
    assert host.fs.procs(tmp_path / started_in.lstrip("/")) == [str(PID)]
    cg.destroy()


def test_v2_the_root_subtree_control_is_never_written(tmp_path):
    host = fake_host(tmp_path / "a", "/", delegated=("/",))           # even where it could
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "refused" and "own cgroup is the root, whose subtree_control the harness never" in cg.why
    assert host.fs.writes == []
    host = fake_host(tmp_path / "b", "/", delegated=("/",), root_enabled="memory pids")  # enabled by the admin
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "cgroup-v2" and cg.dirs["v2"].parent == tmp_path / "b"
    assert {p.parent for p, _ in host.fs.writes} == {cg.dirs["v2"]}
    cg.destroy()


def test_v2_not_writable_without_systemd_is_refused_unless_weak_limits_are_allowed(tmp_path):
    host = fake_host(tmp_path, USER_SCOPE)
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "refused"
    assert cg.why == (f"no writable cgroup with memory and pids controllers (cgroup v2 at {tmp_path}: own cgroup "
                      f"{USER_SCOPE} not writable (Permission denied); no cgroup v1 memory and pids controllers; "
                      f"no systemd); {cgroups.CGROUP_HINT}")
    assert "systemd-run --user --scope -p Delegate=yes" in cg.why and "--allow-weak-limits" in cg.why
    weak = Cgroup.create(LIMITS, host, allow_weak=True)
    assert weak.enforcement == WEAK and "not writable" in weak.why and weak.dirs == {}
    assert "--as=104857600" in sandbox._rlimit_args(LIMITS, weak.enforcement)
    assert not any(a.startswith("--as") for a in sandbox._rlimit_args(LIMITS, "cgroup-v2"))


def test_no_v2_controllers_and_no_v1_is_refused(tmp_path):
    (tmp_path / "cgroup.controllers").write_text("hugetlb\n")
    cg = Cgroup.create(Limits(), cgroups.CgroupHost(v2=tmp_path))
    assert cg.enforcement == "refused" and cg.why.startswith(
        f"no writable cgroup with memory and pids controllers (cgroup v2 at {tmp_path}: no memory and pids "
        "controllers; no cgroup v1 memory and pids controllers; no systemd); run as root")


# ------------------------------------------------------------------------------------- through the commands


@pytest.fixture
def refusing_host(tmp_path, monkeypatch):
    """This machine as a v2-only host whose cgroups the harness may not write, without systemd."""
    host = fake_host(tmp_path / "cgroup", USER_SCOPE)
    monkeypatch.setattr(cgroups.CgroupHost, "detect", classmethod(lambda cls: host))
    return host


@needs_bwrap
def test_harness_run_refuses_without_cgroups_and_labels_weak_runs(tmp_path, refusing_host, capsys):
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "good", GOOD_C1)
    runs = tmp_path / "runs"
    argv = ["run", str(team), "--contest", str(contest), "--out", str(runs)]
    assert cli.main(argv) == 1                                          # a run refused is a run not ok
    out = capsys.readouterr().out
    assert "sandbox_unavailable" in out and "no writable cgroup" in out and "--allow-weak-limits" in out
    assert not (runs / "submissions/good/c1/run.json").exists()     # refused: nothing written, nothing cached
    assert cli.main([*argv, "--allow-weak-limits"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("good"))
    assert row.split()[2] == "ok" and "rlimit (weak)" in row, out
    record = json.loads((runs / "submissions/good/c1/run.json").read_text())
    assert (record["status"], record["enforcement"]) == ("ok", WEAK) and "not writable" in record["enforcement_note"]
    assert cli.main(argv) == 1                                          # the weak run is not reused without the flag
    assert "sandbox_unavailable" in capsys.readouterr().out
    assert json.loads((runs / "submissions/good/c1/run.json").read_text()) == record   # and it is kept
    assert cli.main([*argv, "--allow-weak-limits"]) == 0                # with it, it is
    assert re.search(r"good +c1 +ok .*rlimit \(weak\) +yes", capsys.readouterr().out)
    assert cli.main([*argv, "--no-sandbox"]) == 1                       # unconfined: the same rule for limits
    assert "sandbox_unavailable" in capsys.readouterr().out


@needs_bwrap
def test_harness_solve_refuses_without_cgroups_and_labels_weak_runs(tmp_path, refusing_host, capsys, monkeypatch):
    pkg = tmp_path / "lib" / "solvers"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "constant.py").write_text(textwrap.dedent('''\
        NAME = "Constant"
        def solve_c1(video, out_dir):
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,10.5\\n")
        '''))
    monkeypatch.setattr(runner, "solvers_dir", lambda: pkg)
    video = make_contest(tmp_path) / "videos/C1_mute.mp4"
    argv = ["solve", "constant", "--challenge", "c1", "--video", str(video), "--out", str(tmp_path / "out")]
    assert cli.main(argv) == 1
    assert "sandbox_unavailable" in capsys.readouterr().out and not (tmp_path / "out/run.json").exists()
    assert cli.main([*argv, "--allow-weak-limits"]) == 0, capsys.readouterr()
    assert "rlimit (weak)" in capsys.readouterr().out
    record = json.loads((tmp_path / "out/run.json").read_text())
    assert (record["status"], record["enforcement"], record["isolation"]) == ("ok", WEAK, "bwrap")


# --------------------------------------------------------------------------------------------------- systemd


def test_which_systemd_manager_starts_the_scopes(tmp_path):
    exe = "/usr/bin/systemd-run"
    assert cgroups.systemd_manager(None, True, 0, {}) == (None, False)
    assert cgroups.systemd_manager(exe, False, 0, {}) == (None, False)          # systemd is not the init
    assert cgroups.systemd_manager(exe, True, 0, {}) == (exe, False)            # root: the system manager
    (tmp_path / "bus").touch()
    assert cgroups.systemd_manager(exe, True, 1000, {"XDG_RUNTIME_DIR": str(tmp_path)}) == (exe, True)
    assert cgroups.systemd_manager(exe, True, 1000, {"DBUS_SESSION_BUS_ADDRESS": "unix:path=/x"}) == (exe, True)
    assert cgroups.systemd_manager(exe, True, 1000, {"XDG_RUNTIME_DIR": str(tmp_path / "none")}) == (None, False)


def test_a_non_writable_cgroup_with_systemd_runs_in_a_scope(tmp_path):
    host = fake_host(tmp_path, USER_SCOPE, systemd_run="/usr/bin/systemd-run", systemd_user=True)
    cg = Cgroup.create(LIMITS, host)
    assert cg.enforcement == "cgroup-v2" and cg.dirs == {}, cg.why
    unit = re.search(rf"--unit=(harness-{PID}-\d+\.scope)", " ".join(cg.scope)).group(1)
    assert cg.scope[:cg.scope.index("--") + 1] == [
        "/usr/bin/systemd-run", "--user", "--scope", "--quiet", "--collect", f"--unit={unit}",
        "-p", "Delegate=yes", "-p", f"MemoryMax={100 * MB}", "-p", "MemorySwapMax=0", "-p", "TasksMax=7", "--"]
    assert cg.command(["prog"])[-1] == "prog" and not cg.locate()
    cg.destroy()
    root_host = fake_host(tmp_path / "root", USER_SCOPE, systemd_run="/usr/bin/systemd-run")
    as_root = Cgroup.create(LIMITS, root_host)
    assert as_root.scope[1:3] == ["--scope", "--quiet"]                        # root: no --user
    as_root.destroy()


def _fake_systemd_run(tmp_path: Path) -> Path:
    """A ``systemd-run`` that logs its arguments and runs the command after ``--`` in place (no scope)."""
    exe = tmp_path / "bin/systemd-run"
    exe.parent.mkdir()
    exe.write_text(f'#!/bin/sh\necho "$@" > {tmp_path}/systemd-run.args\n'
                   'while [ "$1" != -- ]; do shift; done; shift; exec "$@"\n')
    exe.chmod(0o755)
    return exe


@needs_bwrap
def test_a_run_in_a_scope_checks_its_limits_and_reads_its_counters(tmp_path):
    """The command in the scope says where it is and refuses to start if systemd left memory or pids unlimited.

    A fake ``systemd-run`` starts no scope, so the command's cgroup is this
    test's own; the fake tree holds that path with the limits systemd would have written.
    """
    root = tmp_path / "cgroup"
    host = fake_host(root, USER_SCOPE, systemd_run=str(_fake_systemd_run(tmp_path)))
    real_own = next(line[3:] for line in Path("/proc/self/cgroup").read_text().splitlines() if line.startswith("0::"))
    scope = root / real_own.lstrip("/")
    scope.mkdir(parents=True, exist_ok=True)
    (scope / "cpu.stat").write_text("usage_usec 1234\n")
    (scope / "pids.max").write_text("7\n")
    out = tmp_path / "out"
    out.mkdir()

    def run(memory_max: str):
        (scope / "memory.max").write_text(f"{memory_max}\n")
        return sandbox.execute(["/usr/bin/true"], View(rw=((str(out), "/out"),)), LIMITS, stdout_path=tmp_path / "o",
                               stderr_path=tmp_path / "e", cgroups=host)
    outcome = run(str(100 * MB))
    assert (outcome.verdict, outcome.exit_code, outcome.enforcement) == (None, 0, "cgroup-v2"), outcome
    assert outcome.cpu_s == 0.0012                        # read from the scope's cpu.stat: the scope was located
    assert f"MemoryMax={100 * MB}" in (tmp_path / "systemd-run.args").read_text()
    outcome = run("max")                                  # a manager without the memory controller ignores MemoryMax
    assert outcome.verdict == "sandbox_unavailable" and "systemd did not limit memory and pids" in outcome.reason
    assert scope.is_dir() and not list(Path(tempfile.gettempdir()).glob(f"harness-{PID}-*.scope-path"))


# ---------------------------------------------------------------------------------------------- bubblewrap


def test_a_too_old_bubblewrap_is_refused_with_the_version_needed(tmp_path, monkeypatch):
    fake = tmp_path / "bin" / "bwrap"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho bubblewrap 0.6.1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(fake.parent))
    monkeypatch.setattr(sandbox, "_probe", None)
    ok, why = sandbox.bwrap_status()
    assert not ok and why == (f"bubblewrap 0.6.1 ({fake}) is too old: the sandbox needs 0.8 or later "
                              "(--disable-userns, --json-status-fd, --size)")
    contest = make_contest(tmp_path)
    team = make_team(tmp_path, "good", GOOD_C1)
    (record,) = runner.run_all(runner.resolve_entries([str(team)])[0], contest, tmp_path / "runs")
    assert record.status == "sandbox_unavailable" and "0.8 or later" in record.reason


@needs_bwrap
def test_the_bubblewrap_that_runs_here_is_recent_enough():
    version = sandbox.bwrap_version(sandbox.bwrap_path())
    assert version is not None and version >= sandbox.BWRAP_MIN_VERSION


def test_a_weak_run_is_labelled_in_the_leaderboard_and_scores_json(tmp_path, capsys):
    from scoring_world import frame_times, ias_profile, make_references, write_csv
    refs = make_references(tmp_path / "refs")
    t = frame_times(300)
    for team, enforcement in (("weak", WEAK), ("strong", "cgroup-v1")):
        write_csv(tmp_path / f"runs/submissions/{team}/c1/C1.csv", "t,ias_hz", [t, ias_profile(t)])
        (tmp_path / f"runs/submissions/{team}/c1/run.json").write_text(json.dumps(
            {"team": team, "kind": "submission", "challenge": "c1", "status": "ok", "reason": "", "wall_s": 1.5,
             "peak_mem_bytes": 3 << 20, "enforcement": enforcement}))
    assert cli.main(["score", str(tmp_path / "runs/submissions"), "--references", str(refs),
                     "--out", str(tmp_path / "results"), "--no-report"]) == 0
    rows = {line.split("|")[2].strip(): line for line in (tmp_path / "results/leaderboard.md").read_text().splitlines()
            if line.startswith("| 1 ") or line.startswith("| 2 ")}
    assert "1.5 s, 3 MiB, rlimit (weak)" in rows["weak"] and "weak" not in rows["strong"].split("|", 3)[3]
    records = {r["team"]: r for r in json.loads((tmp_path / "results/scores.json").read_text())["records"]}
    assert records["weak"]["info"]["runs"]["c1"]["enforcement"] == WEAK
    assert records["strong"]["info"]["runs"]["c1"]["enforcement"] == "cgroup-v1"
    assert "rlimit (weak)" in capsys.readouterr().out
