"""Rotations, quaternions and rigid poses on numpy arrays, in one place.

Quaternions are (x, y, z, w), the order of TUM files and of scipy; poses are homogeneous
(..., 4, 4) matrices T_a_b that map points from frame b to frame a. scipy's Rotation does the
quaternion conversions (Shepperd's method, stable near half turns)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def quaternion_to_rotation(q_xyzw: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) as x y z w (normalised here) -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q_xyzw, dtype=float)
    matrices = Rotation.from_quat(q.reshape(-1, 4)).as_matrix()
    return matrices.reshape(q.shape[:-1] + (3, 3))


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations, or one (3, 3) -> (M, 4) unit quaternions (x, y, z, w), w >= 0."""
    q = Rotation.from_matrix(np.asarray(R, dtype=float).reshape(-1, 3, 3)).as_quat()
    return q * np.where(q[:, 3:4] < 0, -1.0, 1.0)


def rpy_to_matrix(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (roll, pitch, yaw about the moving x, y, z), (..., 3, 3)."""
    angles = np.stack(np.broadcast_arrays(yaw_rad, pitch_rad, roll_rad), axis=-1).astype(float)
    matrices = Rotation.from_euler("ZYX", angles.reshape(-1, 3)).as_matrix()
    return matrices.reshape(angles.shape[:-1] + (3, 3))


def rot_z(yaw_rad) -> np.ndarray:
    """Rotations about z, shape (..., 3, 3)."""
    return rpy_to_matrix(np.zeros_like(yaw_rad, dtype=float), 0.0, yaw_rad)


def rotation_angle_rad(R: np.ndarray) -> np.ndarray:
    """Angle of each rotation (..., 3, 3) in [0, pi], from its trace (as evo's RPE does)."""
    R = np.asarray(R, dtype=float)
    cos_angle = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos_angle, -1.0, 1.0))


def make_poses(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations and (..., 3) translations -> (..., 4, 4) homogeneous poses."""
    T = np.zeros(np.shape(t)[:-1] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert_poses(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid motions (..., 4, 4) as (R^T, -R^T t). Files store rotations to ~9
    digits, so this differs from a general matrix inverse by ~1e-7 relative; evo uses R^T."""
    T = np.asarray(T, dtype=float)
    R_T = np.swapaxes(T[..., :3, :3], -1, -2)
    return make_poses(R_T, -np.einsum("...ij,...j->...i", R_T, T[..., :3, 3]))


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Applies one pose (4, 4) to points (N, 3), or per-point poses (N, 4, 4)."""
    if T.ndim == 2:
        return points @ T[:3, :3].T + T[:3, 3]
    return np.einsum("nij,nj->ni", T[:, :3, :3], points) + T[:, :3, 3]
