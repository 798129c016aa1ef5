"""Rigid-body helpers on numpy arrays: rotations, quaternions (x y z w), pose interpolation."""

from __future__ import annotations

import numpy as np


def rot_z(yaw_rad: np.ndarray | float) -> np.ndarray:
    """Rotations about z, shape (..., 3, 3)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def rpy_to_matrix(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), shape (..., 3, 3)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    r = np.empty(np.shape(roll) + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) to unit quaternions (..., 4) as x y z w, w >= 0."""
    r = np.asarray(r, dtype=float)
    m = r.reshape(-1, 3, 3)
    q = np.empty((len(m), 4))
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    # Shepperd's method: pick the largest of (w, x, y, z) for numerical stability.
    cand = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], 1)
    k = np.argmax(cand, 1)
    for case in range(4):
        sel = k == case
        a = m[sel]
        if case == 0:
            s = np.sqrt(1.0 + tr[sel]) * 2
            q[sel] = (
                np.stack(
                    [
                        a[:, 2, 1] - a[:, 1, 2],
                        a[:, 0, 2] - a[:, 2, 0],
                        a[:, 1, 0] - a[:, 0, 1],
                        s * s / 4,
                    ],
                    1,
                )
                / s[:, None]
            )
        else:
            i, j, kk = case - 1, case % 3, (case + 1) % 3
            s = np.sqrt(1.0 + a[:, i, i] - a[:, j, j] - a[:, kk, kk]) * 2
            v = np.empty((len(a), 4))
            v[:, i] = s * s / 4
            v[:, j] = a[:, j, i] + a[:, i, j]
            v[:, kk] = a[:, kk, i] + a[:, i, kk]
            v[:, 3] = a[:, kk, j] - a[:, j, kk]
            q[sel] = v / s[:, None]
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(r.shape[:-2] + (4,))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) as x y z w (need not be normalised) to rotations (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def make_poses(rot: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations and (..., 3) translations to (..., 4, 4) homogeneous poses."""
    t = np.zeros(np.shape(trans)[:-1] + (4, 4))
    t[..., :3, :3] = rot
    t[..., :3, 3] = trans
    t[..., 3, 3] = 1.0
    return t


def invert_poses(t: np.ndarray) -> np.ndarray:
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    return make_poses(rt, -np.einsum("...ij,...j->...i", rt, t[..., :3, 3]))


def transform_points(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Applies one pose (4, 4) to points (N, 3), or per-point poses (N, 4, 4)."""
    if t.ndim == 2:
        return p @ t[:3, :3].T + t[:3, 3]
    return np.einsum("nij,nj->ni", t[:, :3, :3], p) + t[:, :3, 3]


def interpolate_poses(
    times_s: np.ndarray, quats: np.ndarray, positions: np.ndarray, query_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Poses at query times: linear in position, normalised linear (nlerp) in rotation.

    The samples are dense (>= 10 Hz) so nlerp differs from slerp by far less than a millidegree.
    Queries outside the sampled span are clamped to the ends.
    """
    q = np.clip(np.asarray(query_s, dtype=float), times_s[0], times_s[-1])
    i = np.clip(np.searchsorted(times_s, q, side="right") - 1, 0, len(times_s) - 2)
    dt = times_s[i + 1] - times_s[i]
    a = np.where(dt > 0, (q - times_s[i]) / np.where(dt > 0, dt, 1.0), 0.0)[..., None]
    pos = positions[i] * (1 - a) + positions[i + 1] * a
    q0, q1 = quats[i], quats[i + 1]
    q1 = q1 * np.where(np.sum(q0 * q1, -1, keepdims=True) < 0, -1.0, 1.0)
    quat = q0 * (1 - a) + q1 * a
    return quat_to_matrix(quat), pos
