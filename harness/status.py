"""How a run ended: one closed set of statuses, for the sandbox, the runner, ``run.json``, the scorer and the docs.

Each :class:`RunStatus` is a string (its value is what ``run.json`` holds) with
the sentence ``docs/sandbox.md`` gives for it; a test checks that the docs'
table is :func:`markdown_table`.
"""

from __future__ import annotations

import enum


class RunStatus(enum.StrEnum):
    """The status of one run of one entry on one challenge; ``meaning`` says when a run ends with it."""

    OK = "ok", "exit code 0 and valid results"
    TIMEOUT = "timeout", "the wall time or the CPU time limit was reached"
    OUT_OF_MEMORY = "out_of_memory", "the kernel killed a process at the memory limit"
    PROCESS_LIMIT = "process_limit", "a fork was refused at the process limit"
    OUTPUT_LIMIT = "output_limit", "the output folder or a log reached its limit"
    CRASHED = "crashed", "non-zero exit code (`reason` gives it and the last line of stderr)"
    INVALID_OUTPUT = "invalid_output", (
        "exit code 0, but the required result file is missing, not a regular file, or breaks the rules of "
        "`docs/submission-format.md`, checked by the scorer's own code with the scorer's reasons (`C1.csv`: header "
        "`t,ias_hz`, rows of two finite numbers, `t` increasing, or `t,ias_hz,ias_sigma_hz` with a positive sigma; "
        "`C2.json`: positive finite `modes_hz.direct` and "
        "`modes_hz.shadow`, and `shutter_hz` if given (it is optional; `null` is the same as absent); `C2.csv`, if "
        "written, as the scorer reads it; `C1.json`, if written, a JSON object). How much of the video the rows "
        "cover is judged when scoring")
    SANDBOX_UNAVAILABLE = "sandbox_unavailable", (
        "bubblewrap could not start the command (reason says why and how to install it), or no cgroup could limit "
        "the run (reason says what is missing and what to do; see above)")
    NOT_RUN = "not_run", ("the contest has no video for a challenge the entry solves: `harness score` records it "
                          "so that the team's row says why")

    def __new__(cls, value: str, meaning: str):
        member = str.__new__(cls, value)
        member._value_ = value
        member.meaning = meaning
        return member

    @property
    def cached(self) -> bool:
        """Whether a run that ended so is reused by the run cache (no: the machine failed, not the solver)."""
        return self not in (RunStatus.SANDBOX_UNAVAILABLE, RunStatus.NOT_RUN)


def markdown_table() -> str:
    """The statuses as the markdown table of ``docs/sandbox.md``."""
    rows = [f"| `{s.value}` | {s.meaning} |" for s in RunStatus]
    return "\n".join(["| status | when |", "| --- | --- |", *rows])
