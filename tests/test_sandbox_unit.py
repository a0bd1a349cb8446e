"""Limits, the bwrap command line, cgroup enforcement and the rlimit fallback, output checks."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness import cgroups, sandbox, solver_api
from harness.errors import HarnessError
from harness.sandbox import MB, Limits, View

needs_bwrap = pytest.mark.needs_sandbox  # tests/conftest.py: fails if bubblewrap cannot run


def test_limits_from_contest_table():
    lim = Limits.from_table({"wall_s": 3, "memory_mb": 0.5, "processes": 10, "log_mb": 1})
    assert (lim.wall_s, lim.memory_bytes, lim.processes, lim.log_bytes) == (3.0, MB // 2, 10, MB)
    assert lim.cpu_s == Limits().cpu_s
    assert Limits.from_table(None) == Limits()
    with pytest.raises(HarnessError, match=r"\[limits\]\.memory: unknown key \(did you mean memory_mb\?\)"):
        Limits.from_table({"memory": 3})
    for bad in (0, -1, "3", True):
        with pytest.raises(HarnessError, match=r"\[limits\]\.wall_s: found .*, expected a number \(s\), x > 0"):
            Limits.from_table({"wall_s": bad})
    with pytest.raises(HarnessError, match=r"\[limits\]\.processes: found 2\.5 \(a number\), expected an integer"):
        Limits.from_table({"processes": 2.5})


@needs_bwrap
def test_bwrap_command_hides_the_host(tmp_path):
    view = View(ro=(("/some/video.mp4", "/input/video.mp4"),), rw=((str(tmp_path), "/out"),), cwd="/solver",
                env={"A": "1"})
    argv = sandbox.bwrap_argv(["prog"], view, Limits())
    for flag in ("--unshare-all", "--unshare-user", "--disable-userns", "--die-with-parent", "--clearenv",
                 "--new-session"):
        assert flag in argv
    assert "--share-net" not in argv
    binds = [(argv[i], argv[i + 1], argv[i + 2]) for i, a in enumerate(argv) if a in ("--bind", "--ro-bind")]
    writable = [(s, d) for kind, s, d in binds if kind == "--bind"]
    assert writable == [(str(tmp_path), "/out")]
    sources = {s for _, s, _ in binds}
    assert "/" not in sources and "/etc" not in sources and "/root" not in sources and "/work" not in sources
    assert str(Path.home()) not in sources
    assert argv[-1] == "prog" and argv[argv.index("--chdir") + 1] == "/solver"


def test_python_dirs_are_the_interpreter_only():
    dirs = sandbox.python_dirs()
    assert all(not d.startswith("/usr") for d in dirs)
    assert any(Path(sys.executable).resolve().is_relative_to(Path(d).resolve()) for d in dirs) or \
        Path(sys.executable).resolve().is_relative_to("/usr")
    assert "/" not in dirs and str(Path.home()) not in dirs


def _run(tmp_path, code, limits, **kw):
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    view = View(rw=((str(out), "/out"),), cwd="/tmp", env={"PATH": "/usr/bin:/bin"})
    return sandbox.execute([sys.executable, "-c", code], view, limits,
                           stdout_path=tmp_path / "o.log", stderr_path=tmp_path / "e.log", watch_dir=out, **kw)


@needs_bwrap
def test_enforcement_on_this_machine_is_a_cgroup(tmp_path):
    outcome = _run(tmp_path, "print('hi')", Limits(wall_s=10))
    assert outcome.verdict is None and outcome.exit_code == 0
    mounts = cgroups._mounts()
    if "memory" in mounts and "pids" in mounts:
        assert outcome.enforcement in ("cgroup-v1", "cgroup-v2")
    assert outcome.peak_mem_bytes > 0 and outcome.cpu_s > 0 and outcome.leftover_processes == 0
    assert (tmp_path / "o.log").read_text() == "hi\n"


@needs_bwrap
def test_cpu_time_limit_counts_the_whole_tree(tmp_path):
    code = ("import os, time\nfor _ in range(2):\n    os.fork()\nend = time.time() + 20\n"
            "while time.time() < end:\n    pass\n")              # four busy processes, 20 s at most
    outcome = _run(tmp_path, code, Limits(wall_s=30, cpu_s=0.6))
    assert (outcome.verdict, outcome.leftover_processes) == ("timeout", 0)
    assert "CPU time" in outcome.reason and 0.6 < outcome.cpu_s < 1.5


@needs_bwrap
def test_exit_code_and_signal_death(tmp_path):
    assert _run(tmp_path, "raise SystemExit(7)", Limits(wall_s=10)).exit_code == 7
    outcome = _run(tmp_path, "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)", Limits(wall_s=10))
    assert (outcome.verdict, outcome.exit_code) == (None, 128 + 11)


@needs_bwrap
def test_without_a_cgroup_runs_are_refused_or_weak(tmp_path):
    nothing = cgroups.CgroupHost()                  # no cgroup v2, no v1 controllers, no systemd
    outcome = _run(tmp_path, "print('hi')", Limits(wall_s=10), cgroups=nothing)
    assert (outcome.verdict, outcome.exit_code, outcome.enforcement) == ("sandbox_unavailable", None, "none")
    assert outcome.reason.startswith("no writable cgroup with memory and pids controllers (no cgroup v2; no cgroup "
                                     "v1 memory and pids controllers; no systemd); run as root")
    assert not (tmp_path / "o.log").exists()       # nothing was started
    outcome = _run(tmp_path, "x = bytearray(400 << 20)", Limits(wall_s=10, memory_bytes=200 * MB), cgroups=nothing,
                   allow_weak=True)
    assert outcome.enforcement == cgroups.WEAK and outcome.verdict is None and outcome.exit_code == 1
    assert outcome.enforcement_note == "no cgroup v2; no cgroup v1 memory and pids controllers; no systemd"
    assert "MemoryError" in (tmp_path / "e.log").read_text()
    outcome = _run(tmp_path, "import time; time.sleep(20)", Limits(wall_s=1), cgroups=nothing, allow_weak=True)
    assert outcome.verdict == "timeout" and outcome.cpu_s is not None


def _alternatives_tool() -> str | None:
    """A command of /usr/bin that is a link into /etc/alternatives on this machine (awk on Debian), if any."""
    for name in ("awk", "editor", "pager", "which", "nawk"):
        p = Path("/usr/bin") / name
        if p.is_symlink() and os.readlink(p).startswith("/etc/alternatives/") and p.resolve().is_file():
            return name
    return None


@needs_bwrap
def test_alternatives_tools_run_inside(tmp_path):
    tool = _alternatives_tool()
    if tool != "awk":
        pytest.skip("awk is not an /etc/alternatives link here")
    out = tmp_path / "out"
    out.mkdir()
    view = View(rw=((str(out), "/out"),), cwd="/tmp", env={"PATH": "/usr/bin:/bin"})
    outcome = sandbox.execute(["/bin/sh", "-c", "echo 3 4 | awk '{print $1 * $2}'"], view, Limits(wall_s=10),
                              stdout_path=tmp_path / "o.log", stderr_path=tmp_path / "e.log")
    assert (outcome.verdict, outcome.exit_code) == (None, 0), (tmp_path / "e.log").read_text()
    assert (tmp_path / "o.log").read_text() == "12\n"


def test_alternatives_are_bound_read_only():
    argv = sandbox.system_binds(1 << 20)
    i = argv.index("/etc/alternatives")
    assert argv[i - 1] == "--ro-bind-try" and argv[i + 1] == "/etc/alternatives"
    assert ("--bind", "/etc/alternatives") not in zip(argv, argv[1:])


@needs_bwrap
def test_sandbox_setup_failure_is_not_a_crash(tmp_path):
    view = View(ro=(("/nonexistent-harness-path", "/x"),), cwd="/", env={})
    outcome = sandbox.execute(["/usr/bin/true"], view, Limits(wall_s=5),
                              stdout_path=tmp_path / "o", stderr_path=tmp_path / "e")
    assert outcome.verdict == "sandbox_unavailable" and "nonexistent-harness-path" in outcome.reason


def test_check_c1_csv(tmp_path):
    """The runner's check is the scorer's (harness.submissions): same rules, same reasons."""
    p = tmp_path / "C1.csv"
    cases = {
        "t,ias_hz\n0,1\n0.5,2\n": None,
        " t , ias_hz \n0,-1\n1,-1\n": None,
        "time,ias\n0,1\n": "header is 'time,ias', expected 't,ias_hz'",
        "t,ias_hz\n": "no data rows",
        "t,ias_hz\n0,1\n": None,  # the format; how much of the video it covers is the scorer's to judge
        "t,ias_hz\n0,inf\n1,1\n": "row 2, column ias_hz: inf is not a finite number",
        "t,ias_hz\n0,1,2\n1,1\n": "row 2 has 3 fields, expected 2",
        "t,ias_hz\n1,1\n0,1\n": "times not increasing at row 3",
        "t,ias_hz\n0,abc\n1,1\n": "row 2, column ias_hz: 'abc' is not a number",
    }
    for text, why in cases.items():
        p.write_text(text)
        got = solver_api.check_results(tmp_path, "c1")
        assert (got is None) if why is None else (got.startswith("C1.csv: ") and why in got and "; " in got), \
            (text, got)


def test_check_c2_json(tmp_path):
    good = {"modes_hz": {"direct": 58.6, "shadow": 55.0}, "shutter_hz": 35100.0}
    for ok in (good, {"modes_hz": good["modes_hz"]}, {**good, "shutter_hz": None}):  # shutter_hz is optional
        (tmp_path / "C2.json").write_text(json.dumps(ok))
        assert solver_api.check_results(tmp_path, "c2") is None, ok
    for bad in ({"modes_hz": {"direct": 58.6}}, {"modes_hz": [1, 2], "shutter_hz": 1}, [1],
                {**good, "shutter_hz": -1}, {**good, "shutter_hz": True}, {**good, "shutter_hz": "fast"}):
        (tmp_path / "C2.json").write_text(json.dumps(bad))
        assert solver_api.check_results(tmp_path, "c2").startswith("C2.json: "), bad
    (tmp_path / "C2.json").write_text('{"modes_hz": {"direct": Infinity, "shadow": 1}, "shutter_hz": 1}')
    assert "modes_hz.direct must be a positive finite number" in solver_api.check_results(tmp_path, "c2")
    (tmp_path / "C2.json").write_text('{"modes_hz": ')
    assert "C2.json: not valid JSON" in solver_api.check_results(tmp_path, "c2")
    (tmp_path / "C2.json").write_bytes(b"\xff\xfe")
    assert "C2.json: not UTF-8 text" in solver_api.check_results(tmp_path, "c2")
    assert solver_api.check_results(tmp_path, "c1").startswith("C1.csv: not written; ")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True)), max_size=6))
def test_check_c1_accepts_exactly_finite_increasing_rows(tmp_path_factory, rows):
    folder = tmp_path_factory.mktemp("c1")
    (folder / "C1.csv").write_text("t,ias_hz\n" + "".join(f"{t!r},{v!r}\n" for t, v in rows))
    ts = [t for t, _ in rows]
    valid = len(rows) >= 1 and all(math.isfinite(x) and abs(x) <= 1e9 for row in rows for x in row) and \
        all(a < b for a, b in zip(ts, ts[1:]))
    assert (solver_api.check_results(folder, "c1") is None) == valid


def test_inspect_module_reads_without_running(tmp_path):
    p = tmp_path / "solver.py"
    p.write_text('import os\nos.system("touch /tmp/harness-test-should-not-run")\nNAME = "Mine"\n'
                 'METHOD = "edge   tracking"\ndef solve_c2(video, out_dir):\n    pass\n')
    info = solver_api.inspect_module(p)
    assert (info.name, info.method, info.challenges) == ("Mine", "edge tracking", ("c2",))
    assert not Path("/tmp/harness-test-should-not-run").exists()
    p.write_text("def broken(:\n")
    assert solver_api.inspect_module(p).challenges == ("c1", "c2")   # runs, and fails visibly


def test_the_poll_interval_grows_to_its_cap_and_stays_there_however_long_the_run():
    waits = [sandbox.poll_interval_s(k) for k in (0, 1, 5, 20, 2000, 10**6)]
    assert waits[0] == 0.001 and waits[1] == 0.0015 and waits[:3] == sorted(waits[:3])
    assert waits[3:] == [sandbox._POLL_S] * 3  # uncapped, 1.5 ** 2000 would overflow a float


def test_the_docs_status_table_is_the_enum():
    from harness.status import RunStatus, markdown_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "sandbox.md").read_text()
    assert markdown_table() in text
    assert [s for s in RunStatus if not s.cached] == ["sandbox_unavailable", "not_run"]
