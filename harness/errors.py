"""The one exception type for user errors, caught once at the command-line boundary."""

from __future__ import annotations

import os

#: Exit codes of every command (README, docs/scoring.md), one meaning each.
#: 0: success.
EXIT_OK = 0
#: A team was rejected (``harness score``), or a run was not ok (``harness run``, ``harness solve``).
EXIT_REJECTED = 1
#: The command stopped on a user error (bad input, missing file...): one line says what to do.
EXIT_USER_ERROR = 2
#: An internal error of the harness (a bug): one line says so and where the traceback was written.
EXIT_INTERNAL_ERROR = 3
#: Interrupted (Ctrl-C, SIGTERM during runs): nothing half-written is left.
EXIT_INTERRUPTED = 130


class HarnessError(Exception):
    """An error the user can act on: what is wrong, in which file, and what to do.

    Parameters
    ----------
    message : str
        What is wrong, in words a user understands.
    path : str or os.PathLike, optional
        The file or folder concerned.
    hint : str, optional
        What to try.

    Examples
    --------
    >>> str(HarnessError("no audio stream", path="C1_mute.mp4", hint="use the video with its soundtrack"))
    'C1_mute.mp4: no audio stream; use the video with its soundtrack'
    """

    def __init__(self, message: str, path: str | os.PathLike | None = None, hint: str | None = None):
        self.message = message
        self.path = None if path is None else os.fspath(path)
        self.hint = hint
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """The error as one line, without a newline: ``path: message; hint``."""
        text = self.message if self.path is None else f"{self.path}: {self.message}"
        if self.hint:
            text = f"{text}; {self.hint}"
        return " ".join(text.split())
