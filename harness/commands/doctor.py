"""``harness doctor``: what this machine gives the sandbox, and whether a contest can run here as documented.

One line per thing the sandbox needs (``docs/sandbox.md``): bubblewrap and its
version, user namespaces, the cgroup hierarchies and their controllers,
systemd, the enforcement a run would get; and chromium, which only the tests
use. Exit code 0 when bubblewrap can sandbox and a cgroup can limit each run,
else 2 with the first problem and its fix (the one-line error of every command).
"""

from __future__ import annotations

import argparse
import shutil
import textwrap
from pathlib import Path

from harness import cgroups, sandbox
from harness.errors import HarnessError

HELP = "check what this machine gives the sandbox (bubblewrap, user namespaces, cgroups); exit 2 if a run cannot be"

#: Widest line printed.
WIDTH = 120
_LABEL = 17


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No arguments: it looks at this machine."""


def _line(label: str, text: str) -> str:
    return textwrap.fill(text, WIDTH, initial_indent=f"{label:<{_LABEL}}", subsequent_indent=" " * _LABEL,
                         break_on_hyphens=False, break_long_words=False)


def _version(v: tuple[int, ...] | None) -> str:
    return "of unknown version" if v is None else ".".join(map(str, v))


def _bubblewrap() -> tuple[list[str], tuple[str, str] | None]:
    """Lines about bubblewrap and user namespaces, and the problem (what, fix) if it cannot sandbox."""
    exe = sandbox.bwrap_path()
    needed = ".".join(map(str, sandbox.BWRAP_MIN_VERSION))
    ok, why = sandbox.bwrap_status()
    if exe is None:
        return [_line("bubblewrap", "not found on PATH"),
                _line("user namespaces", "not tested (needs bubblewrap)")], (why, sandbox.INSTALL_HINT)
    version = sandbox.bwrap_version(exe)
    recent = version is not None and version >= sandbox.BWRAP_MIN_VERSION
    lines = [_line("bubblewrap", f"{exe} {_version(version)} ({needed} or later: {'ok' if recent else 'TOO OLD'})")]
    if not recent:
        return lines + [_line("user namespaces", f"not tested (needs bubblewrap {needed} or later)")], \
            (why, sandbox.INSTALL_HINT)
    limit = Path("/proc/sys/user/max_user_namespaces")
    said = f"user.max_user_namespaces = {limit.read_text().strip()}" if limit.is_file() else ""
    if ok:
        return lines + [_line("user namespaces", f"ok: bubblewrap made a test sandbox ({said})")], None
    return lines + [_line("user namespaces", f"NO: {why} ({said})")], (why, sandbox.INSTALL_HINT)


def _cgroups() -> tuple[list[str], tuple[str, str] | None]:
    """Lines about cgroups, systemd and the enforcement, and the problem (what, fix) if no cgroup can limit a run."""
    host = cgroups.CgroupHost.detect()
    lines = []
    if host.v2 is not None:
        ctrls = " ".join(sorted(host.v2_controllers())) or "none"
        lines.append(_line("cgroup v2", f"{host.v2}: controllers {ctrls}; own cgroup {host.v2_own}"))
    else:
        lines.append(_line("cgroup v2", "not mounted"))
    if host.v1:
        shared = {m.parent for m in host.v1.values()}
        at = f"{shared.pop()}/<controller>" if len(shared) == 1 and all(m.name == c for c, m in host.v1.items()) \
            else ", ".join(map(str, host.v1.values()))
        own = f"; own memory cgroup {host.v1_own['memory']}" if "memory" in host.v1_own else ""
        lines.append(_line("cgroup v1", f"{', '.join(host.v1)} at {at}{own}"))
    else:
        lines.append(_line("cgroup v1", "no memory, pids, cpuacct or freezer controllers mounted"))
    found = shutil.which("systemd-run")
    if host.systemd_run:
        lines.append(_line("systemd", f"{host.systemd_run}{' --user' if host.systemd_user else ''} can start scopes"))
    else:
        lines.append(_line("systemd", "not running" + (f" ({found} is installed)" if found else "")))
    enforcement, where = cgroups.probe_enforcement(sandbox.Limits(), host)
    if enforcement == "refused":
        lines.append(_line("enforcement", f"refused ({cgroups.WEAK} with --allow-weak-limits): {where}"))
        return lines, (where, "")
    lines.append(_line("enforcement", f"{enforcement}: {where}"))
    return lines, None


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    return _line("chromium", f"{exe} (used by the tests only)" if exe else
                 "not found (used by the tests only: apt-get install chromium)")


def run(args: argparse.Namespace) -> int:
    bwrap_lines, bwrap_problem = _bubblewrap()
    cgroup_lines, cgroup_problem = _cgroups()
    print("\n".join([*bwrap_lines, *cgroup_lines, _chromium()]))
    problem = bwrap_problem or cgroup_problem
    if problem is not None:
        what, fix = problem
        raise HarnessError(f"a contest cannot run here as documented (docs/sandbox.md): {what}", hint=fix or None)
    print("ok: a contest can run here as documented (docs/sandbox.md)")
    return 0
