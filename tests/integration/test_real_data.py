"""Every folder of ../shared/data that holds scans loads with the frame and point counts its
SOURCE.md gives. The data are read in place, never copied."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from legofn.datasets import open_dataset
from legofn.errors import InputError
from legofn.io import read_ply
from scipy.spatial import cKDTree

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


def test_kitti00_scans_with_ground_truth_in_the_lidar_frame():
    folder = DATA / "kitti00-scancontext"
    ds = open_dataset(folder, gt=folder / "00.csv")
    assert (ds.loader, len(ds)) == ("kitti", 4)
    assert [f.name for f in ds.files] == ["000094.bin", "000095.bin", "000198.bin", "000199.bin"]
    frame = ds[1]
    assert len(frame) == (folder / "000095.bin").stat().st_size // 16
    assert 121_000 <= len(frame) <= 123_500  # SOURCE.md: ~121-123k points
    # times.txt holds all 4541 frames of sequence 00; these are rows 94, 95, 198, 199.
    assert np.all(np.diff(ds.timestamps[:2]) == pytest.approx(0.1, abs=0.01))
    # inv(Tr) P Tr turns the camera's z-forward motion into the LiDAR's x-forward motion.
    step = np.linalg.inv(ds.gt_poses[0]) @ ds.gt_poses[1]
    assert 0.3 < step[0, 3] < 1.5 and abs(step[1, 3]) < 0.1 * step[0, 3]
    np.testing.assert_allclose(ds.gt_poses[0], np.eye(4), atol=1e-12)


def test_kitti_raw_pcd_sequence():
    ds = open_dataset(DATA / "kitti-raw-sfnd-seq")
    assert (ds.loader, len(ds)) == ("pcd", 50)
    counts = ds.count_points()  # headers only: the folder is 95 MB
    assert min(counts) > 115_000 and max(counts) < 130_000  # ~123k
    for i in (0, 49):
        frame = ds[i]
        assert len(frame) + frame.num_invalid == counts[i] and frame.intensity is not None


def test_hdl32_pair_pcd_and_ply_hold_the_same_scans():
    folder = DATA / "hdl32-gicp-pair"
    pcd = open_dataset(folder, format="pcd")
    ply = open_dataset(folder, format="ply")
    assert [len(f) for f in pcd] == [69088, 69792]
    assert [f.name for f in ply.files] == ["source.ply", "target.ply"]
    np.testing.assert_array_equal(ply[1].points, pcd[0].points)  # target.ply == 251370668.pcd
    np.testing.assert_array_equal(ply[0].intensity, pcd[1].intensity)
    assert "scalar_intensity" in read_ply(folder / "source.ply")  # CloudCompare's name


def test_mulran_os1_64_keyframes():
    ds = open_dataset(DATA / "mulran-kaist03-os1-64-keyframes")
    assert (ds.loader, len(ds)) == ("pcd", 21)
    assert all(30_000 < n < 45_000 for n in ds.count_points())  # ~37k
    assert ds.timestamps[0] == pytest.approx(1567410201.7452047)  # times.txt row 0
    assert np.all(np.diff(ds.timestamps) > 0)


def test_nclt_packed_bin():
    ds = open_dataset(DATA / "nclt-hdl32-single")
    assert (ds.loader, len(ds)) == ("nclt", 1)
    frame = ds[0]
    assert len(frame) == 188368 // 8
    assert np.unique(frame.ring).tolist() == list(range(32))
    assert frame.timestamp == pytest.approx(1326652795.280148)
    assert np.abs(frame.points).max() < 100  # uint16 * 0.005 m - 100 m


def test_argoverse2_feather_sweeps_with_ground_truth():
    ds = open_dataset(DATA / "av2-lidar-pair")
    assert (ds.loader, len(ds)) == ("feather", 2)
    frames = list(ds)
    assert [len(f) for f in frames] == [pytest.approx(99_200, abs=300)] * 2  # 99.2k / 99.5k
    assert np.unique(frames[0].ring).size == 64
    t_ms = frames[0].time * 1e3
    assert 90 < t_ms.max() < 106  # offsets 2.6-106 ms, shifted to start at 0
    np.testing.assert_allclose(np.diff(ds.timestamps), 0.1, atol=1e-3)
    assert np.linalg.norm(ds.gt_poses[1][:3, 3]) == pytest.approx(0.066, abs=0.005)


def test_orchard_vlp16_pcap_decodes_20_frames_of_16_rings_matching_the_csv_export():
    folder = DATA / "orchard-vlp16-mtls"
    ds = open_dataset(folder / "velodyne_data_20frames_sample.pcap")
    assert (ds.loader, len(ds)) == ("velodyne", 20)
    frame = ds[10]
    assert np.unique(frame.ring).tolist() == list(range(16))
    assert 20_000 < len(frame) < 20_500 and 0.09 < frame.time.max() < 0.11
    assert ds.timestamps[0] == pytest.approx(1533110590.36, abs=0.01)  # device time
    # VeloView's export of the same frame (x right, y forward): every point within 2 cm.
    csv = np.loadtxt(
        folder / "velodyne_data_20frames_sample (Frame 0010).csv",
        delimiter=",",
        skiprows=1,
        usecols=(3, 4, 5, 6, 12),
    )
    xyz = np.column_stack([csv[:, 1], -csv[:, 0], csv[:, 2]])
    distance, nearest = cKDTree(frame.points).query(xyz)
    assert abs(len(csv) - len(frame)) <= 2 and distance.max() < 0.02
    np.testing.assert_array_equal(frame.ring[nearest], np.round((csv[:, 4] + 15) / 2))
    assert np.mean(frame.intensity[nearest] == csv[:, 3]) > 0.99
    assert open_dataset(folder).path.name == ds.path.name  # the folder's only capture


@pytest.mark.parametrize(
    ("pcap", "metadata", "frames", "rings", "valid"),
    [
        ("OS-1-64_1024x10_fw20", "OS-1-64_sensor_config_reduced", 1, 64, 16_700),
        ("OS-2-32-U0_v2.0.0_1024x10", "OS-2-32-U0_v2.0.0_1024x10", 1, 32, 28_500),
        ("OS-0-128-U1_v2.3.0_1024x10", "OS-0-128-U1_v2.3.0_1024x10", 1, 128, 97_300),
        ("OS-1-128_v2.3.0_1024x10_lb_n3", "OS-1-128_v2.3.0_1024x10", 3, 128, 107_500),
    ],
)
def test_ouster_pcaps_with_their_metadata(pcap, metadata, frames, rings, valid):
    ds = open_dataset(DATA / "ouster-sdk-samples" / f"{pcap}.pcap")
    assert (ds.loader, len(ds)) == ("ouster", frames)
    assert Path(ds.metadata).name == f"{metadata}.json"
    frame = ds[0]
    assert len(frame) == pytest.approx(valid, rel=0.01)
    assert frame.ring.max() == rings - 1 and frame.time.max() < 0.1


def test_a_folder_of_several_captures_asks_for_one():
    with pytest.raises(InputError, match="holds 4 recordings .*: name one of them"):
        open_dataset(DATA / "ouster-sdk-samples")


def kitti00_lidar_poses() -> np.ndarray:
    """Official KITTI 00 ground truth (camera cam0 frame) as LiDAR poses: inv(Tr) P Tr, with Tr
    (velodyne -> cam0) from calib.txt; read here independently of the dataset loader."""
    calib = (DATA / "kitti00-scancontext" / "calib.txt").read_text().splitlines()
    Tr = np.eye(4)
    Tr[:3, :4] = np.array(next(x for x in calib if x.startswith("Tr:")).split()[1:], float).reshape(
        3, 4
    )
    rows = np.loadtxt(DATA / "kitti-odometry-gt-poses" / "00.txt").reshape(-1, 3, 4)
    P = np.repeat(np.eye(4)[None], len(rows), axis=0)
    P[:, :3, :4] = rows
    return np.linalg.inv(Tr) @ P @ Tr


@pytest.mark.parametrize("first", [94, 198])
def test_pipeline_relative_motion_on_kitti00_matches_ground_truth(first):
    """The whole pipeline (front end, odometry, scan-to-map) on two consecutive real HDL-64E
    scans: its relative motion matches the RTK/INS ground truth. Bound 3 cm and 0.15 deg: an
    independent GICP agrees with the ground truth to 0.9 cm / 0.02 deg (94) and 1.5 cm / 0.05
    deg (198) (SOURCE.md), so that much is the ground truth's own error; the scans are not
    motion-compensated (0.5 m per sweep) and both are distorted alike but not identically
    (the car accelerates and turns). Measured 0.2 cm / 0.03 deg and 1.5 cm / 0.05 deg."""
    import legofn

    folder = DATA / "kitti00-scancontext"
    pipeline = legofn.Pipeline({"loop": {"method": "none"}}, sensor="hdl64")
    for index in (first, first + 1):
        points = np.fromfile(folder / f"{index:06d}.bin", dtype=np.float32).reshape(-1, 4)
        pipeline.process(points[:, :3], 0.1 * index)
        assert not pipeline.last_frame()["degenerate"]  # a street constrains every direction
    T_world = pipeline.trajectory()
    T_est = np.linalg.inv(T_world[0]) @ T_world[1]
    poses = kitti00_lidar_poses()
    T_true = np.linalg.inv(poses[first]) @ poses[first + 1]
    E = np.linalg.inv(T_true) @ T_est
    angle_deg = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    assert 0.4 < np.linalg.norm(T_true[:3, 3]) < 0.6  # the car moves ~0.5 m per sweep
    assert np.linalg.norm(E[:3, 3]) < 0.03, (T_est[:3, 3], T_true[:3, 3])
    assert angle_deg < 0.15
