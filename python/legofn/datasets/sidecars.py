"""Files beside the scans: times.txt, ground-truth poses, KITTI calib.txt."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.io import read_poses

GT_NAMES = ("poses.txt", "gt.txt", "groundtruth.txt", "gt_poses.txt", "poses_gt.txt")
TIMES_NAMES = ("times.txt", "timestamps.txt")
DEFAULT_SCAN_PERIOD_S = 0.1
# Digits of a time in the file names: unix ms, unix us; ns (17-18 digits: GPS-based epochs).
_STEM_UNITS_S = {13: 1e-3, 16: 1e-6, 17: 1e-9, 18: 1e-9, 19: 1e-9}
_GT_MATCH_TOLERANCE_S = 0.02


def stem_numbers(files: Sequence[Path]) -> np.ndarray | None:
    """Integer file names (000042.bin -> 42), or None if any name is not an integer."""
    stems = [f.stem for f in files]
    if not all(s.isdigit() for s in stems):
        return None
    return np.array([int(s) for s in stems], dtype=np.int64)


def stem_timestamps(files: Sequence[Path]) -> np.ndarray | None:
    """Unix times in the file names (ms/us/ns digits or decimal seconds), else None."""
    stems = [f.stem for f in files]
    lengths = {len(s) for s in stems}
    if all(s.isdigit() for s in stems) and len(lengths) == 1 and min(lengths) in _STEM_UNITS_S:
        return np.array([int(s) for s in stems], dtype=np.float64) * _STEM_UNITS_S[min(lengths)]
    try:
        values = np.array([float(s) for s in stems])
    except ValueError:
        return None
    return values if all("." in s for s in stems) and values.min() > 1e8 else None


def find_sidecar(folders: Sequence[Path], names: Sequence[str]) -> Path | None:
    for folder in folders:
        for name in names:
            if (folder / name).is_file():
                return folder / name
    return None


def find_times_file(folders: Sequence[Path]) -> Path | None:
    """times.txt, or the one *times.txt file of a folder (e.g. KITTI_00_gt_times.txt)."""
    found = find_sidecar(folders, TIMES_NAMES)
    if found:
        return found
    for folder in folders:
        candidates = sorted(folder.glob("*times.txt"))
        if len(candidates) == 1:
            return candidates[0]
    return None


def _lines(path: Path) -> list[str]:
    try:
        return path.read_text(errors="replace").splitlines()
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None


def read_times(path: Path) -> np.ndarray:
    """One time [s] per line (the first column)."""
    values = []
    for number, line in enumerate(_lines(path), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        try:
            values.append(float(line.replace(",", " ").split()[0]))
        except ValueError:
            raise InputError(path, f"line {number}: not a time in seconds: '{line}'") from None
    return np.array(values)


def per_frame(values: np.ndarray, numbers: np.ndarray | None, count: int, path: Path, what: str):
    """Rows of `values` for the scans: all of them if the counts agree, else the rows the
    scans' file numbers name (a folder holding a few scans of a longer sequence)."""
    if len(values) == count:
        return values
    if numbers is not None and count and numbers.max() < len(values):
        return values[numbers]
    raise InputError(path, f"has {len(values)} {what} for {count} scans")


def timestamps_for(files: Sequence[Path], folders: Sequence[Path]) -> tuple[np.ndarray, str]:
    """Per-scan times [s] and where they came from."""
    times_file = find_times_file(folders)
    if times_file is not None:
        values = per_frame(
            read_times(times_file), stem_numbers(files), len(files), times_file, "times"
        )
        return values, times_file.name
    stamps = stem_timestamps(files)
    if stamps is not None:
        return stamps, "file names"
    return np.arange(len(files)) * DEFAULT_SCAN_PERIOD_S, "none, 10 Hz assumed"


def read_kitti_calib_tr(path: Path) -> np.ndarray:
    """T_cam0_velo (`Tr:` or `Tr_velo_to_cam:`) of a KITTI calib.txt as 4x4."""
    for number, line in enumerate(_lines(path), start=1):
        key, _, rest = line.partition(":")
        if key.strip() in ("Tr", "Tr_velo_to_cam"):
            try:
                values = np.array([float(v) for v in rest.split()])
            except ValueError:
                values = np.array([])
            if values.size != 12:
                raise InputError(path, f"line {number}: Tr needs 12 numbers")
            T = np.eye(4)
            T[:3, :] = values.reshape(3, 4)
            return T
    raise InputError(path, "no Tr line (velodyne to camera transform)")


def ground_truth(
    gt_path: Path,
    files: Sequence[Path] | None,
    timestamps: np.ndarray,
    T_cam_lidar: np.ndarray | None = None,
) -> np.ndarray:
    """Ground-truth poses T_lidar0_lidar, one per scan.

    KITTI files are matched to scans by count or by file number, TUM files by time. KITTI's
    own poses are of the left camera: with T_cam_lidar (calib.txt) the LiDAR pose is
    inv(Tr) P Tr. Then everything is expressed in the first scan's LiDAR frame."""
    trajectory = read_poses(gt_path)
    count = len(timestamps)
    if trajectory.timestamps is None:
        numbers = None if files is None else stem_numbers(files)
        poses = per_frame(trajectory.poses, numbers, count, gt_path, "poses")
    else:
        order = np.argsort(trajectory.timestamps)
        stamps = trajectory.timestamps[order]
        after = np.searchsorted(stamps, timestamps).clip(0, len(stamps) - 1)
        before = (after - 1).clip(0)
        closer = np.abs(stamps[before] - timestamps) <= np.abs(stamps[after] - timestamps)
        nearest = np.where(closer, before, after)
        gap = np.abs(stamps[nearest] - timestamps)
        if gap.max() > _GT_MATCH_TOLERANCE_S:
            worst = int(np.argmax(gap))
            raise InputError(
                gt_path,
                f"no pose within {_GT_MATCH_TOLERANCE_S * 1e3:.0f} ms of "
                f"scan {worst} (t = {timestamps[worst]:.3f} s)",
            )
        poses = trajectory.poses[order][nearest]
    if T_cam_lidar is not None:
        poses = np.linalg.inv(T_cam_lidar) @ poses @ T_cam_lidar
    return np.linalg.inv(poses[0]) @ poses
