"""Front end and odometry through the bindings: synthetic checks and two real KITTI 00 scans."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest
from legofn import _core
from legofn.sensors import load_preset

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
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


KITTI_RAW = DATA / "kitti-raw-sfnd-seq"


def run_odometry(frames, preset: dict) -> tuple[np.ndarray, np.ndarray, int]:
    """Front end + scan-to-scan odometry over (points, time) pairs, without a de-skew guess.
    Returns the per-scan motions T_prev_curr (first dropped), the poses and the degenerate count."""
    frontend, odometry = _core.FrontEnd(preset), _core.Odometry()
    steps, poses, degenerate = [], [], 0
    for points, times in frames:
        r = odometry.update(frontend.process(points, time=times))
        steps.append(r["T_prev_curr"])
        poses.append(odometry.T_odom_lidar.copy())
        degenerate += r["degenerate"]
    return np.array(steps[1:]), np.array(poses), degenerate


def test_kitti_raw_trajectory_is_smooth():
    from legofn.datasets import open_dataset

    ds = open_dataset(KITTI_RAW)
    steps, _, degenerate = run_odometry(
        ((ds[i].points, None) for i in range(len(ds))), sensor_dict("hdl64")
    )
    assert len(steps) == len(ds) - 1 == 49
    assert degenerate == 0  # a street with buildings constrains every direction
    step_m = np.linalg.norm(steps[:, :3, 3], axis=1)
    yaw_deg = np.degrees(np.arctan2(steps[:, 1, 0], steps[:, 0, 0]))
    # A car driving forward at 10 Hz: every step moves forward (measured 0.28-0.44 m; an
    # independent faster_gicp registration of the raw clouds gives 0.32-0.46 m on sampled pairs).
    assert np.all(steps[:, 0, 3] > 0.15) and np.all(step_m < 1.0)
    # Non-holonomic: little sideways or vertical motion per step (measured < 0.03 m, < 0.02 m).
    assert np.all(np.abs(steps[:, 1, 3]) < 0.1) and np.all(np.abs(steps[:, 2, 3]) < 0.06)
    # No jumps: the speed changes by less than 0.05 m per step between steps, i.e. under
    # 5 m/s^2 (a car brakes at most ~8 m/s^2; measured max 0.022 m), and the yaw rate by less
    # than 0.5 deg per step (measured max 0.12 deg).
    assert np.abs(np.diff(step_m)).max() < 0.05
    assert np.abs(np.diff(yaw_deg)).max() < 0.5
    # Plausible distance: 49 steps at the measured speed (16.6 m; gicp ~17.5 m).
    assert 12.0 < step_m.sum() < 25.0


@pytest.mark.parametrize("seed", [0, 1])
def test_simulated_orchard_odometry_drift_is_bounded(seed):
    from legofn.sim import simulate

    seq = simulate(scenario="demo", sensor="rs16", seed=seed, frames=60)
    frames = (
        (s[:, :3].astype(np.float64), t) for s, t in zip(seq.scans, seq.point_times, strict=True)
    )
    steps, poses, _ = run_odometry(frames, sensor_dict("rs16"))
    gt = np.linalg.inv(seq.poses[0]) @ np.asarray(seq.poses)
    distance_m = np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1).sum()
    assert distance_m > 5.0
    end_error_m = np.linalg.norm(poses[-1, :3, 3] - gt[-1, :3, 3])
    # Scan-to-scan odometry alone, with grass, ground bumps, sway and range noise: the end point
    # drifted 1.7-12 % of the ~6.5 m travelled over seeds 0-3 (the ground step has few flat
    # points on rough terrain, so tz and pitch drift most). 20 % keeps a margin over the worst
    # measured seed while a broken step (a sign error, a lost axis) lands far above it.
    assert end_error_m < 0.20 * distance_m
    # Each step matches the true motion within a few cm (mean 1.9-2.2 cm in norm, seeds 0-3).
    T_true = np.linalg.inv(gt[:-1]) @ gt[1:]
    step_error_m = np.linalg.norm((np.linalg.inv(T_true) @ steps)[:, :3, 3], axis=1)
    assert step_error_m.mean() < 0.04
