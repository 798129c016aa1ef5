"""Folder loaders: KITTI (with calib.txt and ground truth), the simulator's layout, PCD/PLY/npy
folders with the usual field names and time units, and the registry's choices."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.datasets import open_dataset
from legofn.datasets.fields import frame_from_fields, time_scale_s
from legofn.errors import InputError
from legofn.io import quaternion_to_rotation, write_pcd, write_ply, write_poses_kitti


def _scan(n: int = 200, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-40, 40, (n, 3)), rng.uniform(0, 1, n)]).astype("f4")


def _poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    poses = np.tile(np.eye(4), (n, 1, 1))
    for i in range(1, n):
        step = np.eye(4)
        q = np.array([0, 0, np.sin(0.05 * rng.normal()), 1.0])
        step[:3, :3] = quaternion_to_rotation((q / np.linalg.norm(q))[None])[0]
        step[:3, 3] = [1.0 + rng.normal(0, 0.1), rng.normal(0, 0.1), rng.normal(0, 0.01)]
        poses[i] = poses[i - 1] @ step
    return poses


def _kitti_folder(root, n=4, T_world_first=None):
    (root / "velodyne").mkdir(parents=True)
    for i in range(n):
        _scan(100 + i, seed=i).tofile(root / "velodyne" / f"{i:06d}.bin")
    (root / "times.txt").write_text("".join(f"{0.1 * i + 0.05:e}\n" for i in range(n)))
    return root


def test_kitti_ground_truth_goes_from_camera_to_lidar_frame(tmp_path):
    root = _kitti_folder(tmp_path / "00")
    T_lidar0_lidar = _poses(4)
    # KITTI's files hold camera poses: P_i = Tr T_velo_i inv(Tr), here with a first pose that
    # is not the identity, as when a folder starts in the middle of a sequence.
    Tr = np.eye(4)
    Tr[:3, :3] = [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    Tr[:3, 3] = [-0.01, -0.05, -0.3]
    T_velo = np.array([_poses(2, seed=5)[1] @ T for T in T_lidar0_lidar])
    write_poses_kitti(root / "poses.txt", Tr @ T_velo @ np.linalg.inv(Tr))
    calib = " ".join(f"{v:.12e}" for v in Tr[:3].ravel())
    (root / "calib.txt").write_text(f"P0: {' '.join(['0'] * 12)}\nTr: {calib}\n")
    ds = open_dataset(root)
    assert ds.loader == "kitti" and len(ds) == 4
    np.testing.assert_allclose(ds.gt_poses, T_lidar0_lidar, atol=1e-9)
    np.testing.assert_allclose(ds.timestamps, 0.05 + 0.1 * np.arange(4))
    f = ds[2]
    assert f.points.shape == (102, 3) and f.points.dtype == np.float64
    np.testing.assert_array_equal(f.intensity, _scan(102, seed=2)[:, 3])
    assert f.ring is None and f.time is None and f.index == 2
    assert f.source.endswith("000002.bin")


def test_simulator_folder_poses_are_used_as_given_with_point_times(tmp_path):
    root = _kitti_folder(tmp_path / "sim")
    poses = _poses(4, seed=3)
    write_poses_kitti(root / "poses.txt", poses)
    (root / "point_times").mkdir()
    for i in range(4):
        np.linspace(0, 0.1, 100 + i, dtype="<f4").tofile(root / "point_times" / f"{i:06d}.bin")
    (root / "labels").mkdir()
    ds = open_dataset(root)
    np.testing.assert_allclose(ds.gt_poses, poses, atol=1e-8)
    np.testing.assert_allclose(ds[3].time, np.linspace(0, 0.1, 103), atol=1e-7)
    assert [f.index for f in ds] == [0, 1, 2, 3]
    direct = open_dataset(root / "velodyne")  # sidecars are found one folder up
    np.testing.assert_allclose(direct.gt_poses, poses, atol=1e-8)
    np.testing.assert_allclose(direct.timestamps, ds.timestamps)
    np.linspace(0, 0.1, 7, dtype="<f4").tofile(root / "point_times" / "000001.bin")
    with pytest.raises(InputError, match="has 7 times for 101 points"):
        ds[1]


def test_a_few_scans_of_a_long_sequence_index_times_and_gt_by_file_number(tmp_path):
    for i in (7, 8, 20):
        _scan(50, seed=i).tofile(tmp_path / f"{i:06d}.bin")
    (tmp_path / "seq_times.txt").write_text("".join(f"{0.1 * i}\n" for i in range(30)))
    poses = _poses(30, seed=4)
    write_poses_kitti(tmp_path / "gt.txt", poses)
    ds = open_dataset(tmp_path)
    np.testing.assert_allclose(ds.timestamps, [0.7, 0.8, 2.0])
    expected = np.linalg.inv(poses[7]) @ poses[[7, 8, 20]]
    np.testing.assert_allclose(ds.gt_poses, expected, atol=1e-8)


def test_pcd_folder_with_ring_time_and_other_field_names(tmp_path):
    n = 300
    rng = np.random.default_rng(0)
    for i in range(3):
        write_pcd(
            tmp_path / f"{1_600_000_000_000_000 + i * 100_000}.pcd",  # unix us in the names
            {
                "x": rng.uniform(-20, 20, n).astype("f4"),
                "y": rng.uniform(-20, 20, n).astype("f4"),
                "z": rng.uniform(-2, 5, n).astype("f4"),
                "reflectivity": rng.integers(0, 255, n).astype("u2"),
                "laser_id": (np.arange(n) % 16).astype("u2"),
                "offset_time": (np.arange(n) * 300_000).astype("u4"),  # Livox: ns
            },
        )
    ds = open_dataset(tmp_path)
    assert ds.loader == "pcd"
    np.testing.assert_allclose(ds.timestamps, 1.6e9 + 0.1 * np.arange(3))
    f = ds[0]
    np.testing.assert_array_equal(f.ring, np.arange(n) % 16)
    assert f.ring.dtype == np.int32 and f.intensity.dtype == np.float32
    np.testing.assert_allclose(f.time[-1], (n - 1) * 300e-6, rtol=1e-6)


@pytest.mark.parametrize(
    ("name", "values", "scale"),
    [
        ("time", np.linspace(-0.1, 0.0, 50), 1.0),  # Velodyne: s, relative to the stamp
        ("t", np.linspace(0, 100_000_000, 50).astype(np.uint32), 1e-9),  # Ouster: ns
        ("timestamp", 1.7e9 + np.linspace(0, 0.1, 50), 1.0),  # Hesai/RoboSense: absolute s
        ("time", np.linspace(0, 100_000, 50), 1e-6),  # us
        ("t", np.linspace(0, 100, 50), 1e-3),  # ms
        ("offset_ns", np.linspace(0, 1.5, 50), 1e-9),  # the name wins over the values
    ],
)
def test_time_units(name, values, scale):
    assert time_scale_s(name, values) == scale
    fields = {"x": np.ones(50), "y": np.ones(50), "z": np.ones(50), name: values}
    f = frame_from_fields(fields, 0, 0.0, "s")
    if scale == 1e-9 and name == "offset_ns":
        np.testing.assert_allclose(f.time[-1], 1.5e-9, rtol=1e-5)
    else:
        np.testing.assert_allclose(f.time[-1], 0.1, rtol=1e-5)
        assert f.time[0] == 0.0


def test_nan_and_inf_points_are_dropped_and_counted(tmp_path):
    scan = _scan(100)
    scan[[5, 17], 0] = np.nan
    scan[40, 2] = np.inf
    write_pcd(tmp_path / "rs.pcd", {k: scan[:, i] for i, k in enumerate(["x", "y", "z", "i"])})
    f = open_dataset(tmp_path / "rs.pcd")[0]
    assert (len(f), f.num_invalid) == (97, 3)
    np.testing.assert_array_equal(f.intensity, np.delete(scan[:, 3], [5, 17, 40]))


def test_mixed_folder_needs_format_and_format_forces_the_loader(tmp_path):
    scan = _scan(30)
    write_pcd(tmp_path / "a.pcd", scan)
    write_ply(tmp_path / "a.ply", scan[:10])
    np.save(tmp_path / "b.npy", scan[:5])
    with pytest.raises(InputError, match=r"\.npy and \.pcd and \.ply.*--format"):
        open_dataset(tmp_path)
    assert len(open_dataset(tmp_path, format="ply")[0]) == 10
    assert len(open_dataset(tmp_path, format="npy")[0]) == 5
    with pytest.raises(InputError, match="unknown format 'las'"):
        open_dataset(tmp_path, format="las")


def test_scans_in_a_subfolder_with_sidecars_one_level_up(tmp_path):
    (tmp_path / "Scans").mkdir()
    for i in range(3):
        write_pcd(tmp_path / "Scans" / f"{i:06d}.pcd", _scan(20 + i, seed=i))
    (tmp_path / "times.txt").write_text("10.0\n10.5\n11.0\n")
    ds = open_dataset(tmp_path)
    assert len(ds) == 3 and ds.describe()["points_per_scan"]["max"] == 22
    np.testing.assert_allclose(ds.timestamps, [10, 10.5, 11])
