"""A process' thread budget: how many threads the codecs, OpenCV and BLAS of one process may use.

One number, ``$HARNESS_THREADS`` (:data:`THREADS_ENV`), read where a thread pool is sized:

- :func:`harness.io.write_video`: x264/x265 threads when the call names none (:func:`encoder_threads`;
  unset: :data:`harness.io.encode.DEFAULT_X264_THREADS`). The bitstream depends on the thread count, so a
  video encoded under a budget of 1 is not the same bytes as one encoded with 4 (the same decoded content
  in all but the encoder's decisions; the truth never depends on it);
- :func:`harness.io.iter_frames`: the decoder's threads (:func:`decoder_threads`; unset: FFmpeg's automatic
  count). Decoding is bit exact whatever the count;
- thread pools of the solvers' own (:func:`pool_size`).

OpenCV and the BLAS libraries read their own variables when they load (:func:`env_for` sets them all
together). The runner sets them in every sandboxed run from the contest's ``threads`` limit
(``harness.sandbox.Limits.threads``); ``harness sweep`` runs its cells under :func:`limited` when more
than one of its workers shares a node, so that N workers use N cores (``docs/sweep.md``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

#: The environment variable that holds the budget (a whole number >= 1).
THREADS_ENV = "HARNESS_THREADS"
#: The variables that OpenCV, OpenMP and the BLAS libraries read for their thread pools' sizes.
LIBRARY_ENVS = ("OPENCV_FOR_THREADS_NUM", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def thread_budget() -> int | None:
    """The budget of this process: ``$HARNESS_THREADS`` as a whole number >= 1, None when unset or not one."""
    raw = os.environ.get(THREADS_ENV, "").strip()
    try:
        n = int(raw)
    except ValueError:
        return None
    return n if n >= 1 else None


def encoder_threads(threads: int | None = None, default: int = 4) -> int:
    """x264/x265 threads: ``threads`` when given, else the budget, else ``default``."""
    return int(threads or thread_budget() or default)


def decoder_threads() -> int:
    """The decoder's ``thread_count``: the budget, or 0 (FFmpeg picks one from the cores) without one."""
    return thread_budget() or 0


def pool_size(n_tasks: int) -> int:
    """Workers of a thread pool for ``n_tasks`` parallel tasks: ``n_tasks``, at most the budget (>= 1)."""
    return max(1, min(int(n_tasks), thread_budget() or int(n_tasks)))


def env_for(threads: int) -> dict[str, str]:
    """The environment variables that give a process (started with them) a budget of ``threads``."""
    n = str(max(1, int(threads)))
    return {THREADS_ENV: n, **dict.fromkeys(LIBRARY_ENVS, n)}


@contextlib.contextmanager
def limited(threads: int | None) -> Iterator[None]:
    """Run the block with a budget of ``threads`` in this process (None: as it is), restored after.

    Sets :func:`env_for`'s variables (seen by this process' encoders and decoders, and inherited by the
    processes it starts) and OpenCV's thread count. BLAS libraries already loaded keep their pools: a
    Dask worker starts with one thread each (``distributed.nanny.pre-spawn-environ``).
    """
    if threads is None:
        yield
        return
    import cv2

    saved = {k: os.environ.get(k) for k in env_for(threads)}
    cv_saved = cv2.getNumThreads()
    os.environ.update(env_for(threads))
    cv2.setNumThreads(max(1, int(threads)))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        cv2.setNumThreads(cv_saved)
