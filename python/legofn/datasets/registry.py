"""The loader registry: open_dataset picks a loader from the path, or `format` forces one."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

from legofn.datasets.base import Dataset
from legofn.errors import InputError


@dataclasses.dataclass(frozen=True)
class Loader:
    name: str
    description: str
    probe: Callable[[Path], bool]  # does this loader read `path`?
    open: Callable[..., Dataset]  # (path, format, topic, gt) -> Dataset


def _open_rosbag(path, format, topic, gt):
    from legofn.datasets.rosbag import open_bag

    return open_bag(path, topic, gt)


def _open_pcap(path, format, topic, gt):
    from legofn.datasets.pcap import open_pcap

    return open_pcap(path, format, gt)


def _open_folder(path, format, topic, gt):
    from legofn.datasets.folder import open_scan_folder

    return open_scan_folder(path, format, gt)


def _is_bag(path: Path) -> bool:
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in (".bag", ".db3", ".mcap")


def _is_pcap(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in (".pcap", ".pcapng")


def _is_scans(path: Path) -> bool:
    return path.is_dir() or path.suffix.lower() in (".bin", ".pcd", ".ply", ".npy", ".feather")


LOADERS = [
    Loader("rosbag", "ROS 1 .bag, ROS 2 bag folder (sqlite3 or mcap)", _is_bag, _open_rosbag),
    Loader("pcap", "Velodyne or Ouster packet capture", _is_pcap, _open_pcap),
    Loader("velodyne", "Velodyne packet capture (.pcap)", lambda p: False, _open_pcap),
    Loader("ouster", "Ouster packet capture (.pcap + metadata .json)", lambda p: False, _open_pcap),
    Loader(
        "kitti", "KITTI odometry: velodyne/*.bin, times.txt, calib.txt", _is_scans, _open_folder
    ),
    Loader("nclt", "NCLT velodyne_sync/*.bin (packed uint16)", lambda p: False, _open_folder),
    Loader("pcd", "folder of .pcd scans", lambda p: False, _open_folder),
    Loader("ply", "folder of .ply scans", lambda p: False, _open_folder),
    Loader("npy", "folder of .npy scans", lambda p: False, _open_folder),
    Loader("feather", "folder of .feather sweeps (Argoverse 2)", lambda p: False, _open_folder),
]
FORMATS = [loader.name for loader in LOADERS]


def _recording_in_folder(path: Path) -> Path:
    """A folder holding no scans but one bag or capture stands for that file."""
    from legofn.datasets.folder import find_scan_folder

    if not path.is_dir() or _is_bag(path) or find_scan_folder(path) is not None:
        return path
    recordings = sorted(p for p in path.iterdir() if p.is_file() and (_is_bag(p) or _is_pcap(p)))
    if len(recordings) > 1:
        names = ", ".join(p.name for p in recordings)
        raise InputError(path, f"holds {len(recordings)} recordings ({names}): name one of them")
    return recordings[0] if recordings else path


def open_dataset(
    path: str | os.PathLike,
    format: str | None = None,
    topic: str | None = None,
    gt: str | os.PathLike | None = None,
) -> Dataset:
    """Opens a recording: a folder of scans, a single scan file, a bag or a packet capture.

    format: one of FORMATS to skip the guess; topic: the PointCloud2 topic of a bag;
    gt: a ground-truth trajectory (KITTI or TUM) to use instead of one found beside the scans.
    Raises InputError naming the path and the problem."""
    path = Path(path)
    if not path.exists():
        raise InputError(path, "no such file or folder")
    gt_path = None if gt is None else Path(gt)
    if gt_path is not None and not gt_path.is_file():
        raise InputError(gt_path, "no such ground-truth file")
    path = _recording_in_folder(path)
    if format is not None:
        loader = next((lo for lo in LOADERS if lo.name == format), None)
        if loader is None:
            raise InputError(None, f"unknown format '{format}' (known: {', '.join(FORMATS)})")
        return loader.open(path, format, topic, gt_path)
    for loader in LOADERS:
        if loader.probe(path):
            return loader.open(path, None, topic, gt_path)
    raise InputError(
        path,
        f"unknown kind of recording '{path.suffix}' (a folder of scans, "
        ".bin/.pcd/.ply/.npy scan, .bag/.db3/.mcap bag or .pcap capture)",
    )
