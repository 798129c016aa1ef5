"""Folders of scan files (PCD, PLY, KITTI/NCLT .bin, .npy, .feather), one scan per file, or a
single scan file. Sidecars (times.txt, poses.txt, calib.txt) may sit beside the scans or one
folder up (KITTI: sequences/00/velodyne/*.bin with sequences/00/times.txt)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from legofn.datasets import sidecars
from legofn.datasets.base import Dataset, Frame
from legofn.datasets.fields import frame_from_fields
from legofn.errors import InputError
from legofn.io import Fields, read_pcd_header, read_points

SUFFIX_FORMATS = {
    ".bin": "kitti",
    ".pcd": "pcd",
    ".ply": "ply",
    ".npy": "npy",
    ".feather": "feather",
}
FORMAT_SUFFIXES = {"nclt": ".bin"} | {f: s for s, f in SUFFIX_FORMATS.items()}
SCAN_SUBFOLDERS = ("velodyne", "velodyne_points", "velodyne_sync", "lidar", "scans", "pcd")


def _natural_key(path: Path) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def scan_files(folder: Path) -> dict[str, list[Path]]:
    """The folder's scan files by suffix, in natural order (2.pcd before 10.pcd)."""
    found: dict[str, list[Path]] = {}
    for p in folder.iterdir():
        suffix = p.suffix.lower()
        if p.is_file() and suffix in SUFFIX_FORMATS and not p.name.startswith("."):
            if suffix == ".feather" and not _feather_has_points(p):
                continue  # e.g. Argoverse's pose and calibration tables beside the sweeps
            found.setdefault(suffix, []).append(p)
    return {s: sorted(files, key=_natural_key) for s, files in found.items()}


def find_scan_folder(path: Path) -> tuple[Path, dict[str, list[Path]]] | None:
    """`path` itself if it holds scans, else its scan subfolder (velodyne/, Scans/, or the only
    subfolder holding scans)."""
    files = scan_files(path)
    if files:
        return path, files
    subfolders = sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith("."))
    with_scans = [(p, f) for p in subfolders if (f := scan_files(p))]
    for p, f in with_scans:
        if p.name.lower() in SCAN_SUBFOLDERS:
            return p, f
    return with_scans[0] if len(with_scans) == 1 else None


def _feather_has_points(path: Path) -> bool:
    try:
        from pyarrow import ipc

        names = ipc.open_file(path).schema.names
    except Exception:  # unreadable or pyarrow missing: let the reader report it
        return True
    return {"x", "y", "z"} <= set(names)


class ScanFolder(Dataset):
    """One scan per file; `format` names the file layout (kitti, nclt, pcd, ply, npy, feather)."""

    def __init__(self, path: Path, files: list[Path], format: str, gt: Path | None = None):
        super().__init__(path)
        self.loader = format
        self.files = files
        scan_dir = files[0].parent
        # KITTI keeps times.txt and calib.txt beside velodyne/, whichever of the two was given.
        in_subfolder = scan_dir != path or scan_dir.name.lower() in SCAN_SUBFOLDERS
        self.sidecar_folders = [scan_dir] + ([scan_dir.parent] if in_subfolder else [])
        if path.is_file():
            self.name = path.stem
        self._timestamps, self.timestamps_source = sidecars.timestamps_for(
            files, self.sidecar_folders
        )
        gt = gt or self._find_gt()
        if gt is not None:
            self.gt_poses = sidecars.ground_truth(
                gt, files, self._timestamps, self._T_cam_lidar(gt)
            )
            self.gt_source = str(gt)

    def _find_gt(self) -> Path | None:
        return sidecars.find_sidecar(self.sidecar_folders, sidecars.GT_NAMES)

    def _T_cam_lidar(self, gt: Path) -> np.ndarray | None:
        """Only KITTI ground truth is in a camera frame (told by a calib.txt beside it)."""
        return None

    def __len__(self) -> int:
        return len(self.files)

    @property
    def timestamps(self) -> np.ndarray:
        return self._timestamps

    def _fields(self, index: int) -> Fields:
        layout = self.loader if self.loader in ("kitti", "nclt") else None
        return read_points(self.files[index], layout)

    def _frame(self, index: int) -> Frame:
        fields = self._fields(index)
        return frame_from_fields(fields, index, self._timestamps[index], str(self.files[index]))

    def count_points(self) -> list[int]:
        """Points in every scan, from headers or sizes where the format allows (cheap)."""
        if self.loader == "pcd":
            return [read_pcd_header(f).points for f in self.files]
        if self.loader in ("kitti", "nclt"):
            size = 16 if self.loader == "kitti" else 8
            return [f.stat().st_size // size for f in self.files]
        return [len(self[i]) for i in range(len(self))]

    def _describe(self) -> dict:
        return {"scan_folder": str(self.files[0].parent), "timestamps": self.timestamps_source}


def open_scan_folder(path: Path, format: str | None, gt: Path | None) -> ScanFolder:
    if path.is_file():
        files, suffix = [path], path.suffix.lower()
    else:
        found = find_scan_folder(path)
        if found is None:
            raise InputError(
                path, "folder holds no scans (.bin, .pcd, .ply, .npy, .feather), bags or captures"
            )
        folder, by_suffix = found
        suffix = FORMAT_SUFFIXES[format] if format else _only_kind(folder, by_suffix)
        files = by_suffix.get(suffix)
        if not files:
            raise InputError(folder, f"holds no {suffix} scans")
    if format is None:
        format = _bin_layout(files[0]) if suffix == ".bin" else SUFFIX_FORMATS[suffix]
    return _make(path, files, format, gt)


def _only_kind(folder: Path, by_suffix: dict[str, list[Path]]) -> str:
    if len(by_suffix) > 1:
        kinds = sorted(by_suffix)
        choices = "|".join(SUFFIX_FORMATS[s] for s in kinds)
        raise InputError(
            folder, f"holds {' and '.join(kinds)} scans: choose with --format {choices}"
        )
    return next(iter(by_suffix))


def _bin_layout(path: Path) -> str:
    """kitti or nclt, decided by the first file's content (see legofn.io.scans.read_bin)."""
    fields = read_points(path)
    return "nclt" if "ring" in fields else "kitti"


def _make(path: Path, files: list[Path], format: str, gt: Path | None) -> ScanFolder:
    if format == "kitti":
        from legofn.datasets.kitti import KittiFolder

        return KittiFolder(path, files, format, gt)
    if format == "feather":
        from legofn.datasets.av2 import FeatherFolder

        return FeatherFolder(path, files, format, gt)
    return ScanFolder(path, files, format, gt)
