"""Reading and writing point clouds (PCD, PLY, KITTI/NCLT .bin, .npy) and trajectories
(KITTI, TUM). Every writer is atomic: a temporary file in the same folder, then os.replace."""

from legofn.geometry import quaternion_to_rotation, rotation_to_quaternion
from legofn.io.fields import Fields
from legofn.io.pcd import PcdHeader, read_pcd, read_pcd_header, write_pcd
from legofn.io.ply import read_ply, write_ply
from legofn.io.poses import (
    TrajectoryWriter,
    read_poses,
    write_poses_kitti,
    write_poses_tum,
    write_trajectory,
)
from legofn.io.scans import read_points
from legofn.trajectory import Trajectory

__all__ = [
    "Fields",
    "PcdHeader",
    "Trajectory",
    "TrajectoryWriter",
    "quaternion_to_rotation",
    "read_pcd",
    "read_pcd_header",
    "read_ply",
    "read_points",
    "read_poses",
    "rotation_to_quaternion",
    "write_pcd",
    "write_ply",
    "write_poses_kitti",
    "write_poses_tum",
    "write_trajectory",
]
