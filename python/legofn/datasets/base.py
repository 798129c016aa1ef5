"""What every loader returns: a Dataset of Frames."""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np


@dataclasses.dataclass
class Frame:
    """One LiDAR sweep, with NaN/inf points already dropped (and counted)."""

    points: np.ndarray  # (N, 3) float64, metres, sensor frame
    intensity: np.ndarray | None  # (N,) float32
    ring: np.ndarray | None  # (N,) int32 laser index
    time: np.ndarray | None  # (N,) float32 seconds since the sweep's first point
    timestamp: float  # seconds
    index: int
    source: str  # file (or bag/capture) the frame came from, for messages
    num_invalid: int = 0  # NaN/inf points dropped

    def __len__(self) -> int:
        return len(self.points)


class Dataset(abc.ABC):
    """A sequence of frames. Subclasses set `loader` and implement __len__ and _frame."""

    loader: str = "?"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.name = self.path.stem if self.path.is_file() else self.path.name
        self.gt_poses: np.ndarray | None = None  # (M, 4, 4) T_lidar0_lidar
        self.gt_source: str | None = None

    @abc.abstractmethod
    def __len__(self) -> int: ...

    @abc.abstractmethod
    def _frame(self, index: int) -> Frame: ...

    @property
    @abc.abstractmethod
    def timestamps(self) -> np.ndarray:
        """(M,) seconds, one per frame."""

    @property
    def duration_s(self) -> float:
        stamps = self.timestamps
        return float(stamps[-1] - stamps[0]) if len(stamps) else 0.0

    def __getitem__(self, index: int) -> Frame:
        n = len(self)
        if not -n <= index < n:
            raise IndexError(f"frame {index} of {n}")
        return self._frame(index % n)

    def __iter__(self) -> Iterator[Frame]:
        return self.frames(range(len(self)))

    def frames(self, indices: Iterable[int]) -> Iterator[Frame]:
        """The frames at increasing `indices` (loaders that can only stream override this)."""
        for i in indices:
            yield self[i]

    def _describe(self) -> dict:
        """Loader-specific entries for describe()."""
        return {}

    def sample_frames(self, count: int = 5) -> list[Frame]:
        """Up to `count` frames spread evenly over the sequence (first and last included)."""
        n = len(self)
        indices = sorted({round(i) for i in np.linspace(0, n - 1, min(count, n))}) if n else []
        return list(self.frames(indices))

    def describe(self, frames: list[Frame] | None = None) -> dict:
        """What `legofn info` prints: metadata plus statistics over sampled `frames`."""
        frames = self.sample_frames() if frames is None else frames
        counts = [len(f) for f in frames] or [0]
        info = {
            "path": str(self.path),
            "loader": self.loader,
            "name": self.name,
            "frames": len(self),
            "duration_s": self.duration_s,
            "ground_truth": self.gt_source,
            "sampled_frames": [f.index for f in frames],
            "points_per_scan": {
                "min": int(min(counts)),
                "median": int(np.median(counts)),
                "max": int(max(counts)),
            },
            "invalid_points": int(sum(f.num_invalid for f in frames)),
            "fields": {
                "intensity": any(f.intensity is not None for f in frames),
                "ring": any(f.ring is not None for f in frames),
                "time": any(f.time is not None for f in frames),
            },
        }
        info.update(self._describe())
        return info
