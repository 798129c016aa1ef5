"""ROS 1, ROS 2 sqlite3 and ROS 2 mcap bags with PointCloud2, written here with rosbags."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from legofn.datasets import open_dataset
from legofn.errors import InputError
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

PC2 = "sensor_msgs/msg/PointCloud2"
STAMP0_S = 1_700_000_000.25


def _cloud(typestore, i: int, n: int = 64, big_endian: bool = False):
    """An Ouster-like layout: x y z, padding, intensity, t (uint32 ns), ring (uint16);
    organized as 2 rows with 8 bytes of padding at the end of each row."""
    types = typestore.types
    PointField, Header, Time = (
        types["sensor_msgs/msg/PointField"],
        types["std_msgs/msg/Header"],
        types["builtin_interfaces/msg/Time"],
    )
    layout = [
        ("x", 0, 7),
        ("y", 4, 7),
        ("z", 8, 7),
        ("intensity", 16, 7),
        ("t", 20, 6),
        ("ring", 24, 4),
    ]
    point_step, width, height = 32, n // 2, 2
    row_step = point_step * width + 8
    order = ">" if big_endian else "<"
    dtype = np.dtype(
        {
            "names": [f for f, _, _ in layout],
            "formats": [order + c for c in ("f4", "f4", "f4", "f4", "u4", "u2")],
            "offsets": [o for _, o, _ in layout],
            "itemsize": point_step,
        }
    )
    pts = np.zeros(n, dtype=dtype)
    pts["x"] = np.arange(n) + 100 * i
    pts["y"] = -np.arange(n)
    pts["z"] = 0.5
    pts["intensity"] = np.arange(n) * 2
    pts["t"] = np.arange(n) * 1_000_000  # 1 ms apart, in ns
    pts["ring"] = np.arange(n) % 16
    pts["x"][3] = np.nan
    rows = np.zeros((height, row_step), dtype=np.uint8)
    rows[:, : point_step * width] = pts.view(np.uint8).reshape(height, -1)
    stamp = STAMP0_S + 0.1 * i
    time = Time(sec=int(stamp), nanosec=round(stamp % 1 * 1e9))
    ros1 = "seq" in Header.__dataclass_fields__
    return types[PC2](
        header=Header(**({"seq": i} if ros1 else {}), stamp=time, frame_id="os"),
        height=height,
        width=width,
        fields=[PointField(name=f, offset=o, datatype=d, count=1) for f, o, d in layout],
        is_bigendian=big_endian,
        point_step=point_step,
        row_step=row_step,
        data=rows.ravel(),
        is_dense=False,
    )


def _write_ros2(path, topics=("/points",), frames=3):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer2(path) as writer:
        conns = [writer.add_connection(t, PC2, typestore=ts) for t in topics]
        for i in range(frames):
            for conn in conns:
                writer.write(
                    conn, int((STAMP0_S + 0.1 * i) * 1e9), ts.serialize_cdr(_cloud(ts, i), PC2)
                )
    return path


def _write_ros1(path, big_endian=False, frames=3):
    ts = get_typestore(Stores.ROS1_NOETIC)
    with Writer1(path) as writer:
        conn = writer.add_connection("/velodyne_points", PC2, typestore=ts)
        imu = writer.add_connection("/imu", "std_msgs/msg/String", typestore=ts)
        for i in range(frames):
            raw = ts.serialize_ros1(_cloud(ts, i, big_endian=big_endian), PC2)
            writer.write(conn, int((STAMP0_S + 0.1 * i) * 1e9), raw)
            String = ts.types["std_msgs/msg/String"]
            writer.write(
                imu,
                int((STAMP0_S + 0.1 * i) * 1e9),
                ts.serialize_ros1(String("x"), "std_msgs/msg/String"),
            )
    return path


def _write_mcap(tmp_path, frames=3):
    """A ROS 2 mcap bag: the mcap file written with the mcap package, metadata.yaml as ros2 bag
    record writes it (taken from an sqlite3 bag of the same messages)."""
    from mcap.writer import Writer as McapWriter

    ts = get_typestore(Stores.ROS2_HUMBLE)
    reference = _write_ros2(tmp_path / "ref", frames=frames)
    bag = tmp_path / "mcap_bag"
    bag.mkdir()
    msgdef, _ = ts.generate_msgdef(PC2, ros_version=2)
    with open(bag / "mcap_bag_0.mcap", "wb") as f:
        writer = McapWriter(f)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(name=PC2, encoding="ros2msg", data=msgdef.encode())
        channel = writer.register_channel("/points", message_encoding="cdr", schema_id=schema)
        for i in range(frames):
            t_ns = int((STAMP0_S + 0.1 * i) * 1e9)
            raw = bytes(ts.serialize_cdr(_cloud(ts, i), PC2))
            writer.add_message(channel, log_time=t_ns, data=raw, publish_time=t_ns)
        writer.finish()
    meta = yaml.safe_load((reference / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["storage_identifier"] = "mcap"
    info["relative_file_paths"] = ["mcap_bag_0.mcap"]
    for entry in info.get("files", []):
        entry["path"] = "mcap_bag_0.mcap"
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    return bag


def _check(ds, loader: str, frames: int = 3):
    assert ds.loader == loader
    assert len(ds) == frames
    assert ds.duration_s == pytest.approx(0.1 * (frames - 1), abs=1e-3)  # from the bag index
    np.testing.assert_allclose(ds.timestamps, STAMP0_S + 0.1 * np.arange(frames), atol=1e-6)
    seen = list(ds)
    assert [f.index for f in seen] == list(range(frames))
    f = seen[1]
    assert f.points.shape == (63, 3) and f.num_invalid == 1  # the NaN point is dropped
    expected_x = np.delete(np.arange(64.0), 3) + 100
    np.testing.assert_array_equal(f.points[:, 0], expected_x)
    np.testing.assert_array_equal(f.points[:, 1], -np.delete(np.arange(64.0), 3))
    np.testing.assert_array_equal(f.ring, np.delete(np.arange(64) % 16, 3))
    np.testing.assert_allclose(f.time, np.delete(np.arange(64), 3) * 1e-3, atol=1e-7)  # ns -> s
    assert f.intensity is not None and f.intensity[-1] == 126
    np.testing.assert_array_equal(ds[2].points[:, 0], expected_x + 100)


def test_ros2_sqlite3_bag(tmp_path):
    _check(open_dataset(_write_ros2(tmp_path / "bag")), "rosbag2")


def test_ros2_mcap_bag(tmp_path):
    bag = _write_mcap(tmp_path)
    _check(open_dataset(bag), "rosbag2")
    _check(open_dataset(bag / "mcap_bag_0.mcap"), "rosbag2")  # the file inside works too


@pytest.mark.parametrize("big_endian", [False, True])
def test_ros1_bag_picks_the_only_pointcloud2_topic(tmp_path, big_endian):
    ds = open_dataset(_write_ros1(tmp_path / "run.bag", big_endian=big_endian))
    assert ds.topic == "/velodyne_points"
    _check(ds, "rosbag1")


def test_several_topics_need_topic_and_name_them(tmp_path):
    bag = _write_ros2(tmp_path / "bag", topics=("/front/points", "/rear/points"), frames=2)
    with pytest.raises(InputError, match="/front/points, /rear/points"):
        open_dataset(bag)
    assert open_dataset(bag, topic="/rear/points").topic == "/rear/points"
    with pytest.raises(InputError, match="no PointCloud2 topic '/top'.*/front/points"):
        open_dataset(bag, topic="/top")


def test_bag_ground_truth_is_matched_by_time(tmp_path):
    bag = _write_ros2(tmp_path / "bag")
    gt = tmp_path / "gt_tum.txt"
    lines = [f"{STAMP0_S + 0.1 * i + 0.004:.6f} {i + 1.0} 2 0 0 0 0 1" for i in range(3)]
    gt.write_text("\n".join(lines) + "\n")
    ds = open_dataset(bag, gt=gt)
    np.testing.assert_allclose(ds.gt_poses[:, 0, 3], [0, 1, 2])  # relative to the first scan
    np.testing.assert_allclose(ds.gt_poses[:, 1, 3], 0)
    gt.write_text("\n".join(f"{STAMP0_S + 5 + 0.1 * i:.6f} 0 0 0 0 0 0 1" for i in range(3)) + "\n")
    with pytest.raises(InputError, match="no pose within 20 ms of scan 0"):
        open_dataset(bag, gt=gt)
