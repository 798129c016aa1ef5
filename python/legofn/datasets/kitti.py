"""KITTI odometry sequences: velodyne/*.bin (or a plain folder of .bin scans), optional
times.txt, and ground truth with calib.txt.

KITTI's ground truth gives the left camera's poses P_i; with `Tr` (T_cam0_velo) from calib.txt
the LiDAR's are inv(Tr) P_i Tr. Without a calib.txt (e.g. the simulator's folders, whose
poses.txt is already of the LiDAR) the poses are used as given.

Per-point times, which KITTI .bin files cannot hold, are read from a point_times/ folder beside
velodyne/ when it is there (float32 seconds since the sweep start, one per point, the same
file names), as the simulator writes them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legofn.datasets import sidecars
from legofn.datasets.folder import ScanFolder
from legofn.errors import InputError
from legofn.io import Fields

POINT_TIMES = "point_times"


class KittiFolder(ScanFolder):
    def _fields(self, index: int) -> Fields:
        fields = super()._fields(index)
        times = self.files[index].parent.parent / POINT_TIMES / self.files[index].name
        if self.files[index].parent.name != POINT_TIMES and times.is_file():
            values = np.fromfile(times, dtype="<f4")
            if len(values) != len(fields["x"]):
                raise InputError(times, f"has {len(values)} times for {len(fields['x'])} points")
            fields["time"] = values
        return fields

    def _find_gt(self) -> Path | None:
        found = super()._find_gt()
        if found is not None:
            return found
        # The official layout: dataset/sequences/00/velodyne and dataset/poses/00.txt.
        sequence = self.sidecar_folders[-1]
        official = sequence.parent.parent / "poses" / f"{sequence.name}.txt"
        return official if official.is_file() else None

    def _T_cam_lidar(self, gt: Path) -> np.ndarray | None:
        calib = sidecars.find_sidecar([*self.sidecar_folders, gt.parent], ["calib.txt"])
        if calib is None:
            return None
        self.calib_source = str(calib)
        return sidecars.read_kitti_calib_tr(calib)

    def _describe(self) -> dict:
        info = super()._describe()
        if getattr(self, "calib_source", None):
            info["calibration"] = f"{self.calib_source} (ground truth turned into the LiDAR frame)"
        return info
