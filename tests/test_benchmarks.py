"""The benchmarks run end to end and print what their issues ask for.

Figures themselves are measured on an idle machine and kept in docs/benchmarks.md (no test asserts a time:
it would depend on the machine's load); this only guards the scripts against rot. The solver benchmark, on the
tiny contest's folder (``--contest``): both rates, their ratio and the peak memory for every baseline solver, and errors
against the truth. The sandbox benchmark: the overhead of each of its commands.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_solver_benchmark_prints_rates_ratios_memory_and_errors(tiny_contest):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "solvers.py"), "--contest", str(tiny_contest)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    number = r"\d+\.\d+"
    assert re.search(rf"^decode \(gray\)\s+{number}\s+{number}\s+1\.00\s", out, re.M)
    for solver in ("c1_frame_to_frame", "c1_recursive", "c1_single_frame", "c1_best"):
        row = re.search(rf"^{solver}\s+({number})\s+({number})\s+({number})\s+{number}\s+{number}\s+({number})"
                        rf"\s+{number}\s+(\S+)\s+f_sh=", out, re.M)
        assert row, (solver, out)
        assert 0 < float(row[3]) < 10 and float(row[4]) > 10      # ratio, peak MB
        assert float(row[5]) < 2.0                                  # E in %, the loosest bound
    ratio = re.search(rf"^ratio\s+({number}) wall, ({number}) CPU", out, re.M)
    assert ratio and 0 < float(ratio[1]) < 10
    for view in ("direct", "shadow"):
        err = re.search(rf"^{view}\s+mode\s+{number} Hz, error ([+-]{number}) Hz", out, re.M)
        assert err and abs(float(err[1])) < 0.2, out
    assert re.search(rf"^f_sh\s+{number} Hz \(true {number}\), error [+-]{number} %", out, re.M)
    assert re.search(r"peak RSS \d+ MB\)\n", out)


def test_solver_benchmark_on_a_folder_without_a_contest_is_one_line_and_exit_2(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "solvers.py"), "--contest", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and f"{tmp_path}: no contest.toml here" in proc.stderr, proc.stderr


@pytest.mark.slow
def test_solver_benchmark_synthesises_its_video_when_given_no_contest(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "solvers_c1.py"), "--preset", "tiny",
                           "--duration-s", "2", "--solver", "c1_best", "--work", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert list(tmp_path.rglob("*.mp4")), sorted(tmp_path.rglob("*"))  # the video it made, kept in --work
    number = r"\d+\.\d+"
    row = re.search(rf"^c1_best(\s+{number}){{7}}\s+(\S+)\s+f_sh=", proc.stdout, re.M)
    assert row and float(row[2]) < 2.0, proc.stdout                 # E in %, against the synthesised truth


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_sandbox_benchmark_prints_the_overhead_of_each_command():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sandbox.py"), "--repeat", "2"],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    number = r"\d+\.\d{3}"
    assert re.search(r"^sandbox overhead, 2 runs each \(seconds; enforcement: (cgroup-v1|cgroup-v2|rlimit)\)$",
                     proc.stdout, re.M), proc.stdout
    for name in ("true", "python -c pass", "trivial solver (whole run)"):
        assert re.search(rf"^\| {re.escape(name)} \| {number} \| {number} \| {number} \| [+-]{number} \|$",
                         proc.stdout, re.M), (name, proc.stdout)


@pytest.mark.slow
def test_c2_camera_benchmark_prints_times_ratios_and_both_results(synthetic_contest, tmp_path):
    contest = synthetic_contest("readout70-tiny")
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "solvers_c2_camera.py"), "--contest",
                           str(contest), "--repeat", "1", "--work", str(tmp_path)], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    out, number = proc.stdout, r"\d+\.\d+"
    for kind in ("decode_c2", "decode_c1", "c2_alone", "c2_with_c1", "camera", "decode both"):
        assert re.search(rf"^{kind}\s+{number}\s+{number}\s+{number}$", out, re.M), (kind, out)
    assert re.search(rf"^with / without C1\s+{number} wall, {number} CPU$", out, re.M)
    assert re.search(r"^c2_alone .*\{\+1, 1\}.*source c2, warning yes$", out, re.M), out
    assert re.search(r"^c2_with_c1 .*direct 58\.\d+ \([+-]0\.0\d+\) Hz \{-1, 2\}.*source c1, warning no$", out, re.M)


def test_score_benchmark_times_the_bootstrap_alone_with_its_ratio(capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_score", ROOT / "benchmarks" / "score.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bench.time_bootstrap(5, samples=50, n_frames=300)
    out = capsys.readouterr().out
    assert re.search(r"^bootstrap alone: 5 teams x 50 resamples x 300 frames \(block 30 frames", out, re.M), out
    assert re.search(r"ratio \d+\.\d+x", out) and re.search(r"target < 5 s\): (OK|TOO SLOW)", out)


def test_ripple_test_benchmark_prints_both_rates_by_mark_count():
    p = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "ripple_test.py"), "--tapes", "100", "--marks", "24"],
                       capture_output=True, text=True, check=True)
    assert re.search(r"^ripple test at p = 0\.01: 100 tapes a count without ripple, 20 with a 1 % ripple$", p.stdout,
                     re.M), p.stdout
    assert re.search(r"^ +24 +16\.68 +\d+\.\d\d% +\d+\.\d\d% +\d+\.\d\d% +\d+\.\d\d%$", p.stdout, re.M), p.stdout
