"""Rotations, quaternions and rigid poses (legofn.geometry) against hand-built matrices."""

from __future__ import annotations

import numpy as np
from legofn.geometry import (
    invert_poses,
    make_poses,
    quaternion_to_rotation,
    rot_z,
    rotation_angle_rad,
    rotation_to_quaternion,
    rpy_to_matrix,
    transform_points,
)


def _axis_angle(axis, angle: float) -> np.ndarray:
    """Rodrigues' formula, written out: R = I + sin(a) K + (1 - cos(a)) K^2."""
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_quaternion_of_a_quarter_turn_about_z():
    q = rotation_to_quaternion(_axis_angle([0, 0, 1], np.pi / 2))
    np.testing.assert_allclose(q, [[0, 0, np.sqrt(0.5), np.sqrt(0.5)]], atol=1e-15)
    # -q is the same rotation; the conversion back accepts unnormalised quaternions.
    R = quaternion_to_rotation(np.array([[0, 0, -2.0, -2.0]]))
    np.testing.assert_allclose(R[0] @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_quaternions_keep_w_non_negative_and_batch_shapes():
    rng = np.random.default_rng(0)
    rotations = np.stack([_axis_angle(rng.normal(size=3), a) for a in rng.uniform(0, 3.1, 50)])
    q = rotation_to_quaternion(rotations)
    assert q.shape == (50, 4) and np.all(q[:, 3] >= 0)
    back = quaternion_to_rotation(q.reshape(5, 10, 4))
    np.testing.assert_allclose(back.reshape(50, 3, 3), rotations, atol=1e-12)
    # the angle of the rotation is 2 acos(w)
    np.testing.assert_allclose(2 * np.arccos(q[:, 3]), rotation_angle_rad(rotations), atol=1e-7)


def test_roll_pitch_yaw_compose_about_z_then_y_then_x():
    roll, pitch, yaw = 0.3, -0.2, 2.5
    expected = (
        _axis_angle([0, 0, 1], yaw) @ _axis_angle([0, 1, 0], pitch) @ _axis_angle([1, 0, 0], roll)
    )
    np.testing.assert_allclose(rpy_to_matrix(roll, pitch, yaw), expected, atol=1e-15)
    batch = rpy_to_matrix(np.full((2, 3), roll), pitch, np.full((2, 3), yaw))
    assert batch.shape == (2, 3, 3, 3)
    np.testing.assert_allclose(batch[1, 2], expected, atol=1e-15)
    np.testing.assert_allclose(rot_z(np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert rot_z(np.zeros(4)).shape == (4, 3, 3)


def test_rotation_angle_of_known_rotations():
    angles = np.array([0.0, 1e-3, 0.5, 2.0, np.pi])
    R = np.stack([_axis_angle([1, 2, 3], a) for a in angles])
    np.testing.assert_allclose(rotation_angle_rad(R), angles, atol=2e-8)


def test_rigid_inverse_and_point_transforms():
    rng = np.random.default_rng(1)
    R = np.stack([_axis_angle(rng.normal(size=3), a) for a in rng.uniform(0, 3, 20)])
    T = make_poses(R, rng.uniform(-100, 100, (20, 3)))
    np.testing.assert_allclose(invert_poses(T) @ T, np.tile(np.eye(4), (20, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(invert_poses(T[3]), np.linalg.inv(T[3]), atol=1e-12)
    p = rng.uniform(-10, 10, (20, 3))
    moved = transform_points(T, p)  # one pose per point
    np.testing.assert_allclose(moved[5], T[5, :3, :3] @ p[5] + T[5, :3, 3])
    np.testing.assert_allclose(transform_points(invert_poses(T[0]), transform_points(T[0], p)), p)
