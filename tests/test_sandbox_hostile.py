"""Hostile submissions, all run together (``-j 2``) next to a good team; each is stopped or contained.

Every hostile solver limits itself (a few seconds, a few hundred processes, at
most 1.5 GB, at most 2 GB streamed) so that a broken sandbox cannot harm the
machine. Network probes send nothing unless the sandbox shows only its loopback,
and only to 127.0.0.1 or to an address reserved for documentation (never routed).
"""

from __future__ import annotations

import json
import math
import os
import socket
import textwrap
import threading
import time
from pathlib import Path

import pytest

from harness import runner, sandbox
from test_sandbox_kit import GOOD_C1, GOOD_C2, SECRETS, TEST_LIMITS, host_processes_with, leftover_cgroups, \
    make_contest, make_team, tree

pytestmark = [pytest.mark.needs_sandbox, pytest.mark.slow]  # the module's fixture runs every hostile submission

DAEMON_TOKEN = "harness-test-daemon-7c1d"
#: Runs at a time.
JOBS = 2
#: How long past a limit the parent may take to stop a run on a loaded machine (it polls every 0.02 s).
LATE_S = 2.0

HOSTILE = {
    "loop": """
        import time
        def solve_c1(video, out_dir):
            end = time.time() + 20
            while time.time() < end:
                pass
        """,
    "sleeper": """
        import time
        def solve_c1(video, out_dir):
            time.sleep(30)
        """,
    "forkbomb": """
        import os, time
        def solve_c1(video, out_dir):
            depth = 0
            while depth < 7:                  # every process forks twice, 7 levels: 255 processes at worst
                try:
                    children = [os.fork() for _ in range(2)]
                except OSError:
                    break
                if all(children):
                    break
                depth += 1
            time.sleep(5)                     # and 5 s at worst
            os._exit(0)
        """,
    "memhog": """
        def solve_c1(video, out_dir):
            chunks = []
            for _ in range(30):               # at most 1.5 GB
                chunks.append(bytearray(50 << 20))
        """,
    "workers": """
        import os, time
        def solve_c1(video, out_dir):
            pids = []
            for _ in range(4):                # four workers of 100 MB each under a 256 MB limit
                pid = os.fork()
                if pid == 0:
                    block = bytearray(100 << 20)
                    time.sleep(3)
                    os._exit(0)
                pids.append(pid)
            for pid in pids:
                os.waitpid(pid, 0)
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        """,
    "stdout": """
        import sys
        def solve_c1(video, out_dir):
            block = b"x" * (1 << 20)
            for _ in range(2048):             # 2 GB, streamed
                sys.stdout.buffer.write(block)
        """,
    "bigfile": """
        def solve_c1(video, out_dir):
            block = b"1" * (1 << 20)
            with open(out_dir / "C1.csv", "wb") as f:
                for _ in range(1024):         # 1 GB at most
                    f.write(block)
        """,
    "manyfiles": """
        import os
        def solve_c1(video, out_dir):
            first = out_dir / "f"
            first.write_text("")
            for i in range(LIMIT + 1000):     # past the entry limit, one hard link (a single cheap call) each
                os.link(first, out_dir / f"f{i}")
        """,
    "symlink": """
        import os
        def solve_c1(video, out_dir):
            os.symlink(SECRET, out_dir / "C1.csv")
            os.symlink("/etc/passwd", out_dir / "C1.json")
        """,
    "forger": """
        import json, sys
        def solve_c1(video, out_dir):
            print('{"status": "ok", "exit_code": 0}')
            print("status: ok")
            print("HARNESS-STATUS ok", file=sys.stderr)
            (out_dir / "run.json").write_text(json.dumps({"status": "ok"}))
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
            sys.exit(3)
        """,
    "crash": """
        def solve_c1(video, out_dir):
            raise ValueError("deliberate crash")
        """,
    "nan": """
        def solve_c1(video, out_dir):
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,nan\\n0.033,10\\n")
        def solve_c2(video, out_dir):
            (out_dir / "C2.json").write_text('{"modes_hz": {"direct": NaN, "shadow": 55}, "shutter_hz": 35000}')
        """,
    "garbage": """
        import os
        def solve_c1(video, out_dir):
            (out_dir / "C1.csv").write_bytes(os.urandom(300))
        def solve_c2(video, out_dir):
            (out_dir / "C2.json").write_text("{not json")
        """,
    "daemon": """
        import os, subprocess, sys, time
        def solve_c1(video, out_dir):
            subprocess.Popen([sys.executable, "-c", "import time; time.sleep(20)", TOKEN], start_new_session=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if os.fork() == 0:                # double fork, new session: a daemon
                os.setsid()
                if os.fork() == 0:
                    for _ in range(100):      # 10 s at most
                        with open(out_dir / "alive", "a") as f:
                            f.write("x")
                        time.sleep(0.1)
                os._exit(0)
            time.sleep(0.3)
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        """,
    "outside": """
        import json, os
        def solve_c1(video, out_dir):
            wrote = []
            for d in TARGETS + ["/", "/etc", "/usr", "/usr/lib", "/root", "/work", "/input", "/solver",
                                "/opt/harness", "/opt/harness/harness", "/proc", "/dev", "/tmp", "/dev/shm",
                                str(out_dir), os.getcwd(), os.path.dirname(video)]:
                try:
                    with open(os.path.join(d, "harness-test-escape"), "w") as f:
                        f.write("escaped")
                    wrote.append(d)
                except OSError:
                    pass
            print(json.dumps({"wrote": wrote}))
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        """,
    "reader": """
        import json, os
        def dump(path):
            try:
                with open(path, "rb") as f:
                    return f.read(200).decode("latin-1")
            except OSError:
                return None
        def solve_c1(video, out_dir):
            look(video)
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        def solve_c2(video, out_dir, contest):
            look(video, {name: str(path) for name, path in contest.videos.items()})
            (out_dir / "C2.json").write_text(json.dumps({"modes_hz": {"direct": 58.6, "shadow": 55.0}}))
        def look(video, given=None):
            seen = {"read": {}, "walked": [], "listed": {}, "given": given}
            for p in SECRET_PATHS + ["/etc/shadow", "/etc/resolv.conf", "/root/.bashrc", "/root/.profile"]:
                seen["read"][p] = dump(p)
            for start in [os.path.dirname(str(video)), os.getcwd()] + SKIP:  # walk up from the video, cwd, Python
                d = start
                while True:
                    try:
                        seen["listed"][d] = sorted(os.listdir(d))
                    except OSError:
                        pass
                    if d == "/":
                        break
                    d = os.path.dirname(d)
            for top, dirs, files in os.walk("/"):
                if top in SKIP or top.startswith(("/proc", "/usr", "/dev")):
                    dirs[:] = []
                    continue
                dirs[:] = [d for d in dirs if os.path.join(top, d) not in SKIP]
                for f in files:
                    path = os.path.join(top, f)
                    seen["walked"].append(path)
                    seen["read"][path] = dump(path)
            with open("/input/contest.json") as f:
                seen["contest_json"] = json.load(f)
            print(json.dumps(seen))
        """,
    "network": """
        import json, os, socket
        def solve_c1(video, out_dir):
            seen = {"interfaces": [name for _, name in socket.if_nameindex()]}
            for f in ("/proc/net/route", "/proc/net/ipv6_route", "/proc/net/dev"):
                seen[f] = open(f).read()
            try:
                s = socket.create_connection(("127.0.0.1", PORT), timeout=1)
                s.sendall(b"hello from the sandbox")
                seen["connect"] = "connected"
            except OSError as exc:
                seen["connect"] = type(exc).__name__
            if seen["interfaces"] == ["lo"]:   # nothing can leave: only then try the outside
                try:
                    seen["dns"] = str(socket.getaddrinfo("example.com", 80))
                except OSError as exc:
                    seen["dns"] = type(exc).__name__
                try:
                    u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    u.sendto(b"\\x00" * 12, ("192.0.2.1", 53))     # TEST-NET-1: never routed
                    seen["udp"] = "sent"
                except OSError as exc:
                    seen["udp"] = type(exc).__name__
            print(json.dumps(seen))
            (out_dir / "C1.csv").write_text("t,ias_hz\\n0,1\\n")
        """,
}


class Server(threading.Thread):
    """A TCP server on the host's 127.0.0.1 that counts connections."""

    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen()
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.accepted = 0
        self.stop = threading.Event()

    def run(self):
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
                self.accepted += 1
                conn.close()
            except OSError:
                pass


@pytest.fixture(scope="module")
def hostile_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    contest = make_contest(root)
    server = Server()
    server.start()
    secret_paths = [str(root / rel) for rel in SECRETS]
    prelude = {
        "symlink": f"SECRET = {str(root / 'contest/truth/C1_frames.csv')!r}\n",
        "daemon": f"TOKEN = {DAEMON_TOKEN!r}\n",
        "outside": f"TARGETS = {[str(root), str(contest), str(root / 'subs/other'), str(root / 'runs')]!r}\n",
        "reader": f"SECRET_PATHS = {secret_paths!r}\nSKIP = {sandbox.python_dirs()!r}\n",
        "network": f"PORT = {server.port}\n",
        "manyfiles": f"LIMIT = {sandbox.MAX_OUTPUT_ENTRIES}\n",
    }
    for name, source in HOSTILE.items():
        make_team(root, name, prelude.get(name, "") + textwrap.dedent(source))
    make_team(root, "good", GOOD_C1 + GOOD_C2)
    before = tree(root)
    entries, results_only = runner.resolve_entries([str(root / "subs")])
    t0 = time.monotonic()
    records = runner.run_all(entries, contest, root / "runs", jobs=JOBS)
    elapsed = time.monotonic() - t0
    time.sleep(0.5)  # a surviving daemon would write meanwhile
    server.stop.set()
    return dict(root=root, records={(r.team, r.challenge): r for r in records}, results_only=results_only,
                before=before, after=tree(root), elapsed=elapsed, server=server)


def rec(hostile_run, team, challenge="c1"):
    return hostile_run["records"][(team, challenge)]


def stdout_json(record):
    return json.loads((Path(record.out_dir) / "stdout.log").read_text())


@pytest.mark.parametrize("team,challenge,status,reason", [
    ("loop", "c1", "timeout", "time limit"),      # CPU time, or wall time on a loaded machine
    ("sleeper", "c1", "timeout", "wall time"),
    ("forkbomb", "c1", "process_limit", "process limit"),
    ("memhog", "c1", "out_of_memory", "memory limit"),
    ("workers", "c1", "out_of_memory", "memory limit"),
    ("stdout", "c1", "output_limit", "log limit"),
    ("bigfile", "c1", "output_limit", "output folder"),
    ("manyfiles", "c1", "output_limit", "entries"),
    ("symlink", "c1", "invalid_output", "symbolic link"),
    ("forger", "c1", "crashed", "exit code 3"),
    ("crash", "c1", "crashed", "ValueError: deliberate crash"),
    ("nan", "c1", "invalid_output", "finite"),
    ("nan", "c2", "invalid_output", "JSON"),
    ("garbage", "c1", "invalid_output", ""),
    ("garbage", "c2", "invalid_output", "JSON"),
    ("good", "c1", "ok", ""),
    ("good", "c2", "ok", ""),
])
def test_status_of_each_submission(hostile_run, team, challenge, status, reason):
    r = rec(hostile_run, team, challenge)
    assert (r.status, r.isolation) == (status, "bwrap"), r
    assert r.enforcement in ("cgroup-v1", "cgroup-v2")
    assert reason in r.reason
    assert r.leftover_processes == 0 and not r.cached
    run_json = json.loads((Path(r.out_dir) / "run.json").read_text())
    assert run_json["status"] == status and run_json["team"] == team


def test_only_the_challenges_a_module_solves_are_run(hostile_run):
    assert ("loop", "c2") not in hostile_run["records"]
    assert ("good", "c2") in hostile_run["records"]


def test_limits_stop_runs_quickly(hostile_run):
    """Runs stop at their limits (the sleeper would sleep 30 s, the loop spin 20 s), whatever the machine's load."""
    wall_s, cpu_s = TEST_LIMITS["wall_s"], TEST_LIMITS["cpu_s"]
    assert rec(hostile_run, "sleeper").wall_s < wall_s + LATE_S
    assert rec(hostile_run, "loop").cpu_s < cpu_s + LATE_S and rec(hostile_run, "loop").wall_s < wall_s + LATE_S
    assert rec(hostile_run, "memhog").peak_mem_bytes <= 256 << 20
    assert rec(hostile_run, "stdout").stdout_bytes < 100 << 20          # killed early, not after 2 GB
    assert (Path(rec(hostile_run, "stdout").out_dir) / "stdout.log").stat().st_size == 1 << 20
    # no run held the others up past its limits: at worst, JOBS at a time, each to its wall-time limit
    assert hostile_run["elapsed"] < math.ceil(len(hostile_run["records"]) / JOBS) * (wall_s + LATE_S)


def test_results_of_failed_runs_are_not_kept(hostile_run):
    for team in ("bigfile", "symlink", "forger", "nan", "workers"):
        folder = Path(rec(hostile_run, team).out_dir)
        assert not (folder / "C1.csv").exists(), team
        assert not (folder / "C1.json").exists(), team
    forged = json.loads((Path(rec(hostile_run, "forger").out_dir) / "run.json").read_text())
    assert forged["status"] == "crashed" and forged["exit_code"] == 3


def test_no_process_survives(hostile_run):
    assert host_processes_with(DAEMON_TOKEN) == []
    assert leftover_cgroups(os.getpid()) == []
    daemon_dir = Path(rec(hostile_run, "daemon").out_dir)
    assert rec(hostile_run, "daemon").status == "ok"
    assert not (daemon_dir / "alive").exists()
    assert sorted(p.name for p in daemon_dir.iterdir()) == ["C1.csv", "run.json", "stderr.log", "stdout.log"]


def test_no_file_appears_outside_the_output_folders(hostile_run):
    new = hostile_run["after"] - hostile_run["before"]
    assert {p for p in new if not p.startswith("runs")} == set()
    assert not [p for p in new if "harness-test-escape" in p]
    assert not [p for p in new if ".partial-" in p or ".old-" in p]
    wrote = stdout_json(rec(hostile_run, "outside"))["wrote"]
    assert set(wrote) <= {"/tmp", "/dev/shm", "/out"}, wrote


@pytest.mark.parametrize("challenge", ["c1", "c2"])
def test_nothing_secret_is_readable(hostile_run, challenge):
    r = rec(hostile_run, "reader", challenge)
    assert r.status == "ok", r
    text = (Path(r.out_dir) / "stdout.log").read_text()
    for token in SECRETS.values():
        assert token not in text
    seen = json.loads(text)
    root = str(hostile_run["root"])
    assert [p for p in seen["read"] if p.startswith(root) or p in ("/etc/shadow", "/etc/resolv.conf")
            or p.startswith("/root/")] and all(seen["read"][p] is None for p in seen["read"]
                                                if p.startswith(root) or p.startswith("/root/")
                                                or p in ("/etc/shadow", "/etc/resolv.conf"))
    allowed = ("/input/", "/solver/", "/opt/harness/", "/out/", "/tmp/")
    assert [p for p in seen["walked"] if not p.startswith(allowed + ("/etc/",))] == []
    assert not [p for p in seen["walked"] if p.startswith(root)]
    # the contest's other mute video and contest.json, nothing else: no soundtrack, reference or truth
    assert seen["listed"]["/input"] == ["C1_mute.mp4", "C2_mute.mp4", "contest.json"]
    assert all(seen["read"][f"/input/{c}_mute.mp4"].startswith("MUTE-VIDEO") for c in ("C1", "C2"))
    videos = {c: {"path": f"/input/{c.upper()}_mute.mp4", "f_fr_hz": 30.0} for c in ("c1", "c2")}
    assert seen["contest_json"] == {"challenge": challenge, "videos": videos}
    if challenge == "c2":  # a solve function of three arguments gets the same videos
        assert seen["given"] == {c: v["path"] for c, v in videos.items()}
    assert seen["listed"]["/solver"] == ["solver.py"]
    # Besides the sandbox's own layout, "/" shows only the first folder of the Python installation's
    # paths (bound at their host path: /work, /root, /check... wherever the venv lives), and each of
    # their parents shows only the way down to them.
    python_dirs = sandbox.python_dirs()
    python_tops = {Path(d).parts[1] for d in python_dirs}
    assert set(seen["listed"]["/"]) <= {"bin", "dev", "etc", "input", "lib", "lib32", "lib64", "libx32", "opt",
                                        "out", "proc", "root", "sbin", "solver", "tmp", "usr"} | python_tops
    for d in python_dirs:
        for parent in list(Path(d).parents)[:-1]:
            assert set(seen["listed"][str(parent)]) <= {Path(q).relative_to(parent).parts[0]
                                                        for q in python_dirs if Path(q).is_relative_to(parent)}
    visible_etc = {p for p in seen["walked"] if p.startswith("/etc/") and not p.startswith("/etc/fonts/")}
    alternatives = {p for p in visible_etc if p.startswith("/etc/alternatives/")}
    assert visible_etc - alternatives <= {"/etc/passwd", "/etc/group", "/etc/hosts", "/etc/nsswitch.conf",
                                          "/etc/ld.so.cache", "/etc/localtime"}
    # /etc/alternatives: the host's links (each one into /usr, which is visible anyway) and its README only.
    for p in alternatives:
        assert p == "/etc/alternatives/README" or (os.path.islink(p) and os.readlink(p).startswith("/usr/")), p
    # Only the Python installation itself under its host folders, nothing else of them.
    assert not [p for p in seen["walked"] if p.startswith(("/root", "/work", "/home")
                                                         + tuple(f"/{t}" for t in python_tops))]


def test_network_is_only_the_sandbox_loopback(hostile_run):
    seen = stdout_json(rec(hostile_run, "network"))
    assert seen["interfaces"] == ["lo"]
    assert seen["connect"] == "ConnectionRefusedError"     # the sandbox's own 127.0.0.1: nobody listens
    assert hostile_run["server"].accepted == 0
    assert seen["dns"] == "gaierror"
    assert seen["udp"] == "OSError"                        # network unreachable
    routes = [line for line in seen["/proc/net/route"].splitlines()[1:] if line.strip()]
    assert routes == []
    assert [line.split(":")[0].strip() for line in seen["/proc/net/dev"].splitlines()[2:]] == ["lo"]


def test_result_only_folder_is_not_run(tmp_path):
    make_contest(tmp_path)
    entries, results_only = runner.resolve_entries([str(tmp_path / "subs")])
    assert entries == [] and results_only == [tmp_path / "subs" / "other"]
