"""KITTI odometry sequences: velodyne/*.bin (or a plain folder of .bin scans), optional
times.txt, and ground truth with calib.txt.

KITTI's ground truth gives the left camera's poses P_i; with `Tr` (T_cam0_velo) from calib.txt
the LiDAR's are inv(Tr) P_i Tr. Without a calib.txt (e.g. the simulator's folders, whose
poses.txt is already of the LiDAR) the poses are used as given."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legofn.datasets import sidecars
from legofn.datasets.folder import ScanFolder


class KittiFolder(ScanFolder):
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
