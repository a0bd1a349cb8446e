"""A sweep's tables: ``sweep.csv`` (one row per cell and entrant) and ``sweep.json`` (spec, versions, machine).

Column names (``docs/sweep.md``): ``cell_id``, ``challenge``, every axis label, ``seed``, ``entrant``,
``entrant_kind``, ``status``, ``reason``; each metric of each challenge against each basis, named
``<metric>_vs_<basis>`` with a unit suffix kept last (``rms_hz`` against the truth: ``rms_vs_truth_hz``);
what the solver reported (``submitted_<key>``); ``wall_s``, ``cpu_s``, ``fps``, ``decode_fps`` (the
decode-only entrant's sandboxed run), ``decode_fps_inproc`` (the worker's in-process decode), ``fps_ratio``
and ``fps_ratio_inproc`` (``fps`` over each), ``peak_mem_mb``, ``cached_run``, ``host``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from harness import __version__
from harness import challenges as registry
from harness.atomic import write_json, write_text
from harness.sweep.spec import Spec

BASES = ("truth", "reference")
#: Unit suffixes a metric's name ends with, kept after the basis in its column name.
UNITS = ("_hz", "_s", "_px")
#: The speed columns a row copies from its run's record, as they are.
SPEED_COLUMNS = ("wall_s", "cpu_s", "fps", "decode_fps", "decode_fps_inproc", "fps_ratio", "fps_ratio_inproc")
TIMING_COLUMNS = (*SPEED_COLUMNS, "peak_mem_mb", "cached_run", "host")


def metric_column(metric: str, basis: str) -> str:
    """``sweep.csv``'s column of ``metric`` against ``basis``: ``e`` -> ``e_vs_truth``, ``rms_hz`` ->
    ``rms_vs_truth_hz`` (the unit stays last)."""
    for unit in UNITS:
        if metric.endswith(unit):
            return f"{metric[: -len(unit)]}_vs_{basis}{unit}"
    return f"{metric}_vs_{basis}"


def columns(spec: Spec) -> list[str]:
    """Every column of ``sweep.csv``, in order."""
    cols = ["cell_id", "challenge", *(a.label for a in spec.axes), "seed", "entrant", "entrant_kind", "status",
            "reason"]
    for name in spec.challenges:
        ch = registry.get(name)
        cols += [metric_column(m, b) for b in BASES for m in ch.metrics if metric_column(m, b) not in cols]
        cols += [f"submitted_{k}" for k in ch.submitted_keys if f"submitted_{k}" not in cols]
    return cols + list(TIMING_COLUMNS)


def finite(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of ``sweep.csv`` from the cells' records: one per cell and entrant."""
    out = []
    for rec in records:
        cell = {"cell_id": rec["cell_id"], "challenge": rec["challenge"], **rec.get("point", {}), "seed": rec["seed"],
                "host": rec.get("host", "")}
        for r in rec.get("rows", []):
            row = dict(cell, entrant=r["entrant"], entrant_kind=r.get("entrant_kind", ""), status=r["status"],
                       reason=r.get("reason") or (rec.get("reason") if r["status"] != "ok" else "") or "")
            for basis, metrics in r.get("metrics", {}).items():
                row.update({metric_column(m, basis): v for m, v in metrics.items()})
            row.update({f"submitted_{k}": v for k, v in r.get("submitted", {}).items()})
            row.update({k: r.get(k) for k in (*SPEED_COLUMNS, "cached_run")})
            mem = r.get("peak_mem_bytes")
            row["peak_mem_mb"] = None if mem is None else mem / 2**20
            out.append(row)
    return out


def csv_text(spec: Spec, records: list[dict[str, Any]]) -> str:
    """``sweep.csv``'s text (empty cells for what a row does not have)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, columns(spec), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows(records):
        writer.writerow({k: ("" if v is None else f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def write_csv(out_dir: Path, spec: Spec, records: list[dict[str, Any]]) -> Path:
    return write_text(Path(out_dir) / "sweep.csv", csv_text(spec, records))


def versions() -> dict[str, str]:
    """The versions of what a sweep's figures depend on."""
    from importlib import metadata

    found = {"harness": __version__, "python": sys.version.split()[0]}
    for name in ("numpy", "scipy", "av", "opencv-python-headless", "dask", "distributed"):
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def machine() -> dict[str, Any]:
    """The client's machine (each cell's record names the host that ran it)."""
    mem = None
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (OSError, ValueError):
        pass
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").is_file() else []
    return {"host": platform.node(), "platform": platform.platform(), "cpus": os.cpu_count(), "memory_bytes": mem,
            "load_average": load}


def cell_threads_of(result) -> Any:
    """The cells' thread budget as their records say it (one value, or the sorted distinct values when a resumed
    sweep's cells ran with different ones); before any record, this invocation's budget. A resume that runs no
    cell starts no worker, so the records are what knows how the cells ran."""
    seen = {r.get("threads") for r in result.records if "threads" in r}
    if not seen:
        return result.threads
    return seen.pop() if len(seen) == 1 else sorted(seen, key=lambda t: (t is None, t or 0))


def write_meta(out_dir: Path, spec: Spec, result, started: bool = False) -> Path:
    """``sweep.json``: the spec, versions, machine, workers and counts (rewritten at the end)."""
    doc = {"spec": spec.to_json(), "versions": versions(), "machine": machine(),
           "written_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
           "state": "running" if started else "finished", "workers": result.workers,
           "cell_threads": cell_threads_of(result),
           "cells": {"ran": result.ran, "skipped": result.skipped, "failed": result.failed,
                     "total": len(result.records) if not started else None},
           "wall_s": None if started else result.wall_s}
    return write_json(Path(out_dir) / "sweep.json", finite(doc))
