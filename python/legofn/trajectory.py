"""A trajectory: N poses T_world_body with optional time stamps, the one type that the
trajectory files (legofn.io) are read into and that the evaluation (legofn.eval) works on.

Ground truth from GNSS has positions only; estimates from `legofn run` and KITTI ground truth
have full poses. Every metric says which of the two it needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """N poses T_world_body, as positions (N, 3) and rotations (N, 3, 3) or None, with
    stamps (N,) in seconds or None. `format` is the file format it was read from, if any."""

    positions_m: np.ndarray
    rotations: np.ndarray | None = None
    stamps_s: np.ndarray | None = None
    format: str | None = None

    def __post_init__(self) -> None:
        p = np.asarray(self.positions_m, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"positions must be (N, 3), got {p.shape}")
        object.__setattr__(self, "positions_m", p)
        if self.rotations is not None:
            r = np.asarray(self.rotations, dtype=float)
            if r.shape != (len(p), 3, 3):
                raise ValueError(f"rotations must be ({len(p)}, 3, 3), got {r.shape}")
            object.__setattr__(self, "rotations", r)
        if self.stamps_s is not None:
            s = np.asarray(self.stamps_s, dtype=float).reshape(-1)
            if len(s) != len(p):
                raise ValueError(f"{len(s)} stamps for {len(p)} poses")
            object.__setattr__(self, "stamps_s", s)

    @classmethod
    def from_matrices(
        cls, T: np.ndarray, stamps_s: np.ndarray | None = None, format: str | None = None
    ) -> Trajectory:
        """From (N, 4, 4) or (N, 3, 4) homogeneous poses."""
        T = np.asarray(T, dtype=float)
        if T.ndim != 3 or T.shape[1:] not in ((4, 4), (3, 4)):
            raise ValueError(f"poses must be (N, 4, 4) or (N, 3, 4), got {T.shape}")
        return cls(T[:, :3, 3].copy(), T[:, :3, :3].copy(), stamps_s, format)

    def __len__(self) -> int:
        return len(self.positions_m)

    @property
    def has_orientation(self) -> bool:
        return self.rotations is not None

    @property
    def poses(self) -> np.ndarray:
        """(N, 4, 4) homogeneous poses (see matrices())."""
        return self.matrices()

    @property
    def timestamps(self) -> np.ndarray | None:
        """(N,) stamps in seconds, or None (KITTI files carry none)."""
        return self.stamps_s

    def matrices(self) -> np.ndarray:
        """(N, 4, 4) homogeneous poses; rotations are identity for a position-only trajectory."""
        T = np.tile(np.eye(4), (len(self), 1, 1))
        if self.rotations is not None:
            T[:, :3, :3] = self.rotations
        T[:, :3, 3] = self.positions_m
        return T

    def subset(self, index: np.ndarray) -> Trajectory:
        index = np.asarray(index, dtype=int)
        return Trajectory(
            self.positions_m[index],
            None if self.rotations is None else self.rotations[index],
            None if self.stamps_s is None else self.stamps_s[index],
        )

    def transformed(self, R: np.ndarray, t: np.ndarray, scale: float = 1.0) -> Trajectory:
        """Applies x -> scale * R x + t to every pose (left-multiplication by a Sim(3))."""
        positions = scale * self.positions_m @ R.T + t
        rotations = None if self.rotations is None else np.einsum("ij,njk->nik", R, self.rotations)
        return Trajectory(positions, rotations, self.stamps_s)

    def position_only(self) -> Trajectory:
        return Trajectory(self.positions_m, None, self.stamps_s)


def cumulative_distance_m(positions_m: np.ndarray) -> np.ndarray:
    """Distance travelled from the first position to each position (N,), starting at 0."""
    steps = np.linalg.norm(np.diff(positions_m, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def path_length_m(positions_m: np.ndarray) -> float:
    """Length of the polyline through the positions (Table 1's path length)."""
    if len(positions_m) < 2:
        return 0.0
    return float(cumulative_distance_m(positions_m)[-1])
