"""harness.io.read_ahead (harness/io/prefetch.py): order, queue bounds, errors and early stops, on plain items and on a real video."""

from __future__ import annotations

import contextlib
import threading
import traceback

import av
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness import io
from harness.errors import HarnessError
from harness.io.prefetch import THREAD_NAME

#: A guard against a hang (a deadlock is a failure, not a wait); no test measures time.
DEADLOCK_S = 10


def producers() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == THREAD_NAME]


@pytest.fixture(autouse=True)
def no_thread_left():
    """Every test starts and ends with no producer thread alive (ended by the join, not by a wait)."""
    assert producers() == []
    yield
    assert producers() == []


class Source:
    """Items given one at a time, recording how far the producer has asked and in which thread it was closed."""

    def __init__(self, items, fail_at: int | None = None):
        self.items, self.fail_at = list(items), fail_at
        self.created = 0                  # items handed to the producer
        self.ended = False                # the producer has finished with the source (exhausted, failed, closed)
        self.closed_in: threading.Thread | None = None
        self.failed = threading.Event()
        self.cond = threading.Condition()
        self.check = None                 # called with the index of each item before it is handed over

    def __iter__(self):
        try:
            for k, item in enumerate(self.items):
                if k == self.fail_at:
                    self.failed.set()
                    raise ValueError(f"source failed at item {k}")
                with self.cond:
                    if self.check is not None:
                        self.check(k)
                    self.created = k + 1
                    self.cond.notify_all()
                yield item
        finally:
            self.closed_in = threading.current_thread()
            with self.cond:
                self.ended = True
                self.cond.notify_all()

    def wait_created(self, n: int) -> None:
        with self.cond:
            assert self.cond.wait_for(lambda: self.created >= n or self.ended, timeout=DEADLOCK_S), \
                f"the producer stopped at {self.created} items, {n} allowed"


def items_of(sizes, kind):
    arrays = [np.full(s, k % 251, np.uint8) for k, s in enumerate(sizes)]
    return arrays if kind == "array" else [(k, k / 30, a) for k, a in enumerate(arrays)]


def farthest(sizes, first: int, depth, max_bytes) -> int:
    """Index of the last item the producer may have asked for when the queue may hold items ``first``... only.

    The queue holds the longest run ``first..m`` that fits (at most ``depth`` items and ``max_bytes`` bytes,
    or one item alone); the producer holds ``m + 1``, waiting for room.
    """
    n = len(sizes)
    m = first
    while m + 1 < n and (depth is None or m + 1 - first < depth) and (
            max_bytes is None or sum(sizes[first:m + 2]) <= max_bytes):
        m += 1
    return min(m + 1, n - 1)


bounds = st.one_of(st.tuples(st.integers(1, 6), st.none()),
                   st.tuples(st.none(), st.integers(1, 12000)),
                   st.tuples(st.integers(1, 6), st.integers(1, 12000)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(items=st.lists(st.one_of(st.integers(), st.text(max_size=3), st.none(),
                                st.builds(np.zeros, st.integers(0, 300))), max_size=40),
       bound=bounds, batch=st.integers(1, 5))
def test_items_come_out_in_order_each_once_unchanged(items, bound, batch):
    out = list(io.read_ahead(items, *bound, batch=batch))
    assert len(out) == len(items) and all(a is b for a, b in zip(out, items))
    assert producers() == []


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(sizes=st.lists(st.integers(0, 5000), max_size=25), bound=bounds, batch=st.integers(1, 4),
       kind=st.sampled_from(["array", "frame tuple"]))
def test_queue_holds_at_most_depth_items_and_max_bytes_and_fills_up_to_them(sizes, bound, batch, kind):
    """While the consumer holds item r, the producer asks for no item past the bounds, and reaches them.

    Items of 0 to 5000 bytes, some larger than ``max_bytes`` (such an item waits alone)."""
    depth, max_bytes = bound
    items = items_of(sizes, kind)
    src = Source(items)
    # The item the consumer last asked for: the queue holds items from it on, from the next one once it is
    # received; farthest() grows with its start, so the bound from asked + 1 holds in both cases.
    asked = [0]

    def check(k):
        assert k <= farthest(sizes, asked[0] + 1, depth, max_bytes), (
            f"item {k} produced while the consumer holds {asked[0]}: queue past depth={depth} max_bytes={max_bytes}")

    src.check = check
    with contextlib.closing(io.read_ahead(src, depth, max_bytes, batch=batch)) as it:
        for r in range(len(items)):
            with src.cond:
                asked[0] = r
            assert next(it) is items[r]
            src.wait_created(farthest(sizes, r + 1, depth, max_bytes) + 1)
        assert next(it, "end") == "end"
    assert producers() == []


def test_the_source_error_is_raised_after_the_items_before_it_with_its_traceback():
    src = Source(range(10), fail_at=6)
    got = []
    with pytest.raises(ValueError, match="source failed at item 6") as exc:
        for x in io.read_ahead(src, depth=3, batch=2):
            got.append(x)
    assert got == list(range(6))
    assert "__iter__" in [frame.name for frame in traceback.extract_tb(exc.value.__traceback__)]
    assert src.closed_in is not None and src.closed_in is not threading.current_thread()


def test_an_error_past_where_the_consumer_stopped_is_not_raised():
    src = Source(range(10), fail_at=4)
    it = io.read_ahead(src, depth=8)
    assert next(it) == 0
    assert src.failed.wait(DEADLOCK_S)  # the producer has met the error, ahead of the consumer
    it.close()


def test_an_error_closing_the_source_is_raised_by_close():
    def source():
        try:
            yield from range(100)
        except GeneratorExit:
            raise RuntimeError("could not release the decoder") from None

    it = io.read_ahead(source(), depth=2)
    assert next(it) == 0
    with pytest.raises(RuntimeError, match="could not release"):
        it.close()


def stop_by_close(it):
    next(it)
    it.close()


def stop_by_break(it):
    for x in it:
        if x[0] == 2:
            break


def stop_by_dropping(it):
    next(it)
    del it


def stop_by_an_error_in_the_loop(it):
    with pytest.raises(KeyError):
        for x in it:
            if x[0] == 3:
                raise KeyError(3)


def stop_by_closing_block(it):
    with contextlib.closing(it) as frames:
        next(frames)


@pytest.mark.parametrize("stop", [stop_by_close, stop_by_break, stop_by_dropping, stop_by_an_error_in_the_loop,
                                  stop_by_closing_block])
@pytest.mark.parametrize("depth, max_bytes", [(2, None), (None, 1500), (64, 1 << 20)],
                         ids=["bound by count", "bound by bytes", "source read to its end"])
def test_an_early_stop_joins_the_producer_and_closes_the_source_in_its_thread(stop, depth, max_bytes):
    src = Source([np.zeros(1000, np.uint8) + k for k in range(50)])
    stop(io.read_ahead(src, depth, max_bytes))
    assert producers() == []
    assert src.closed_in is not None and src.closed_in is not threading.current_thread()
    if depth != 64:
        assert src.created < 10  # stopped at its bound, a few items past the consumer


def test_no_thread_before_the_first_item():
    it = io.read_ahead(range(3), depth=1)
    assert producers() == []
    assert next(it) == 0 and len(producers()) == 1
    it.close()


@pytest.mark.parametrize("kw", [dict(depth=0), dict(depth=None, max_bytes=None), dict(max_bytes=0),
                                dict(batch=0), dict(depth=2.5)])
def test_bad_bounds_are_value_errors(kw):
    with pytest.raises(ValueError):
        io.read_ahead(range(3), **kw)


# --- on a real video -------------------------------------------------------------------------------

def scene(n_frames: int):
    y, x = np.mgrid[0:48, 0:64]
    for j in range(n_frames):
        yield np.stack([(x * 4 + j * 5) % 256, (y * 5) % 256, np.full_like(x, 7 * j % 256)], -1).astype(np.uint8)


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    d = tmp_path_factory.mktemp("read_ahead")
    path = io.write_video(d / "v.mp4", scene(40), 30, preset="ultrafast")
    faststart = d / "faststart.mp4"  # index first, so that a cut file still has frames to give
    with av.open(str(path)) as inp, av.open(str(faststart), "w", options={"movflags": "faststart"}) as out:
        vs = out.add_stream_from_template(inp.streams.video[0])
        for p in inp.demux(inp.streams.video[0]):
            if p.size:
                p.stream = vs
                out.mux(p)
    data = faststart.read_bytes()
    (d / "truncated.mp4").write_bytes(data[: len(data) * 6 // 10])
    return path, d / "truncated.mp4"


def test_a_video_read_ahead_gives_the_frames_of_iter_frames(video):
    path, _ = video
    direct = list(io.iter_frames(path, gray=True))
    ahead = list(io.read_ahead(io.iter_frames(path, gray=True), depth=8, max_bytes=5 * 48 * 64, batch=4))
    assert [(j, t) for j, t, _ in ahead] == [(j, t) for j, t, _ in direct] and len(direct) == 40
    for (_, _, a), (_, _, b) in zip(ahead, direct):
        np.testing.assert_array_equal(a, b)


def frames_until_error(frames):
    got = []
    with pytest.raises(HarnessError, match="truncated") as exc:
        for j, _, image in frames:
            got.append((j, image))
    return got, str(exc.value)


def test_a_truncated_video_fails_through_read_ahead_where_it_fails_without(video):
    _, truncated = video
    direct, error = frames_until_error(io.iter_frames(truncated))
    ahead, error_ahead = frames_until_error(io.read_ahead(io.iter_frames(truncated), depth=4))
    assert 0 < len(direct) < 40 and error_ahead == error
    assert [j for j, _ in ahead] == [j for j, _ in direct]
    for (_, a), (_, b) in zip(ahead, direct):
        np.testing.assert_array_equal(a, b)


def test_stopping_early_on_a_video_closes_its_decoder(video):
    path, _ = video
    for j, _, _ in io.read_ahead(io.iter_frames(path), depth=2):
        if j == 3:
            break
    assert producers() == []
