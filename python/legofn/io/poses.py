"""Trajectory files: KITTI (12 numbers per line: the 3x4 [R|t] row-major) and TUM
(timestamp tx ty tz qx qy qz qw). Poses are (M, 4, 4) homogeneous T_world_sensor."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import IO, NamedTuple

import numpy as np

from legofn.errors import InputError
from legofn.io._atomic import atomic_open

_SEPARATORS = re.compile(r"[,\s]+")
_ORTHONORMAL_TOL = 1e-2  # loose: text files round rotations to a few digits


class Trajectory(NamedTuple):
    poses: np.ndarray  # (M, 4, 4)
    timestamps: np.ndarray | None  # (M,) s; None for KITTI files
    format: str  # "kitti" or "tum"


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
        poses[:, :3, :3] = quaternion_to_rotation(values[:, 4:8] / norms[:, None])
    error = np.abs(np.einsum("nji,njk->nik", poses[:, :3, :3], poses[:, :3, :3]) - np.eye(3))
    bad = np.flatnonzero(error.max(axis=(1, 2)) > _ORTHONORMAL_TOL)
    if bad.size:
        raise InputError(path, f"line {rows[bad[0]][0]}: rotation is not orthonormal")
    return Trajectory(poses, stamps, format)


def quaternion_to_rotation(q_xyzw: np.ndarray) -> np.ndarray:
    """(M, 4) unit quaternions (x, y, z, w) -> (M, 3, 3) rotation matrices."""
    x, y, z, w = np.moveaxis(np.asarray(q_xyzw, dtype=float), -1, 0)
    return np.stack(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    ).transpose(2, 0, 1)


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations -> (M, 4) unit quaternions (x, y, z, w) with w >= 0."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    q = np.array([_quaternion(r) for r in R]).reshape(-1, 4)
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    # Shepperd's method: divide by the largest of 4w^2, 4x^2, 4y^2, 4z^2 (stable near 180 deg).
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace >= max(r[0, 0], r[1, 1], r[2, 2]):
        s = 2.0 * np.sqrt(1.0 + trace)
        return ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4)
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
    q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
    q[i], q[j], q[k] = s / 4, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s
    return tuple(q)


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
