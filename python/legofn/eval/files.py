"""Trajectory and ground-truth files for evaluation.

KITTI and TUM files are read by legofn.io; GNSS position files (4 columns) by legofn.eval.gnss.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.eval.gnss import read_position_file
from legofn.eval.gnss_bag import is_bag, read_navsatfix
from legofn.trajectory import Trajectory, path_length_m

FORMATS = ("kitti", "tum", "xyz", "lla")


def load_trajectory(
    path: str | Path, format: str | None = None, positions_only: bool = False
) -> Trajectory:
    """Reads a trajectory: kitti (12 numbers a line), tum (t x y z qx qy qz qw), or GNSS
    positions: xyz (t x y z, metres), lla (t lat lon alt, degrees, converted to local ENU), or
    a bag (.bag, .db3, .mcap, ROS 2 bag folder) with one sensor_msgs/NavSatFix topic.

    format=None tells the format from the numbers per line (4 columns: lla when a header names
    latitude, else xyz). positions_only drops orientations, e.g. for TUM files written from
    GNSS fixes; a moving trajectory with one constant orientation is taken as such a file.
    """
    path = Path(path)
    if is_bag(path):
        return read_navsatfix(path)
    if format is not None and format not in FORMATS:
        raise InputError(path, f"unknown trajectory format '{format}' (use {', '.join(FORMATS)})")
    if not path.is_file():
        raise InputError(path, "no such file" if not path.exists() else "not a file")
    if format is None and _first_data_width(path) == 4:
        return read_position_file(path, geodetic=None)
    if format in ("xyz", "lla"):
        return read_position_file(path, geodetic=format == "lla")
    from legofn.io import read_poses

    traj = read_poses(path, format)
    return traj.position_only() if positions_only or _orientation_is_filler(traj) else traj


def _orientation_is_filler(traj: Trajectory) -> bool:
    """GNSS fixes written as TUM carry one constant (usually identity) quaternion: a moving
    platform whose orientation never changes, even in the 9th digit, has no orientation data."""
    if traj.rotations is None or len(traj) < 3 or path_length_m(traj.positions_m) < 1.0:
        return False
    return float(np.ptp(traj.rotations, axis=0).max()) < 1e-9


def _first_data_width(path: Path) -> int:
    """Numbers on the first line that is neither blank, a comment nor a text header."""
    with path.open(encoding="utf-8", errors="replace") as f:
        for line in f:
            fields = line.strip().replace(",", " ").split()
            if not fields or fields[0].startswith("#"):
                continue
            try:
                [float(v) for v in fields]
            except ValueError:
                continue
            return len(fields)
    return 0
