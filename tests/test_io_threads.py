"""The thread budget of a process (``harness.io.threads``): what it reads, what it sets and restores, and what
it changes in a real encode (the bitstream) and a real decode (nothing)."""

from __future__ import annotations

import os

import av
import cv2
import numpy as np
import pytest

from harness import io
from harness.io import threads


def _frames(n: int = 12, h: int = 128, w: int = 128) -> list[np.ndarray]:
    """Noise frames: large enough that x264's bitstream differs between 1 and 4 threads (64 x 96 is not)."""
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def _packets(path) -> list[bytes]:
    with av.open(str(path)) as c:
        return [bytes(p) for p in c.demux(c.streams.video[0]) if p.size]


def test_the_budget_is_read_from_its_variable(monkeypatch):
    monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    assert threads.thread_budget() is None and threads.decoder_threads() == 0
    assert threads.encoder_threads(None, 4) == 4 and threads.pool_size(3) == 3
    for raw, budget in (("1", 1), (" 3 ", 3), ("0", None), ("-2", None), ("two", None)):
        monkeypatch.setenv(threads.THREADS_ENV, raw)
        assert threads.thread_budget() == budget
    monkeypatch.setenv(threads.THREADS_ENV, "2")
    assert threads.encoder_threads(None, 4) == 2 and threads.encoder_threads(3, 4) == 3
    assert threads.decoder_threads() == 2 and threads.pool_size(5) == 2 and threads.pool_size(1) == 1
    assert threads.env_for(2) == {"HARNESS_THREADS": "2", "OPENCV_FOR_THREADS_NUM": "2", "OMP_NUM_THREADS": "2",
                                  "OPENBLAS_NUM_THREADS": "2", "MKL_NUM_THREADS": "2"}


def test_limited_sets_the_budget_and_opencv_and_restores_them(monkeypatch):
    monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    cv_before = cv2.getNumThreads()
    with threads.limited(1):
        assert threads.thread_budget() == 1 and os.environ["OMP_NUM_THREADS"] == "1" and cv2.getNumThreads() == 1
    assert threads.THREADS_ENV not in os.environ and os.environ["OMP_NUM_THREADS"] == "7"
    assert cv2.getNumThreads() == cv_before
    with threads.limited(None):
        assert threads.thread_budget() is None


def test_an_encode_under_a_budget_is_the_encode_with_that_many_threads_and_decodes_alike(tmp_path, monkeypatch):
    monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    frames = _frames()
    with threads.limited(1):
        budget = io.write_video(tmp_path / "budget.mp4", frames, 30)
        decoded_1 = [im for _, _, im in io.iter_frames(budget)]
    one = io.write_video(tmp_path / "one.mp4", frames, 30, threads=1)
    default = io.write_video(tmp_path / "default.mp4", frames, 30)
    pinned = io.write_video(tmp_path / "pinned.mp4", frames, 30, threads=io.DEFAULT_X264_THREADS)
    assert _packets(budget) == _packets(one) != _packets(default) == _packets(pinned)
    decoded = [im for _, _, im in io.iter_frames(budget)]  # decoding is bit exact whatever its threads
    assert len(decoded) == len(frames)
    for a, b in zip(decoded, decoded_1):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("n_tasks", [1, 2, 8])
def test_pool_size_is_at_least_one_and_at_most_the_tasks(monkeypatch, n_tasks):
    monkeypatch.setenv(threads.THREADS_ENV, "4")
    assert 1 <= threads.pool_size(n_tasks) <= min(n_tasks, 4)
