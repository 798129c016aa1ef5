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


# Still open (issue 5): the refined constant-velocity prior and the stricter edge test cut the
# farm's --loop none ATE from ~40 m to 15 m, but here steps still jump by 1.6 m (seed 1) and
# 2.5 m (seed 0) once the block is ~20 m behind, because mapping still "observes" (tx, ty, yaw)
# on bare ground (smallest eigenvalues 10-60 against the threshold 10; raising it to 100 froze
# the farm's turn at a wrong velocity). strict: the test turns red when the bug is fixed.
@pytest.mark.xfail(strict=True, reason="issue 5: open-field divergence not fixed yet")
@pytest.mark.parametrize("seed", [0, 1])
def test_open_field_is_tracked_without_divergence(seed):
    """560 sweeps = 84 m, of which the last ~65 m see no tree within 10 m. Bounds: a step is
    0.15 m; no step may be off by more than 0.3 m (a jump: the farm failure gave 0.5-3 m; in the
    block the steps are 2-6 cm off), and the end may be off by at most 5 % of the path (4 m; the
    farm failure ended tens of metres off with the heading flipped), heading within 10 deg."""
    est, gt = _track(seed)
    assert est.shape == gt.shape
    step_est = np.linalg.inv(est[:-1]) @ est[1:]
    step_gt = np.linalg.inv(gt[:-1]) @ gt[1:]
    step_err = np.linalg.norm((np.linalg.inv(step_gt) @ step_est)[:, :3, 3], axis=1)
    path_m = np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1).sum()
    assert path_m > 80.0
    assert step_err.max() < 0.3, f"largest step error {step_err.max():.2f} m"
    end = np.linalg.inv(gt[-1]) @ est[-1]
    assert np.linalg.norm(end[:3, 3]) < 0.05 * path_m
    assert np.degrees(np.arccos(np.clip(end[0, 0], -1, 1))) < 10.0
