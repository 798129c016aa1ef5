"""Front end and odometry through the bindings: synthetic checks and two real KITTI 00 scans."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest
from legofn import _core
from legofn.sensors import load_preset

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
KITTI = DATA / "kitti00-scancontext"
GT_POSES = DATA / "kitti-odometry-gt-poses" / "00.txt"


def sensor_dict(name: str) -> dict:
    return dataclasses.asdict(load_preset(name))


def ground_plane_scan(preset: dict, height_m: float) -> np.ndarray:
    """Returns of every beam pointing down, on a flat ground height_m below the sensor."""
    angles = np.deg2rad(np.asarray(preset["vertical_angles_deg"]))
    angles = angles[angles < -0.02]
    az = np.linspace(-np.pi, np.pi, preset["columns"], endpoint=False) + np.pi / preset["columns"]
    el, az = np.meshgrid(angles, az)
    rng = height_m / np.sin(-el)
    pts = np.stack(
        [rng * np.cos(el) * np.cos(az), rng * np.cos(el) * np.sin(az), -height_m + 0 * el]
    )
    pts = pts.reshape(3, -1).T
    return pts[np.linalg.norm(pts, axis=1) < preset["max_range_m"]]


@pytest.mark.parametrize("name", ["vlp16", "hdl32", "hdl64", "os1-128"])
def test_flat_ground_is_all_ground(name):
    preset = sensor_dict(name)
    pts = ground_plane_scan(preset, 1.8)
    pts = np.vstack([pts, [[np.nan, 0.0, 0.0], [0.1, 0.0, 0.0]]])  # NaN and too close
    labels = _core.segment(pts, None, preset)
    assert labels.shape == (len(pts),)
    assert np.all(labels[-2:] == -2)
    projected = labels[:-2][labels[:-2] != -2]
    assert len(projected) > 0.95 * (len(pts) - 2)
    assert np.all(projected == 0)


def test_bad_sensor_is_a_value_error():
    preset = sensor_dict("vlp16")
    preset["vertical_angles_deg"] = [1.0]
    with pytest.raises(ValueError, match="vertical angles"):
        _core.FrontEnd(preset)


def load_scan(index: int) -> np.ndarray:
    return np.fromfile(KITTI / f"{index:06d}.bin", dtype=np.float32).reshape(-1, 4)[:, :3]


def lidar_poses() -> np.ndarray:
    """KITTI ground truth (camera frame) turned into LiDAR poses: inv(Tr) P Tr."""
    tr = next(
        line for line in (KITTI / "calib.txt").read_text().splitlines() if line.startswith("Tr:")
    )
    Tr = np.eye(4)
    Tr[:3, :4] = np.array(tr.split()[1:], dtype=float).reshape(3, 4)
    rows = np.loadtxt(GT_POSES).reshape(-1, 3, 4)
    P = np.repeat(np.eye(4)[None], len(rows), axis=0)
    P[:, :3, :4] = rows
    return np.linalg.inv(Tr) @ P @ Tr


@pytest.mark.parametrize("first", [94, 198])
def test_kitti00_pair_matches_ground_truth(first):
    frontend = _core.FrontEnd(sensor_dict("hdl64"))
    odometry = _core.Odometry()
    results = []
    for index in (first, first + 1):
        pts = load_scan(index)
        start = time.perf_counter()
        f = frontend.process(pts)
        elapsed_s = time.perf_counter() - start
        # Sensible segmentation of a 120k-point urban scan.
        assert 0.25 * len(pts) < len(f.ground) < 0.8 * len(pts)
        assert 20 < f.num_clusters < 3000
        assert f.num_dropped_invalid < 0.05 * len(pts)
        assert 200 < len(f.edge_sharp) < 2000
        assert len(f.planar_flat) > 300
        assert elapsed_s < 0.25  # ~20 ms on one core; generous for a loaded machine
        results.append(odometry.update(f))
    assert np.allclose(results[0]["T_prev_curr"], np.eye(4))
    r = results[1]
    assert not r["degenerate"]
    poses = lidar_poses()
    T_true = np.linalg.inv(poses[first]) @ poses[first + 1]
    E = np.linalg.inv(T_true) @ r["T_prev_curr"]
    angle_deg = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    assert np.linalg.norm(E[:3, 3]) < 0.05, (r["T_prev_curr"], T_true)
    assert angle_deg < 0.2
