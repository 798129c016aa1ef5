"""GNSS ground truth: WGS84 -> local ENU, 4-column position files."""

from pathlib import Path

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.eval import Trajectory, evaluate, geodetic_to_enu, path_length_m
from legofn.eval.gnss import WGS84_A_M, WGS84_E2, read_position_file

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


def test_enu_of_exact_geometric_cases():
    # origin maps to 0; straight up is +U; along the equator the chord is exact
    enu = geodetic_to_enu([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 50.0, 0.0])
    assert np.allclose(enu[0], 0.0)
    assert np.allclose(enu[1], [0.0, 0.0, 50.0], atol=1e-9)
    dlon = np.radians(1.0)
    assert np.allclose(
        enu[2], [WGS84_A_M * np.sin(dlon), 0.0, WGS84_A_M * (np.cos(dlon) - 1.0)], atol=1e-6
    )


def test_enu_north_step_matches_meridian_radius():
    lat0 = 38.5  # a mid-latitude orchard
    dlat = 1e-4
    enu = geodetic_to_enu([lat0, lat0 + dlat], [120.0, 120.0], [30.0, 30.0])
    phi = np.radians(lat0)
    meridian_radius = WGS84_A_M * (1 - WGS84_E2) / (1 - WGS84_E2 * np.sin(phi) ** 2) ** 1.5
    north = (meridian_radius + 30.0) * np.radians(dlat)
    assert enu[1, 1] == pytest.approx(north, rel=1e-6)
    assert abs(enu[1, 0]) < 1e-6


def test_lla_file_with_header_is_position_only_ground_truth(tmp_path):
    # a robot driving a 20 m x 10 m rectangle, logged as lat/lon fixes
    lat0, lon0 = 40.0, 116.3
    t = np.arange(0, 60.0, 0.5)
    east = np.interp(t, [0, 20, 30, 50, 60], [0, 20, 20, 0, 0])
    north = np.interp(t, [0, 20, 30, 50, 60], [0, 0, 10, 10, 0])
    r_n = WGS84_A_M * (1 - WGS84_E2) / (1 - WGS84_E2 * np.sin(np.radians(lat0)) ** 2) ** 1.5
    r_e = WGS84_A_M / np.sqrt(1 - WGS84_E2 * np.sin(np.radians(lat0)) ** 2)
    lat = lat0 + np.degrees(north / r_n)
    lon = lon0 + np.degrees(east / (r_e * np.cos(np.radians(lat0))))
    f = tmp_path / "fix.csv"
    rows = "\n".join(f"{a:.3f},{b:.10f},{c:.10f},12.0" for a, b, c in zip(t, lat, lon, strict=True))
    f.write_text("time,latitude,longitude,altitude\n" + rows + "\n")
    gt = read_position_file(f)
    assert not gt.has_orientation and len(gt) == len(t)
    assert np.allclose(gt.positions_m[:, 0], east, atol=0.01)
    assert np.allclose(gt.positions_m[:, 1], north, atol=0.01)
    # a LiDAR trajectory of the same drive, in a frame rotated by 0.5 rad
    c, s = np.cos(0.5), np.sin(0.5)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    est = Trajectory(np.stack([east, north, np.zeros_like(t)], axis=1) @ R.T, None, t)
    result = evaluate(gt, est, rpe_deltas_m=(1.0,)).summary
    assert result["ate"]["rmse"] < 0.01 and result["drift"] is None


def test_bad_position_files_name_file_and_line(tmp_path):
    f = tmp_path / "fix.txt"
    f.write_text("0 1 2 3\n1 2 3\n")
    with pytest.raises(InputError, match=r"fix.txt: line 2: expected 4 columns"):
        read_position_file(f)
    f.write_text("t lat lon alt\n0 95.0 10.0 3.0\n")
    with pytest.raises(InputError, match="out of range"):
        read_position_file(f)
    with pytest.raises(InputError, match="no such file"):
        read_position_file(tmp_path / "missing.txt")


def _write_fix_bag(path, stamps, lat, lon, alt, ros1: bool) -> None:
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    names = ("NavSatFix", "NavSatStatus", "Header", "Time")
    prefix = ["sensor_msgs/msg/", "sensor_msgs/msg/", "std_msgs/msg/", "builtin_interfaces/msg/"]
    Fix, Status, Header, Time = (ts.types[p + n] for p, n in zip(prefix, names, strict=True))
    if ros1:
        from rosbags.rosbag1 import Writer

        writer, serialize = Writer(path), ts.serialize_ros1
    else:
        from rosbags.rosbag2 import Writer

        try:  # rosbags >= 0.10 asks for the storage version, 0.9 has none
            writer = Writer(path, version=8)
        except TypeError:
            writer = Writer(path)
        serialize = ts.serialize_cdr
    with writer as w:
        conn = w.add_connection("/gnss/fix", Fix.__msgtype__, typestore=ts)
        for i, t in enumerate(stamps):
            sec, nsec = int(t), int(round((t % 1) * 1e9))
            header = Header(seq=i, stamp=Time(sec=sec, nanosec=nsec), frame_id="gps") if ros1 \
                else Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="gps")  # fmt: skip
            status = Status(status=-1 if i == 3 else 2, service=1)  # one message without a fix
            msg = Fix(header=header, status=status, latitude=lat[i], longitude=lon[i],
                      altitude=alt[i], position_covariance=np.zeros(9),
                      position_covariance_type=0)  # fmt: skip
            w.write(conn, int(t * 1e9), serialize(msg, Fix.__msgtype__))


@pytest.mark.parametrize("ros1", [False, True])
def test_navsatfix_bag_is_position_only_ground_truth(tmp_path, ros1):
    from legofn.eval import load_trajectory

    lat0, lon0 = 41.6, 0.6  # Lleida
    t = 1533110590.0 + np.arange(40) * 0.2
    north = np.linspace(0, 30, 40)
    lat = lat0 + np.degrees(north / 6.3626e6)  # about the meridian radius there
    lon = np.full(40, lon0)
    bag = tmp_path / ("fix.bag" if ros1 else "fix_ros2")
    _write_fix_bag(bag, t, lat, lon, np.full(40, 200.0), ros1)
    gt = load_trajectory(bag)
    assert len(gt) == 39 and not gt.has_orientation  # the message without a fix is dropped
    assert np.allclose(gt.stamps_s, np.delete(t, 3), atol=1e-6)
    assert np.abs(gt.positions_m[:, 0]).max() < 1e-3  # due north
    assert gt.positions_m[-1, 1] == pytest.approx(30.0, rel=0.01)
    p = gt.positions_m
    est = Trajectory(np.c_[p[:, 1], -p[:, 0], p[:, 2]], None, gt.stamps_s)  # yawed by 90 deg
    assert evaluate(gt, est, rpe_deltas_m=(1.0,)).summary["ate"]["max"] < 1e-6


def test_real_orchard_rtk_track_as_position_only_ground_truth(tmp_path):
    """The MTLS orchard's RTK-GNSS track (UTM, 5 Hz, 769 m up and down tree rows) against an
    estimate 1 % too long in another frame: SE(3) leaves the scale error, Sim(3) removes it."""
    from legofn.eval import load_trajectory

    src = DATA / "orchard-vlp16-mtls" / "GNSS_Track_data_sample.txt"
    rows = np.loadtxt(src)
    hhmmss = rows[:, 0]
    t = (hhmmss // 10000) * 3600 + (hhmmss // 100 % 100) * 60 + hhmmss % 100
    xyz = tmp_path / "rtk.txt"
    np.savetxt(xyz, np.c_[t, rows[:, 2:5]], fmt="%.3f", header="t east north up")
    gt = load_trajectory(xyz)
    assert not gt.has_orientation and 700 < path_length_m(gt.positions_m) < 850
    c, s = np.cos(2.0), np.sin(2.0)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    p = gt.positions_m - gt.positions_m[0]
    est = Trajectory(1.01 * p @ R.T, None, gt.stamps_s)
    se3 = evaluate(gt, est, "se3").summary
    sim3 = evaluate(gt, est, "sim3").summary
    # a segment's error is 1 % of its chord, and the chord is at most the path (the rows turn
    # back every 91 m, so much less): between 0 and 1 %
    assert 0.05 < se3["drift"]["t_err_pct"] <= 1.0 and se3["drift"]["r_err_deg_per_100m"] is None
    assert sim3["drift"]["t_err_pct"] < 1e-6
    assert se3["ate"]["rmse"] > 0.05
    assert sim3["scale"] == pytest.approx(1 / 1.01, rel=1e-9) and sim3["ate"]["max"] < 1e-6


def test_tum_file_of_gnss_fixes_is_position_only(tmp_path):
    from legofn.eval import load_trajectory
    from legofn.io import write_poses_tum

    t = np.arange(50) * 0.2
    T = np.tile(np.eye(4), (50, 1, 1))
    T[:, 0, 3], T[:, 1, 3] = np.cos(t) * 5, np.sin(t) * 5  # driving a circle, quaternion fixed
    write_poses_tum(tmp_path / "gnss.txt", t, T)
    assert not load_trajectory(tmp_path / "gnss.txt").has_orientation
    T[:, :2, :2] = [[[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]] for a in t]
    write_poses_tum(tmp_path / "poses.txt", t, T)  # the same drive with real headings
    assert load_trajectory(tmp_path / "poses.txt").has_orientation
