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
"""

__version__ = "0.1.0"
