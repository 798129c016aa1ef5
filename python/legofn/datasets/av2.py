"""Folders of .feather sweeps (Argoverse 2: x y z intensity laser_number offset_ns, in the
ego-vehicle frame). Ground truth comes from city_SE3_egovehicle.feather when it is there."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legofn.datasets.folder import ScanFolder
from legofn.errors import InputError
from legofn.geometry import quaternion_to_rotation
from legofn.io import read_points

AV2_POSES = "city_SE3_egovehicle.feather"
_MATCH_TOLERANCE_NS = 1_000_000


class FeatherFolder(ScanFolder):
    def _find_gt(self) -> Path | None:
        for folder in self.sidecar_folders:
            if (folder / AV2_POSES).is_file():
                self.gt_poses = self._av2_poses(folder / AV2_POSES)
                self.gt_source = str(folder / AV2_POSES)
                return None
        return super()._find_gt()

    def _av2_poses(self, path: Path) -> np.ndarray:
        """T_ego0_ego at each sweep's timestamp (the points are in the ego frame)."""
        table = read_points(path)
        try:
            stamps_ns = table["timestamp_ns"].astype(np.int64)
            q = np.column_stack([table[k] for k in ("qx", "qy", "qz", "qw")])
            t = np.column_stack([table[k] for k in ("tx_m", "ty_m", "tz_m")])
        except KeyError as e:
            raise InputError(
                path, f"no column {e} (expected Argoverse 2 city_SE3_egovehicle)"
            ) from None
        if not all(f.stem.isdigit() for f in self.files):
            raise InputError(self.files[0], "Argoverse 2 sweeps are named by their time in ns")
        sweeps_ns = np.array([int(f.stem) for f in self.files], dtype=np.int64)
        order = np.argsort(stamps_ns)
        stamps_ns, q, t = stamps_ns[order], q[order], t[order]
        rows = np.searchsorted(stamps_ns, sweeps_ns).clip(0, len(stamps_ns) - 1)
        gap = np.abs(stamps_ns[rows] - sweeps_ns)
        if gap.max() > _MATCH_TOLERANCE_NS:
            raise InputError(path, f"no pose within 1 ms of sweep {self.files[int(gap.argmax())]}")
        T = np.tile(np.eye(4), (len(rows), 1, 1))
        T[:, :3, :3] = quaternion_to_rotation(q[rows])
        T[:, :3, 3] = t[rows]
        return np.linalg.inv(T[0]) @ T
