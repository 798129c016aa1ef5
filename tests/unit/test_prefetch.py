"""The background loader of `legofn run`: same frames in the same order, errors raised where
they happened, a bounded look-ahead and a clean stop when the consumer quits early."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from legofn.datasets.base import Dataset, Frame
from legofn.datasets.prefetch import Prefetcher
from legofn.errors import InputError


class Counting(Dataset):
    """Frames whose single point encodes their index; records which frames were loaded."""

    loader = "test"

    def __init__(self, n: int, fail_at: int | None = None, delay_s: float = 0.0):
        super().__init__("counting")
        self.n, self.fail_at, self.delay_s = n, fail_at, delay_s
        self.loaded: list[int] = []
        self.threads: set[str] = set()

    def __len__(self) -> int:
        return self.n

    @property
    def timestamps(self) -> np.ndarray:
        return np.arange(self.n, dtype=float)

    def _frame(self, index: int) -> Frame:
        time.sleep(self.delay_s)
        self.threads.add(threading.current_thread().name)
        if index == self.fail_at:
            raise InputError(f"scan{index}.bin", "truncated")
        self.loaded.append(index)
        return Frame(np.full((1, 3), float(index)), None, None, None, float(index), index, "")


def test_frames_arrive_in_order_and_are_loaded_off_the_main_thread():
    data = Counting(50)
    with Prefetcher(data, range(3, 40, 2)) as frames:
        got = [int(f.points[0, 0]) for f in frames]
    assert got == list(range(3, 40, 2))
    assert threading.current_thread().name not in data.threads


def test_a_loader_error_is_raised_at_its_frame():
    data = Counting(20, fail_at=7)
    seen = []
    with pytest.raises(InputError, match="truncated"), Prefetcher(data, range(20)) as frames:
        for f in frames:
            seen.append(f.index)
    assert seen == list(range(7))  # every frame before the bad one was delivered


def test_look_ahead_is_bounded_and_an_early_stop_ends_the_loader():
    data = Counting(1000)
    prefetch = Prefetcher(data, range(1000), depth=2)
    it = iter(prefetch)
    assert next(it).index == 0
    time.sleep(0.3)  # time for the loader to run ahead as far as it may
    # One frame consumed, two queued, one held by the loader waiting for room: at most 4.
    assert len(data.loaded) <= 4
    prefetch.close()
    assert not prefetch._thread.is_alive()
    assert len(data.loaded) <= 4


def test_depth_must_be_positive():
    with pytest.raises(ValueError):
        Prefetcher(Counting(1), range(1), depth=0)
