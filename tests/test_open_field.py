"""Degenerate geometry: a robot leaves a small orchard block and drives straight on across an
open field (simulated rs16, default realism: bumpy rough ground, grass, range noise, motion
distortion), where the sensor sees only ground and the receding block. Ground constrains (tz,
roll, pitch) only; (tx, ty, yaw) must follow the constant-velocity motion model instead of
the few spurious "edges" of grass and bumps (issue 5; on the simulated farm road the steps
jumped by up to 3 m and the heading flipped)."""

from __future__ import annotations

import numpy as np
import pytest
from legofn.pipeline import Pipeline
from legofn.sim import scenarios, simulate
from legofn.sim.orchard import Block

SPEED_MPS = 1.5  # as the farm: 0.15 m per sweep


def _open_field() -> scenarios.Plan:
    """A 4-row, 20 m block; the path runs along aisle 2 and then 80 m on across open ground."""
    b = Block(4, 20.0)
    path = np.array([[2.0, 1.5 * 4.5], [100.0, 1.5 * 4.5]])
    return scenarios.Plan([b], path, SPEED_MPS, people=0, structures=0)


def _track(seed: int):
    """(estimated, true) T_first_lidar of every sweep."""
    mp = pytest.MonkeyPatch()
    mp.setitem(scenarios.SCENARIOS, "open_field_test", _open_field)
    try:
        seq = simulate("open_field_test", sensor="rs16", seed=seed, frames=560)
    finally:
        mp.undo()
    pipeline = Pipeline({"loop": {"method": "none"}}, sensor="rs16")
    for points, t_s, point_times in zip(seq.scans, seq.times, seq.point_times, strict=True):
        pipeline.process(points[:, :3], float(t_s), time=point_times)
    return np.asarray(pipeline.trajectory()), np.asarray(seq.poses)


@pytest.mark.parametrize("seed", [0, 1])
def test_open_field_is_tracked_without_divergence(seed):
    """560 sweeps = 84 m, of which the last ~65 m see no tree within 10 m. Bounds: a step is
    0.15 m; no step may be off by more than 0.3 m (a jump: the farm failure gave 0.5-3 m; in the
    block the steps are 2-6 cm off), and the end may be off by at most 10 % of the path (8 m;
    the farm failure ended tens of metres off with the heading flipped), heading within 10 deg.
    Across 65 m without a feature the motion model holds the yaw rate the robot entered with,
    so some drift is expected of any LiDAR-only odometry: measured 5.0 / 6.6 / 3.8 m at the end
    and 5.7 / 6.6 / 0.7 deg on seeds 0 / 1 / 2, largest step errors 0.10 / 0.11 / 0.09 m;
    without the motion-model prior in mapping, seed 0 ended 39 m and 18 deg off."""
    est, gt = _track(seed)
    assert est.shape == gt.shape
    step_est = np.linalg.inv(est[:-1]) @ est[1:]
    step_gt = np.linalg.inv(gt[:-1]) @ gt[1:]
    step_err = np.linalg.norm((np.linalg.inv(step_gt) @ step_est)[:, :3, 3], axis=1)
    path_m = np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1).sum()
    assert path_m > 80.0
    assert step_err.max() < 0.3, f"largest step error {step_err.max():.2f} m"
    end = np.linalg.inv(gt[-1]) @ est[-1]
    assert np.linalg.norm(end[:3, 3]) < 0.10 * path_m
    assert np.degrees(np.arccos(np.clip(end[0, 0], -1, 1))) < 10.0
