"""harness: run and score contests that measure mechanical quantities from smartphone videos.

The package is organised one concern per module (see ``docs/architecture.md``):

- :mod:`harness.io` -- video and soundtrack reading and writing (PyAV, OpenCV);
- :mod:`harness.synth` -- the synthetic SURVISHNO-like contest with exact ground truth;
- :mod:`harness.references` -- reference signals computed from the soundtrack;
- :mod:`harness.scoring` -- E scores, frequency errors and leaderboards;
- :mod:`harness.report` -- tables, figures and the HTML report;
- :mod:`harness.sandbox` -- running untrusted solvers;
- :mod:`harness.commands` -- one small module per command-line verb.

Physical conventions are stated once, in ``docs/conventions.md``, and named in
:mod:`harness.conventions`.

The Python API (``docs/api.md``) is reached from here: ``harness.synthesize``,
``harness.compute_references``, ``harness.run``, ``harness.score``... are the
functions of :mod:`harness.api`, imported on first use (PEP 562), so that
``import harness`` loads neither numpy nor the video libraries.

Examples
--------
>>> import harness
>>> "score" in harness.__all__
True
"""

from harness.errors import HarnessError

__version__ = "0.1.0"

#: The functions of the Python API (:mod:`harness.api`), in the order of a session.
API_FUNCTIONS = ("synthesize", "new_contest", "probe", "compute_references", "compute_reference", "add_submission",
                 "run", "score", "render_table2", "build_report", "rank", "run_sweep")
#: The types they take and return.
API_TYPES = ("Scored", "Note", "References", "ReferenceOptions", "TeamScore", "RunRecord", "VideoInfo", "NewContest",
             "Added", "Ranked", "SweepResult")

__all__ = [*API_FUNCTIONS, *API_TYPES, "HarnessError"]


def __getattr__(name: str):
    """``harness.<name>`` of the API: :mod:`harness.api` is imported on the first such use."""
    if name in API_FUNCTIONS or name in API_TYPES:
        from harness import api

        return getattr(api, name)
    raise AttributeError(f"module 'harness' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
