"""Decoding ahead: :func:`read_ahead` runs an iterator in a background thread, into a bounded queue.

PyAV decodes with the GIL released, so a thread that decodes the next frames
while the caller works on the current one overlaps the two; the queue between
them is bounded by a number of items and by the bytes of the numpy arrays
they hold, so that running ahead never holds more than a known amount of
memory.
"""

from __future__ import annotations

import collections
import numbers
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

T = TypeVar("T")

#: Name of the producer threads (a daemon thread each).
THREAD_NAME = "harness-read-ahead"


def read_ahead(items: Iterable[T], depth: int | None = 8, max_bytes: int | None = None, *,
               batch: int = 1) -> Iterator[T]:
    """Iterate over ``items`` while a background thread produces the next ones into a bounded queue.

    ``for j, t_s, image in read_ahead(iter_frames(path, gray=True), depth=8,
    max_bytes=256 << 20)`` decodes up to 8 frames ahead of the loop's body,
    no more than 256 MiB of them waiting.

    Parameters
    ----------
    items : iterable
        The source, e.g. :func:`harness.io.iter_frames`. Only the producer
        thread iterates over it (and closes it): nothing else may use it
        meanwhile.
    depth : int or None
        Most items waiting in the queue (>= 1); None: no bound on the count.
    max_bytes : int or None
        Most bytes of numpy arrays waiting in the queue (>= 1); None: no
        bound on the bytes. An item's bytes are its ``nbytes`` if it is an
        ndarray, or the sum of the ``nbytes`` of the ndarrays among its
        elements if it is a tuple or list (the image of ``(j, t_s, image)``),
        else 0. At least one of ``depth`` and ``max_bytes`` is given (with
        ``depth`` None, items that hold no array are not bounded in number).
    batch : int
        When the consumer has to wait, it is woken once ``batch`` items wait
        (or the queue is full, or the source has ended): one thread switch
        per ``batch`` items when the consumer is faster than the source.

    Yields
    ------
    object
        The items of ``items``, in their order, each once, the same objects (not copies).

    Raises
    ------
    ValueError
        ``depth``, ``max_bytes`` or ``batch`` out of range, or both bounds None.
    BaseException
        Whatever the source raises, at the point where it raised: after the
        items it gave before, the same exception object (its traceback shows
        where, in the producer thread).

    Notes
    -----
    What it guarantees:

    - **Bounds.** At most ``depth`` items wait in the queue, holding at most
      ``max_bytes`` bytes in all; an item larger than ``max_bytes`` waits
      alone (it is queued only into an empty queue). Besides them the
      producer holds the one item it is producing or waiting to queue, and
      the consumer what it keeps: running ahead costs at most ``max_bytes``
      plus one item. An array that is a view counts its own ``nbytes``, not
      its base's.
    - **Errors.** An exception the source raises is raised by the consumer's
      ``next()`` once the items before it have been taken, never earlier.
      One it raises after the point where the consumer stopped is dropped,
      as it would never have been reached; one raised by closing the source
      is raised by ``close()``.
    - **Stopping.** When the consumer stops early (``close()``, a ``with
      contextlib.closing(...)`` block left, or the generator's last
      reference dropped: at once for ``for x in read_ahead(...)`` left by
      ``break``, ``return`` or an exception, whereas a generator kept in a
      variable lives as long as the variable, or a traceback holding its
      frame, hence ``contextlib.closing`` there), the producer stops at its
      next item, the waiting items are dropped, the source is closed *in the
      producer thread* (a generator running in one thread cannot be closed
      from another: :func:`harness.io.iter_frames` closes its file there)
      and the thread is joined before ``close()`` returns: no thread is left
      running. ``close()`` thus waits for the item the source is producing
      (one frame's decoding). The same join ends a complete iteration.
    - **Thread.** One daemon thread (:data:`THREAD_NAME`), started at the
      first ``next()``: a generator never iterated starts none.
    """
    for name, value in (("depth", depth), ("max_bytes", max_bytes)):
        if value is not None and (not isinstance(value, numbers.Integral) or value < 1):
            raise ValueError(f"{name} must be an integer >= 1 or None, not {value!r}")
    if depth is None and max_bytes is None:
        raise ValueError("give depth or max_bytes (or both): the queue must be bounded")
    if not isinstance(batch, numbers.Integral) or batch < 1:
        raise ValueError(f"batch must be an integer >= 1, not {batch!r}")
    return _consume(iter(items), _Queue(depth, max_bytes, batch))


def _nbytes(item) -> int:
    """Bytes of the numpy arrays ``item`` holds: its own, or those among its elements (tuple or list)."""
    if isinstance(item, np.ndarray):
        return item.nbytes
    if isinstance(item, (tuple, list)):
        return sum(x.nbytes for x in item if isinstance(x, np.ndarray))
    return 0


@dataclass(frozen=True)
class _Failure:
    """The exception that ended the source; ``closing`` when its ``close()`` raised it."""

    exc: BaseException
    closing: bool = False


_END = object()  # the source is exhausted


class _Queue:
    """What the producer thread and the consumer share: the waiting items, their bytes, how the source ended."""

    def __init__(self, depth: int | None, max_bytes: int | None, batch: int):
        self._depth, self._max_bytes, self._batch = depth, max_bytes, batch
        lock = threading.Lock()
        self._readable = threading.Condition(lock)  # the consumer waits here
        self._writable = threading.Condition(lock)  # the producer waits here
        self._items: collections.deque = collections.deque()  # (item, nbytes), oldest first
        self._nbytes = 0
        self._pending: int | None = None  # nbytes of the item the producer waits to queue
        self._stopped = False             # the consumer has stopped
        self.end: _Failure | object | None = None  # once the producer is done: _END or a _Failure

    def _fits(self, size: int) -> bool:
        if not self._items:
            return True
        return ((self._depth is None or len(self._items) < self._depth)
                and (self._max_bytes is None or self._nbytes + size <= self._max_bytes))

    def _ready(self) -> bool:
        """Whether the consumer takes what waits: a batch, everything the queue can hold, or the end."""
        return (len(self._items) >= self._batch or self.end is not None
                or (bool(self._items) and self._pending is not None))

    def put(self, item) -> bool:
        """Producer: queue ``item`` once it fits; False, dropping it, when the consumer has stopped."""
        size = _nbytes(item)
        with self._writable:
            if not self._stopped and not self._fits(size):
                self._pending = size
                self._readable.notify()  # a consumer waiting for a whole batch takes what there is
                self._writable.wait_for(lambda: self._stopped or self._fits(size))
                self._pending = None
            if self._stopped:
                return False
            self._items.append((item, size))
            self._nbytes += size
            if self._ready():
                self._readable.notify()
            return True

    def finish(self, end) -> None:
        """Producer: the source is done (``_END`` or a ``_Failure``)."""
        with self._readable:
            self.end = end
            self._readable.notify()

    def get(self):
        """Consumer: the next item, else (the items all taken) ``_END`` or the ``_Failure``."""
        with self._readable:
            self._readable.wait_for(self._ready)
            if not self._items:
                return self.end
            item, size = self._items.popleft()
            self._nbytes -= size
            if self._pending is not None and self._fits(self._pending):
                self._writable.notify()
            return item

    def stop(self) -> None:
        """Consumer: no more items are wanted; those waiting are dropped and the producer released."""
        with self._writable:
            self._stopped = True
            self._items.clear()
            self._nbytes = 0
            self._writable.notify()


def _produce(source: Iterator, queue: _Queue) -> None:
    """The producer thread: ``source`` into ``queue`` until it ends or the consumer stops, then close it."""
    end: _Failure | object = _END
    try:
        for item in source:
            if not queue.put(item):
                break
    except BaseException as exc:  # handed to the consumer, after the items before it
        end = _Failure(exc)
    try:
        close = getattr(source, "close", None)
        if close is not None:
            close()
    except BaseException as exc:
        if end is _END:
            end = _Failure(exc, closing=True)
    queue.finish(end)


def _consume(source: Iterator[T], queue: _Queue) -> Iterator[T]:
    """The consumer's side: start the producer, hand its items over, stop and join it when done."""
    producer = threading.Thread(target=_produce, args=(source, queue), name=THREAD_NAME, daemon=True)
    producer.start()
    reached_end = False
    try:
        while True:
            item = queue.get()
            if item is _END or isinstance(item, _Failure):
                reached_end = True
                if item is _END:
                    return
                raise item.exc
            yield item
            del item  # hold nothing the caller has let go of while waiting for the next one
    finally:
        queue.stop()
        producer.join()
        end = queue.end
        if not reached_end and isinstance(end, _Failure) and end.closing:
            raise end.exc
