"""harness sweep: its spec, grid, breaking points and tables (quick), and real sweeps on Dask (slow): a local
cluster, a worker killed with SIGKILL, Ctrl-C and --resume, a real ``dask scheduler`` and ``dask worker``."""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import psutil
import pytest
from harness_cli import run_harness

from harness.errors import HarnessError
from harness.sweep import cells, decode_only, engine, outputs, report, spec
from harness.synth import c1 as synth_c1
from harness.synth import contest as synth

#: Every test sweep: tiny C1 videos of 3 s (a still start and a ramp), so a cell costs a few seconds.
BASE = 'name = "t"\npreset = "tiny"\nchallenges = ["c1"]\nduration_s = 3.0\n'

CRASHING_TEAM = '''import os

NAME = "crasher"

def solve_c1(video, out_dir):
    raise RuntimeError(f"this team always crashes (threads {os.environ.get('HARNESS_THREADS')})")
'''


def write_spec(folder: Path, body: str, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(BASE + body)
    return path


def parsed(body: str, tmp_path: Path) -> spec.Spec:
    return spec.load(write_spec(tmp_path, body))


# ------------------------------------------------------------------------------------------ quick


def test_axis_values_from_a_table_are_linear_or_geometric():
    assert spec.axis_values("a", {"from": 1, "to": 3, "steps": 3}, "x") == ((1.0, 2.0, 3.0), False)
    values, log = spec.axis_values("a", {"from": 1, "to": 100, "steps": 3, "log": True}, "x")
    assert log and values == pytest.approx((1.0, 10.0, 100.0))
    assert spec.axis_values("a", [5, 2], "x") == ((5, 2), False)
    for bad in ({"from": 0, "to": 1, "steps": 3, "log": True}, {"from": 1, "to": 2}, {"from": 1, "to": 2, "steps": 0},
                "3", []):
        with pytest.raises(HarnessError):
            spec.axis_values("a", bad, "x")


def test_a_spec_names_knobs_challenges_and_entrants(tmp_path):
    s = parsed('seeds = 2\nentrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2, 8]\n'
               '"c1.video_crf" = {from = 18, to = 19, steps = 4}\n', tmp_path)
    assert [a.label for a in s.axes] == ["noise_std_dn", "c1.video_crf"]
    assert s.axes[1].values == (18, 19)  # an integer knob: rounded, duplicates dropped
    ids = [c.cell_id for c in cells.cells_of(s)]
    assert len(ids) == 2 * 2 * 2 == len(set(ids))
    assert ids == [c.cell_id for c in cells.cells_of(parsed('seeds = 2\nentrants = ["c1_best"]\n[axes]\n'
                                                            'noise_std_dn = [2, 8]\n"c1.video_crf" = [18, 19]\n',
                                                            tmp_path))]
    each = parsed('grid = "each"\nentrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2, 8]\nvideo_crf = [18, 30]\n',
                  tmp_path)
    assert [c.point for c in cells.cells_of(each)] == [{"noise_std_dn": 2.0}, {"noise_std_dn": 8.0},
                                                       {"video_crf": 18}, {"video_crf": 30}]
    for body, what in (('entrants = ["c1_best"]\n[axes]\nno_such_knob = [1]\n', "no_such_knob"),
                       ('entrants = ["nobody"]\n', "nobody"), ('entrants = ["c1_best"]\ncolour = 1\n', "colour"),
                       ('entrants = ["c1_best"]\n[axes]\n"c2.noise_std_dn" = [1]\n', "c2")):
        with pytest.raises(HarnessError, match=what):
            parsed(body, tmp_path)


def test_the_challenges_default_to_those_an_entrant_solves_and_one_nobody_solves_is_refused(tmp_path):
    """A challenge no entrant solves would be cells synthesised and timed for no row; an entrant that solves none
    of the spec's challenges, an entrant with no row."""
    team = tmp_path / "crasher"
    team.mkdir()
    (team / "solver.py").write_text(CRASHING_TEAM)  # solve_c1 only

    def parse(body):
        return spec.parse(tomllib.loads(body), "s.toml", tmp_path)

    assert parse('entrants = ["c2_unfold"]\n').challenges == ("c2",)
    assert parse('entrants = ["crasher"]\n').challenges == ("c1",)
    both = parse('entrants = ["crasher", "c2_unfold", "c1_best"]\n')
    assert both.challenges == ("c1", "c2") and both.entrants == (str(team), "c2_unfold", "c1_best")
    assert len(cells.cells_of(parse('entrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2, 8]\n'))) == 2
    with pytest.raises(HarnessError, match="no entrant solves challenge 'c2'") as err:
        parse('challenges = ["c1", "c2"]\nentrants = ["crasher", "c1_best"]\n')
    assert "\n" not in err.value.one_line() and "s.toml" in err.value.one_line()
    with pytest.raises(HarnessError, match="entrant 'c2_unfold' solves none of the spec's challenges"):
        parse('challenges = ["c1"]\nentrants = ["c1_best", "c2_unfold"]\n')


def test_the_robustness_preset_parses_and_every_baseline_is_an_entrant():
    s = spec.preset("robustness")
    from harness import runner

    assert set(s.entrants) == set(runner.baseline_names())
    assert len(cells.cells_of(s)) <= 40


def test_with_knobs_sets_fields_keeps_the_scan_fraction_and_refuses_unknown_knobs():
    base = synth_c1.params_for("tiny")
    p = synth.with_knobs(base, {"f_fr_hz": 24, "video_crf": 30.0})
    assert p.f_fr_hz == 24.0 and p.video_crf == 30 and isinstance(p.video_crf, int)
    assert p.width_px / p.f_sh_hz * p.f_fr_hz == pytest.approx(base.width_px / base.f_sh_hz * base.f_fr_hz)
    with pytest.raises(HarnessError, match="nope"):
        synth.with_knobs(base, {"nope": 1})
    with pytest.raises(ValueError):
        synth.with_knobs(base, {"n_blades": 0})
    import dataclasses

    assert synth.params_from_dict("c1", json.loads(json.dumps(dataclasses.asdict(p)))) == p


def test_metric_columns_keep_the_unit_last():
    assert outputs.metric_column("e", "truth") == "e_vs_truth"
    assert outputs.metric_column("rms_hz", "reference") == "rms_vs_reference_hz"
    assert outputs.metric_column("direct_err_hz", "truth") == "direct_err_vs_truth_hz"


def test_breaking_point_is_interpolated_in_log_badness():
    assert report.breaking_point([1, 2, 4], [0.1, 0.2, 0.5], False) == (None, report.HOLDS)
    point, text = report.breaking_point([1, 2, 4], [0.1, 0.5, 2.0], False)
    assert point == pytest.approx(3.0) and "between 2 and 4" in text
    assert report.breaking_point([1, 2, 4], [0.1, 0.5, 2.0], True)[0] == pytest.approx(2 * math.sqrt(2))
    assert report.breaking_point([1, 2, 4], [0.1, 0.5, math.inf], False)[0] == 4
    assert report.breaking_point([30, 24], [1.5, 3], False)[1].startswith("broken from the first value")
    assert report.badness({"status": "ok", "e_vs_truth": -0.01}, (("e", 0.02),)) == pytest.approx(0.5)
    assert report.badness({"status": "crashed"}, (("e", 0.02),)) == math.inf


def test_a_base_table_sets_knobs_on_every_cell_and_is_checked(tmp_path):
    s = parsed('entrants = ["c1_best"]\n[base]\n"c1.background" = "checker"\nnoise_std_dn = 3.0\n'
               '[axes]\nvideo_crf = [18, 30]\n', tmp_path)
    assert [(c.params["background"], c.params["noise_std_dn"], c.knobs) for c in cells.cells_of(s)] == \
        [("checker", 3.0, {"video_crf": 18}), ("checker", 3.0, {"video_crf": 30})]
    plain = parsed('entrants = ["c1_best"]\n[axes]\nvideo_crf = [18, 30]\n', tmp_path)
    assert {c.cell_id for c in cells.cells_of(plain)}.isdisjoint(c.cell_id for c in cells.cells_of(s))
    for body, what in (('entrants = ["c1_best"]\n[base]\nno_such_knob = 1\n', "no_such_knob"),
                       ('entrants = ["c1_best"]\n[base]\nn_blades = 0\n', "n_blades")):
        with pytest.raises(HarnessError, match=what):
            parsed(body, tmp_path)


def test_cells_are_single_threaded_when_a_node_runs_several_workers():
    two_local = [{"host": "127.0.0.1", "nthreads": 1}, {"host": "127.0.0.1", "nthreads": 1}]
    assert engine.cell_threads(two_local) == 1
    assert engine.cell_threads([{"host": "a", "nthreads": 2}]) == 1
    assert engine.cell_threads([{"host": "a", "nthreads": 1}, {"host": "b", "nthreads": 1}]) is None
    assert engine.cell_threads([{"host": "a", "nthreads": 1}]) is None
    assert engine.cell_threads(two_local, threads=3) == 3


def _worker_config(keys):
    import dask

    return {k: dask.config.get(k) for k in keys}


@pytest.mark.slow
def test_a_local_clusters_workers_run_without_the_profiler():
    """The local cluster's workers get :data:`engine.LOCAL_WORKER_CONFIG` (spawned processes: the settings
    travel to them), and the client's process keeps its own."""
    import dask

    with engine.client_for(1, None) as client:
        (got,) = client.run(_worker_config, list(engine.LOCAL_WORKER_CONFIG)).values()
    assert got == engine.LOCAL_WORKER_CONFIG
    assert dask.config.get("distributed.worker.profile.enabled") is not False


def test_the_decode_only_rate_needs_a_clean_exit_and_every_frame():
    assert decode_only.rate_of(0, 2.0, 'warming up\n{"frames": 90}\n', 90) == (45.0, "")
    assert decode_only.rate_of(0, 2.0, '{"frames": 89}\n', 90) == (None, "the decode-only run decoded 89 frames of 90")
    assert decode_only.rate_of(0, 2.0, "", 90)[0] is None
    assert decode_only.rate_of(1, 2.0, '{"frames": 90}\n', 90)[1].endswith("(exit code 1)")
    assert decode_only.rate_of(None, None, "", 90)[0] is None  # the sandbox refused it


def test_the_report_lists_slow_runs_by_the_sandboxed_decode_only_ratio(tmp_path):
    s = parsed('entrants = ["c1_best", "c1_recursive"]\n[axes]\nnoise_std_dn = [2]\n', tmp_path)
    cell = cells.cells_of(s)[0]
    speed = {"c1_best": (0.5, 0.05), "c1_recursive": (0.9, 0.09)}  # (fps_ratio, fps_ratio_inproc)
    records = [{"cell_id": cell.cell_id, "challenge": "c1", "point": cell.point, "seed": 0, "status": "ok",
                "rows": [{"entrant": name, "status": "ok", "metrics": {"truth": {"e": 1e-5}}, "submitted": {},
                          "fps": 20.0 * r, "decode_fps": 20.0, "decode_fps_inproc": 200.0, "fps_ratio": r,
                          "fps_ratio_inproc": r_in} for name, (r, r_in) in speed.items()]}]
    table = outputs.rows(records)
    assert [r["entrant"] for r in report.slow_runs(table)] == ["c1_best"]
    assert len(report.slow_runs(table, "fps_ratio_inproc")) == 2
    html = report.page(s, records)
    assert "1 of 2 runs below 0.8" in html and "in-process decode" in html and "2 below" in html
    assert "<td>0.50</td>" in html and "<td>0.05</td>" in html and "<td>0.90</td>" not in html
    assert "decode_fps_inproc" in outputs.columns(s) and "fps_ratio_inproc" in outputs.columns(s)


def test_a_folder_holding_a_sweep_needs_resume(tmp_path):
    s = parsed('entrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2]\n', tmp_path)
    (tmp_path / "out" / "cells").mkdir(parents=True)
    (tmp_path / "out" / "cells" / "x.json").write_text("{}")
    with pytest.raises(HarnessError, match="--resume"):
        engine.prepare(s, tmp_path / "out", resume=False)
    assert engine.prepare(s, tmp_path / "out", resume=True)[1] == {}


# ------------------------------------------------------------------------------------------ real sweeps


@pytest.fixture(scope="module")
def sweep_cache(tmp_path_factory) -> Path:
    """One contest cache for every sweep of this module (content-addressed: a contest is made once)."""
    return tmp_path_factory.mktemp("sweep-cache")


@pytest.fixture
def crashing_team(tmp_path) -> Path:
    team = tmp_path / "crasher"
    team.mkdir()
    (team / "solver.py").write_text(CRASHING_TEAM)
    return team


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def cell_files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "cells").glob("*.json"))}


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_a_sweep_records_failed_cells_and_crashing_teams_and_resume_runs_nothing_new(tmp_path, sweep_cache,
                                                                                     crashing_team):
    path = write_spec(tmp_path, f'grid = "each"\nentrants = ["c1_best", "{crashing_team}"]\n[axes]\n'
                                'noise_std_dn = [2, 200]\n"c1.n_blades" = [0, 10]\n')
    out = tmp_path / "out"
    done = run_harness("sweep", path, "--out", out, "-j", "2", "--cache", sweep_cache, check=True)
    assert "4 cells: 4 run now (1 failed)" in done.stdout
    records = {r["point"].popitem()[1]: r for r in map(json.loads, cell_files(out).values())}
    assert records[0]["status"] == "failed" and "n_blades" in records[0]["reason"]
    assert records[10]["contest_dir"] == records[2.0]["contest_dir"]  # the same parameters: the same contest
    rows = read_csv(out / "sweep.csv")
    assert len(rows) == 2 * 3 + 2  # the failed cell's entrants are rows too
    by = {(r["noise_std_dn"] or r["c1.n_blades"], r["entrant"]): r for r in rows}
    assert by[("2", "c1_best")]["status"] == "ok", by[("2", "c1_best")]["reason"]
    assert float(by[("2", "c1_best")]["e_vs_truth"]) < 0.02
    assert float(by[("2", "c1_best")]["e_vs_reference"]) < 0.05
    best = by[("2", "c1_best")]
    # Both decode rates: the decode-only entrant's sandboxed run pays the sandbox's and the interpreter's
    # start as the baseline does, so it is slower than the loop in the worker and of the baseline's order.
    assert 0 < float(best["decode_fps"]) < float(best["decode_fps_inproc"])
    assert 0.02 < float(best["fps_ratio"]) < 2 and float(best["fps_ratio"]) > float(best["fps_ratio_inproc"])
    decode_run = records[2.0]["decode_only"]
    assert decode_run["reason"] == "" and decode_run["wall_s"] > 0
    assert float(best["fps"]) == pytest.approx(records[2.0]["n_frames"] / float(best["wall_s"]), rel=1e-4)
    assert by[("2", "crasher")]["status"] == "crashed"
    assert "always crashes (threads 1)" in by[("2", "crasher")]["reason"]  # 2 workers on a node: 1 thread a cell
    assert by[("200", "c1_best")]["status"] == "crashed"  # a baseline failing on a drowned video: a row too
    assert by[("0", "c1_best")]["status"] == "not_run"
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["versions"]["distributed"] and meta["spec"]["entrants"][0] == "c1_best"
    assert meta["cell_threads"] == 1
    html = (out / "report.html").read_text()
    assert "Breaking points" in html and "data:image/png;base64," in html
    before = cell_files(out)
    again = run_harness("sweep", path, "--out", out, "-j", "1", "--cache", sweep_cache, "--resume", check=True)
    assert "1 run now (1 failed), 3 already done" in again.stdout  # only the failed cell is tried again
    # sweep.json says how the cells ran, the resumed ones included: three on 2 workers, the retried one on 1
    assert json.loads((out / "sweep.json").read_text())["cell_threads"] == [1, None]
    assert {k: v for k, v in cell_files(out).items() if k in before and json.loads(v)["status"] == "ok"} == \
        {k: v for k, v in before.items() if json.loads(v)["status"] == "ok"}


def _sweep_process(path: Path, out: Path, cache: Path, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "harness", "sweep", str(path), "--out", str(out), "--cache",
                             str(cache), *map(str, extra)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_cells(out: Path, n: int, proc: subprocess.Popen, timeout_s: float = 900) -> None:
    end = time.monotonic() + timeout_s
    while len(list((out / "cells").glob("*.json"))) < n:
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        assert time.monotonic() < end, "no cell finished in time"
        time.sleep(0.2)


#: Two noise levels by two seeds, c1_best: four cells, enough to interrupt a sweep between them, on contests of
#: their own (a cell on a contest and entrant already run reuses that run, and would start no sandbox to kill).
FOUR_CELLS = 'seeds = 2\nentrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2, 3]\n'


def _busy_worker(proc: subprocess.Popen) -> psutil.Process | None:
    """A Dask worker process of the sweep's local cluster that is running a sandboxed solver now."""
    for child in psutil.Process(proc.pid).children():
        try:
            if "multiprocessing" in " ".join(child.cmdline()) and any(
                    "bwrap" in d.name() for d in child.children(recursive=True)):
                return child
        except psutil.Error:
            continue
    return None


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_ctrl_c_then_a_worker_killed_mid_resume_lose_no_finished_cell_and_the_sweep_completes(tmp_path, sweep_cache):
    """One sweep interrupted twice: Ctrl-C after its first cell (exit 130, what is finished readable), then
    ``--resume`` with a busy Dask worker killed by SIGKILL (its cell runs again, the sweep completes)."""
    path = write_spec(tmp_path, FOUR_CELLS)
    out = tmp_path / "out"
    proc = _sweep_process(path, out, sweep_cache, "-j", "1")
    try:
        _wait_for_cells(out, 1, proc)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr[-3000:]
    finished = cell_files(out)
    assert 1 <= len(finished) < 4
    assert all(json.loads(v)["status"] == "ok" for v in finished.values())
    assert not [p for p in (out / "cells").iterdir() if not p.name.endswith(".json")]  # no half-written file
    assert len(read_csv(out / "sweep.csv")) == len(finished)

    proc = _sweep_process(path, out, sweep_cache, "-j", "2", "--resume")
    try:
        victim = None
        while victim is None and proc.poll() is None:
            victim = _busy_worker(proc)
            time.sleep(0.05)
        assert victim is not None, "no worker was busy"
        before = cell_files(out)  # what Ctrl-C left and what the resume finished before the kill
        victim.send_signal(signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    assert f"4 cells: {4 - len(finished)} run now (0 failed), {len(finished)} already done" in stdout
    after = cell_files(out)
    assert {k: after[k] for k in before} == before  # no finished cell lost or rewritten
    assert len(after) == 4 and all(json.loads(v)["status"] == "ok" for v in after.values())
    assert len(read_csv(out / "sweep.csv")) == 4
    complete = cell_files(out)
    again = run_harness("sweep", path, "--out", out, "--cache", sweep_cache, "--resume", check=True)
    assert "4 cells: 0 run now (0 failed), 4 already done" in again.stdout  # a complete sweep: no new cell
    assert cell_files(out) == complete


def test_a_scheduler_without_workers_is_one_error_naming_it(monkeypatch):
    """The sweep waits for a first worker (its cells' thread budget is set from the workers there), and
    not for ever: no worker in time is a HarnessError naming the scheduler and how to start one."""
    from distributed import LocalCluster

    monkeypatch.setattr(engine, "WORKER_WAIT_S", 0.5)
    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        with pytest.raises(HarnessError, match=f"no worker joined the Dask scheduler at {address} in 0.5 s") as err:
            with engine.client_for(None, address):
                pass
    assert err.value.hint == f"start one: dask worker {address}"


@pytest.mark.slow
@pytest.mark.needs_sandbox
def test_a_sweep_runs_on_a_real_dask_scheduler_and_worker(tmp_path, sweep_cache):
    dask = Path(sys.executable).with_name("dask")
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", scheduler_file], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        end = time.monotonic() + 60
        while not scheduler_file.is_file():
            assert time.monotonic() < end and procs[0].poll() is None, "the scheduler did not start"
            time.sleep(0.2)
        time.sleep(0.5)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1", "--host",
                                       "127.0.0.1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        path = write_spec(tmp_path, 'entrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2]\n')  # a cell the first test made
        out = tmp_path / "out"
        done = run_harness("sweep", path, "--out", out, "--scheduler", address, "--cache", sweep_cache, check=True)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
    assert "1 cells: 1 run now (0 failed)" in done.stdout, [json.loads(v)["reason"] for v in cell_files(out).values()]
    meta = json.loads((out / "sweep.json").read_text())
    assert [w["host"] for w in meta["workers"]] == ["127.0.0.1"]
    rows = read_csv(out / "sweep.csv")
    assert [(r["noise_std_dn"], r["status"]) for r in rows] == [("2", "ok")]
    assert float(rows[0]["e_vs_truth"]) < 0.02  # solved on the worker, scored there


def test_the_report_draws_each_axis_and_a_heatmap_of_two_axes_swept_together(tmp_path):
    s = parsed('entrants = ["c1_best"]\n[axes]\nnoise_std_dn = [2, 8, 32]\nvideo_crf = [18, 30]\n', tmp_path)
    e = {(2.0, 18): 1e-5, (8.0, 18): 0.01, (32.0, 18): 0.04, (2.0, 30): 0.001, (8.0, 30): 0.03, (32.0, 30): None}
    records = [{"cell_id": c.cell_id, "challenge": "c1", "point": c.point, "seed": 0, "status": "ok",
                "rows": [{"entrant": "c1_best", "status": "ok" if e[tuple(c.point.values())] else "crashed",
                          "metrics": {"truth": {"e": e[tuple(c.point.values())]}}, "submitted": {}}]}
               for c in cells.cells_of(s)]
    points = {bp["axis"]: bp for bp in report.breaking_points(s, records)}
    assert points["noise_std_dn"]["badness"] == pytest.approx([0.02525, 1.0, math.inf])  # medians over crf
    assert points["noise_std_dn"]["point"] == pytest.approx(8.0)
    html = report.page(s, records)
    assert html.count("data:image/png;base64,") == 3  # two axes, one pair
    assert "c1: noise_std_dn x video_crf" in html


def test_a_categorical_axis_lists_where_it_breaks_and_is_drawn_by_name(tmp_path):
    s = parsed('entrants = ["c1_best"]\n[axes]\nshake_rms_px = [0, 4]\nbackground = ["plain", "checker"]\n', tmp_path)
    e = {(0, "plain"): 1e-5, (4, "plain"): 0.05, (0, "checker"): 1e-5, (4, "checker"): 0.03}
    records = [{"cell_id": c.cell_id, "challenge": "c1", "point": c.point, "seed": 0, "status": "ok",
                "rows": [{"entrant": "c1_best", "status": "ok", "metrics": {"truth": {"e": e[tuple(c.point.values())]}},
                          "submitted": {}}]}
               for c in cells.cells_of(s)]
    points = {bp["axis"]: bp for bp in report.breaking_points(s, records)}
    assert points["background"]["point"] is None
    assert points["background"]["text"] == "broken with plain"     # medians over the shake: plain 1.25, checker 0.75
    assert points["shake_rms_px"]["point"] == pytest.approx(4 * math.log(1 / 5e-4) / math.log(2 / 5e-4))
    html = report.page(s, records)
    assert html.count("data:image/png;base64,") == 3 and "plain: " in html
