"""Loading the next scans while the current one is processed.

The pipeline's C++ `process` releases the GIL, so a thread that reads and decodes the following
scans meanwhile hides the loading time (on a 16-beam sensor it was ~10 % of the wall time). The
queue is bounded (`depth` scans), so memory stays a few scans whatever the sequence length, and
the frames arrive in order. An exception in the loader is raised in the consumer at the frame
where it happened, as without prefetching.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterable, Iterator

from legofn.datasets.base import Dataset, Frame

_END = object()
_POLL_S = 0.1  # how often a blocked loader checks whether the consumer has gone


class Prefetcher:
    """Iterates `dataset.frames(indices)` (streaming loaders included) `depth` frames ahead.

    with Prefetcher(dataset, range(n)) as frames:
        for frame in frames: ...
    """

    def __init__(self, dataset: Dataset, indices: Iterable[int], depth: int = 2):
        if depth < 1:
            raise ValueError("prefetch depth must be >= 1")
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._load, args=(dataset, list(indices)), name="legofn-prefetch", daemon=True
        )
        self._thread.start()

    def _load(self, dataset: Dataset, indices: list[int]) -> None:
        try:
            for frame in dataset.frames(indices):
                if not self._put(frame) or self._stop.is_set():
                    return
            self._put(_END)
        except BaseException as e:  # handed to the consumer, raised there
            self._put(e)

    def _put(self, item) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=_POLL_S)
                return True
            except queue.Full:
                continue
        return False

    def __iter__(self) -> Iterator[Frame]:
        while True:
            item = self._queue.get()
            if item is _END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item

    def close(self) -> None:
        """Stops the loader (it may be blocked on a full queue) and waits for it."""
        self._stop.set()
        while self._thread.is_alive():
            try:
                self._queue.get_nowait()
            except queue.Empty:
                pass
            self._thread.join(timeout=_POLL_S)

    def __enter__(self) -> Prefetcher:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
