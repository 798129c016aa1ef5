"""Trajectory files: KITTI (12 numbers per line: the 3x4 [R|t] row-major) and TUM
(timestamp tx ty tz qx qy qz qw), read into and written from legofn.trajectory.Trajectory."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import IO

import numpy as np

from legofn.errors import InputError
from legofn.geometry import quaternion_to_rotation, rotation_to_quaternion
from legofn.io._atomic import atomic_open
from legofn.trajectory import Trajectory

_SEPARATORS = re.compile(r"[,\s]+")
_ORTHONORMAL_TOL = 1e-2  # loose: text files round rotations to a few digits


def read_poses(path: str | os.PathLike, format: str | None = None) -> Trajectory:
    """Reads a KITTI or TUM trajectory; the format is told by the numbers per line unless given.
    Comma or whitespace separated; blank lines and '#' comments are skipped."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if line and not line.startswith("#"):
            rows.append((number, [w for w in _SEPARATORS.split(line) if w]))
    if not rows:
        raise InputError(path, "trajectory file has no poses")
    if format is None:
        format = {12: "kitti", 8: "tum"}.get(len(rows[0][1]))
        if format is None:
            raise InputError(
                path,
                f"line {rows[0][0]}: expected 12 numbers (KITTI 3x4 pose) or "
                f"8 (TUM: t x y z qx qy qz qw), got {len(rows[0][1])}",
            )
    width = {"kitti": 12, "tum": 8}[format]
    values = np.empty((len(rows), width))
    for i, (number, words) in enumerate(rows):
        if len(words) != width:
            raise InputError(
                path, f"line {number}: expected {width} numbers ({format} format), got {len(words)}"
            )
        try:
            values[i] = [float(w) for w in words]
        except ValueError:
            raise InputError(path, f"line {number}: not a number in '{' '.join(words)}'") from None
        if not np.all(np.isfinite(values[i])):
            raise InputError(path, f"line {number}: NaN or infinite value")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    if format == "kitti":
        poses[:, :3, :] = values.reshape(-1, 3, 4)
        stamps = None
    else:
        stamps = values[:, 0]
        poses[:, :3, 3] = values[:, 1:4]
        norms = np.linalg.norm(values[:, 4:8], axis=1)
        bad = np.flatnonzero(norms < 1e-6)
        if bad.size:
            raise InputError(path, f"line {rows[bad[0]][0]}: quaternion has zero length")
        poses[:, :3, :3] = quaternion_to_rotation(values[:, 4:8])
    error = np.abs(np.einsum("nji,njk->nik", poses[:, :3, :3], poses[:, :3, :3]) - np.eye(3))
    bad = np.flatnonzero(error.max(axis=(1, 2)) > _ORTHONORMAL_TOL)
    if bad.size:
        raise InputError(path, f"line {rows[bad[0]][0]}: rotation is not orthonormal")
    return Trajectory.from_matrices(poses, stamps, format)


def _kitti_line(T: np.ndarray) -> str:
    return " ".join(f"{v:.9e}" for v in np.asarray(T)[:3, :4].ravel()) + "\n"


def _tum_line(timestamp: float, T: np.ndarray) -> str:
    T = np.asarray(T)
    q = rotation_to_quaternion(T[:3, :3])[0]
    return f"{timestamp:.9f} " + " ".join(f"{v:.9f}" for v in (*T[:3, 3], *q)) + "\n"


def _check_poses(poses: np.ndarray) -> np.ndarray:
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 3 or poses.shape[1:] not in ((4, 4), (3, 4)):
        raise ValueError(f"expected (M, 4, 4) or (M, 3, 4) poses, got shape {poses.shape}")
    return poses


def write_poses_kitti(path: str | os.PathLike, poses: np.ndarray) -> None:
    """Writes (M, 4, 4) poses as a KITTI file, atomically."""
    poses = _check_poses(poses)
    with atomic_open(path) as f:
        f.writelines(_kitti_line(T) for T in poses)


def write_poses_tum(path: str | os.PathLike, timestamps: np.ndarray, poses: np.ndarray) -> None:
    """Writes (M,) timestamps [s] and (M, 4, 4) poses as a TUM file, atomically."""
    poses = _check_poses(poses)
    timestamps = np.asarray(timestamps, dtype=float).ravel()
    if len(timestamps) != len(poses):
        raise ValueError(f"{len(timestamps)} timestamps for {len(poses)} poses")
    with atomic_open(path) as f:
        f.writelines(_tum_line(t, T) for t, T in zip(timestamps, poses, strict=True))


def write_trajectory(
    path: str | os.PathLike, trajectory: Trajectory, format: str | None = None
) -> None:
    """Writes a trajectory as KITTI or TUM, atomically; by default in the format it was read
    from, else TUM when it has stamps and KITTI when not."""
    if format is None:
        format = trajectory.format or ("kitti" if trajectory.stamps_s is None else "tum")
    if format == "kitti":
        write_poses_kitti(path, trajectory.poses)
    elif format == "tum":
        if trajectory.stamps_s is None:
            raise ValueError("a TUM file needs stamps: the trajectory has none")
        write_poses_tum(path, trajectory.stamps_s, trajectory.poses)
    else:
        raise ValueError(f"unknown trajectory format {format!r} (kitti or tum)")


class TrajectoryWriter:
    """Appends one pose at a time to a KITTI and/or a TUM file, flushing each line, so that an
    interrupted run leaves valid files with every pose computed so far.

        with TrajectoryWriter(out / "poses_kitti.txt", out / "poses_tum.txt") as w:
            w.write(timestamp_s, T_lidar0_lidar)
    """

    def __init__(
        self, path_kitti: str | os.PathLike | None, path_tum: str | os.PathLike | None = None
    ):
        self._files: list[tuple[IO[str], bool]] = []
        self.count = 0
        try:
            for path, is_tum in ((path_kitti, False), (path_tum, True)):
                if path is not None:
                    self._files.append((open(path, "w", encoding="utf-8"), is_tum))  # noqa: SIM115
        except OSError as e:
            self.close()
            raise InputError(e.filename, f"cannot write: {e.strerror}") from None

    def write(self, timestamp: float, T: np.ndarray) -> None:
        T = np.asarray(T, dtype=float)
        if T.shape not in ((4, 4), (3, 4)):
            raise ValueError(f"expected a 4x4 pose, got shape {T.shape}")
        for f, is_tum in self._files:
            # One write() per line, then flush: a crash cuts the file between lines.
            f.write(_tum_line(timestamp, T) if is_tum else _kitti_line(T))
            f.flush()
        self.count += 1

    def close(self) -> None:
        for f, _ in self._files:
            f.close()
        self._files = []

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
