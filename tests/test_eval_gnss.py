"""GNSS ground truth: WGS84 -> local ENU, 4-column position files."""

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.eval import Trajectory, evaluate, geodetic_to_enu
from legofn.eval.gnss import WGS84_A_M, WGS84_E2, read_position_file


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
