"""Rotations, quaternions and rigid poses on numpy arrays, in one place.

Quaternions are (x, y, z, w), the order of TUM files and of scipy; poses are homogeneous
(..., 4, 4) matrices T_a_b that map points from frame b to frame a. Plain numpy rather than
scipy's Rotation: importing scipy.spatial adds about 40 MB to every run's peak memory, which
summary.json reports."""

from __future__ import annotations

import numpy as np


def quaternion_to_rotation(q_xyzw: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) as x y z w (normalised here) -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q_xyzw, dtype=float)
    x, y, z, w = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, :] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1)
    R[..., 1, :] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1)
    R[..., 2, :] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)
    return R


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations, or one (3, 3) -> (M, 4) unit quaternions (x, y, z, w), w >= 0.

    Shepperd's method: divide by the largest of 4w^2, 4x^2, 4y^2, 4z^2 (stable near half
    turns)."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    q = np.empty((len(R), 4))
    diagonal = np.diagonal(R, axis1=1, axis2=2)
    trace = diagonal[:, 0] + diagonal[:, 1] + diagonal[:, 2]
    by_w = trace >= diagonal.max(axis=1)
    r = R[by_w]
    s = 2.0 * np.sqrt(1.0 + trace[by_w])
    q[by_w, 0] = (r[:, 2, 1] - r[:, 1, 2]) / s
    q[by_w, 1] = (r[:, 0, 2] - r[:, 2, 0]) / s
    q[by_w, 2] = (r[:, 1, 0] - r[:, 0, 1]) / s
    q[by_w, 3] = s / 4
    largest = np.argmax(diagonal, axis=1)
    for i in range(3):
        rows = ~by_w & (largest == i)
        j, k = (i + 1) % 3, (i + 2) % 3
        r = R[rows]
        s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k])
        q[rows, 3] = (r[:, k, j] - r[:, j, k]) / s
        q[rows, i] = s / 4
        q[rows, j] = (r[:, j, i] + r[:, i, j]) / s
        q[rows, k] = (r[:, k, i] + r[:, i, k]) / s
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rpy_to_matrix(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (roll, pitch, yaw about the moving x, y, z), (..., 3, 3)."""
    roll_rad, pitch_rad, yaw_rad = np.broadcast_arrays(roll_rad, pitch_rad, yaw_rad)
    cr, sr = np.cos(roll_rad), np.sin(roll_rad)
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
    R = np.empty(np.shape(roll_rad) + (3, 3))
    R[..., 0, :] = np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1)
    R[..., 1, :] = np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1)
    R[..., 2, :] = np.stack([-sp, cp * sr, cp * cr], -1)
    return R


def rot_z(yaw_rad) -> np.ndarray:
    """Rotations about z, shape (..., 3, 3)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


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
