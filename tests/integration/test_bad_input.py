"""Bad input through the command line: one line naming the file and the problem, exit code 2,
never a traceback."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.cli import main
from legofn.io import write_pcd, write_poses_kitti
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore


def _info(capsys, *args) -> tuple[int, str, str]:
    code = main(["info", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def _assert_one_line_error(capsys, args, path, problem):
    code, _, err = _info(capsys, *args)
    assert code == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("legofn info: error: ")
    assert str(path) in lines[0] and problem in lines[0], lines[0]


def _scans(folder, n=2):
    folder.mkdir(exist_ok=True)
    for i in range(n):
        np.random.default_rng(i).uniform(-30, 30, (200, 4)).astype("f4").tofile(
            folder / f"{i:06d}.bin"
        )
    return folder


def test_bin_whose_size_is_not_a_multiple_of_16(tmp_path, capsys):
    path = tmp_path / "000000.bin"
    path.write_bytes(np.ones(41, dtype="f4").tobytes())  # 164 bytes
    _assert_one_line_error(capsys, [path], path, "size 164 bytes is not a multiple of 16")
    folder = _scans(tmp_path / "seq")
    (folder / "000002.bin").write_bytes(np.full(38, 5.0, dtype="f4").tobytes())  # 152 bytes
    code, _, _ = _info(capsys, folder, "--sample", "1")  # only frame 0 read: fine
    assert code == 0
    _assert_one_line_error(capsys, [folder], folder / "000002.bin", "not a multiple of 16")


def test_pcd_with_a_broken_header(tmp_path, capsys):
    good = tmp_path / "good.pcd"
    write_pcd(good, np.zeros((10, 3)))
    text = good.read_bytes()
    broken = tmp_path / "broken.pcd"
    broken.write_bytes(text.replace(b"SIZE 4 4 4", b"SIZE 4 4"))
    _assert_one_line_error(capsys, [broken], broken, "FIELDS/SIZE/TYPE/COUNT have 3/2/3/3")
    no_data = tmp_path / "no_data.pcd"
    no_data.write_bytes(text.replace(b"DATA binary\n", b""))
    _assert_one_line_error(capsys, [no_data], no_data, "broken PCD header: no DATA line")
    points = tmp_path / "points.pcd"
    points.write_bytes(text.replace(b"POINTS 10", b"POINTS 12"))
    _assert_one_line_error(capsys, [points], points, "POINTS 12 != WIDTH 10 x HEIGHT 1")
    garbage = tmp_path / "garbage.pcd"
    garbage.write_bytes(bytes(range(256)) * 40)
    _assert_one_line_error(capsys, [garbage], garbage, "not a PCD file")


def test_empty_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("no scans here")
    _assert_one_line_error(capsys, [tmp_path], tmp_path, "folder holds no scans")


def test_scan_with_nan_and_inf_points_is_read_with_them_dropped_and_counted(tmp_path, capsys):
    scan = np.random.default_rng(0).uniform(-30, 30, (500, 4)).astype("f4")
    scan[:7, 0] = np.nan  # RoboSense drivers emit NaN for missing returns
    scan[7:9, 1] = -np.inf
    write_pcd(tmp_path / "rs16.pcd", {k: scan[:, i] for i, k in enumerate("xyzi")})
    code, out, err = _info(capsys, tmp_path / "rs16.pcd")
    assert code == 0 and err == ""
    assert "9 points dropped" in out and "min 491" in out


def test_bag_without_the_topic(tmp_path, capsys):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    bag = tmp_path / "bag"
    with Writer(bag) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        String = ts.types["std_msgs/msg/String"]
        writer.write(conn, 1, ts.serialize_cdr(String("hi"), "std_msgs/msg/String"))
    _assert_one_line_error(capsys, [bag], bag, "no sensor_msgs/PointCloud2 topic")
    _assert_one_line_error(
        capsys,
        [bag, "--topic", "/points"],
        bag,
        "no PointCloud2 topic '/points' (PointCloud2 topics: none)",
    )
    corrupt = tmp_path / "corrupt.bag"
    corrupt.write_bytes(b"#ROSBAG V2.0\n" + bytes(300))
    _assert_one_line_error(capsys, [corrupt], corrupt, "not a readable bag")


def test_ground_truth_file_with_a_bad_line(tmp_path, capsys):
    folder = _scans(tmp_path / "seq", n=3)
    gt = tmp_path / "gt.txt"
    write_poses_kitti(gt, np.tile(np.eye(4), (3, 1, 1)))
    lines = gt.read_text().splitlines()
    lines[1] = lines[1].rsplit(" ", 1)[0]  # 11 numbers
    gt.write_text("\n".join(lines) + "\n")
    _assert_one_line_error(capsys, [folder, "--gt", gt], gt, "line 2: expected 12 numbers")
    (folder / "poses.txt").write_text(
        "1 0 0 0 0 1 0 0 0 0 1 0\n" * 2 + "1 0 0 0 0 1 0 zero 0 0 1 0\n"
    )
    _assert_one_line_error(capsys, [folder], folder / "poses.txt", "line 3: not a number")
    (folder / "poses.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n" * 2)
    _assert_one_line_error(capsys, [folder], folder / "poses.txt", "has 2 poses for 3 scans")


def test_path_that_does_not_exist(tmp_path, capsys):
    missing = tmp_path / "nowhere"
    _assert_one_line_error(capsys, [missing], missing, "no such file or folder")
    folder = _scans(tmp_path / "seq")
    _assert_one_line_error(capsys, [folder, "--gt", missing], missing, "no such ground-truth file")


@pytest.mark.parametrize(
    ("name", "content", "problem"),
    [
        (
            "cloud.ply",
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n",
            "truncated PLY",
        ),
        ("cloud.ply", b"PLY?", "not a PLY file"),
        ("capture.pcap", b"\x00" * 64, "capture"),
        ("scan.xyz", b"1 2 3\n", "unknown kind of recording"),
    ],
)
def test_other_unreadable_files(tmp_path, capsys, name, content, problem):
    path = tmp_path / name
    path.write_bytes(content)
    _assert_one_line_error(capsys, [path], path, problem)


def test_npy_with_the_wrong_shape(tmp_path, capsys):
    np.save(tmp_path / "flat.npy", np.zeros(12))
    _assert_one_line_error(capsys, [tmp_path / "flat.npy"], tmp_path / "flat.npy", "(N, 3)")
