"""KITTI / TUM trajectory files and the line-flushing TrajectoryWriter."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.eval import ate
from legofn.io import (
    Trajectory,
    TrajectoryWriter,
    quaternion_to_rotation,
    read_poses,
    rotation_to_quaternion,
    write_poses_kitti,
    write_poses_tum,
    write_trajectory,
)


def _random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = quaternion_to_rotation(q)
    poses[:, :3, 3] = rng.uniform(-500, 500, (n, 3))
    return poses


def test_quaternions_round_trip_including_half_turns():
    poses = _random_poses(200)
    half_turns = np.array([np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])])
    rotations = np.concatenate([poses[:, :3, :3], half_turns, np.eye(3)[None]])
    q = rotation_to_quaternion(rotations)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    np.testing.assert_allclose(quaternion_to_rotation(q), rotations, atol=1e-12)


def test_kitti_and_tum_round_trip(tmp_path):
    poses = _random_poses(50, seed=1)
    stamps = 1.5e9 + np.arange(50) * 0.1
    write_poses_kitti(tmp_path / "k.txt", poses)
    write_poses_tum(tmp_path / "t.txt", stamps, poses)
    kitti = read_poses(tmp_path / "k.txt")
    tum = read_poses(tmp_path / "t.txt")
    assert (kitti.format, kitti.timestamps) == ("kitti", None)
    assert tum.format == "tum"
    np.testing.assert_allclose(kitti.poses, poses, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(tum.poses, poses, atol=1e-7)
    np.testing.assert_allclose(tum.timestamps, stamps, atol=1e-6)


def test_files_are_read_into_the_trajectory_the_evaluation_takes(tmp_path):
    poses = _random_poses(30, seed=4)
    stamps = 100.0 + np.arange(30) * 0.1
    tum = Trajectory.from_matrices(poses, stamps)
    write_trajectory(tmp_path / "t.txt", tum)  # stamped: TUM
    write_trajectory(tmp_path / "k.txt", tum, "kitti")
    back = read_poses(tmp_path / "t.txt")
    assert isinstance(back, Trajectory) and back.format == "tum"
    np.testing.assert_allclose(back.positions_m, poses[:, :3, 3], atol=1e-8)
    np.testing.assert_allclose(back.timestamps, stamps, atol=1e-9)
    kitti = read_poses(tmp_path / "k.txt")
    assert (kitti.format, kitti.stamps_s) == ("kitti", None)
    assert ate(kitti, back).stats["rmse"] < 1e-6  # the same poses, handed straight to eval
    write_trajectory(tmp_path / "k2.txt", kitti)  # written back in the format it came in
    np.testing.assert_allclose(read_poses(tmp_path / "k2.txt").poses, kitti.poses, atol=1e-8)
    with pytest.raises(ValueError, match="needs stamps"):
        write_trajectory(tmp_path / "x.txt", kitti, "tum")


def test_comma_separated_and_comment_lines(tmp_path):
    path = tmp_path / "gt.csv"
    path.write_text("# ground truth\n\n1,0,0,2, 0,1,0,3, 0,0,1,4\n")
    poses = read_poses(path).poses
    np.testing.assert_array_equal(poses[0, :3, 3], [2, 3, 4])


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (["1 0 0 0 0 1 0 0 0 0 1 0", "1 0 0 0 0 1 0 0 0 0 1"], "line 2: expected 12 numbers"),
        (["1 0 0 0 0 1 0 0 0 0 1 0", "1 0 0 0 0 1 0 x 0 0 1 0"], "line 2: not a number"),
        (["1 0 0 0 0 1 0 0 0 0 1 0", "", "2 0 0 0 0 1 0 0 0 0 1 0"], "line 3: rotation"),
        (["0.5 1 2 3 0 0 0 1", "0.6 1 2 3 0 0 0 0"], "line 2: quaternion has zero length"),
        (["1 2 3"], "line 1: expected 12 numbers"),
        (["1 0 0 0 0 1 0 0 0 0 1 nan"], "line 1: NaN"),
    ],
)
def test_bad_lines_name_the_file_and_line(tmp_path, lines, message):
    path = tmp_path / "poses.txt"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=message) as e:
        read_poses(path)
    assert str(path) in str(e.value)


def test_trajectory_writer_flushes_every_line(tmp_path):
    poses = _random_poses(3, seed=2)
    writer = TrajectoryWriter(tmp_path / "poses_kitti.txt", tmp_path / "poses_tum.txt")
    for i, T in enumerate(poses):
        writer.write(10.0 + i, T)
        # Read while the writer is still open, as after a crash: every pose so far is there.
        partial = read_poses(tmp_path / "poses_kitti.txt")
        assert len(partial.poses) == i + 1
        np.testing.assert_allclose(partial.poses[-1], T, rtol=1e-8, atol=1e-8)
        tum = read_poses(tmp_path / "poses_tum.txt")
        np.testing.assert_allclose(tum.timestamps, 10.0 + np.arange(i + 1))
    writer.close()
    assert writer.count == 3
    with TrajectoryWriter(None, tmp_path / "only_tum.txt") as w:
        w.write(0.0, np.eye(4))
    assert read_poses(tmp_path / "only_tum.txt").format == "tum"
