"""Scan-to-scan odometry on simulated orchard sequences (legofn.sim, default realism: rough
ground, grass, porous crowns, range noise, motion distortion): large steps are not short, and
an orchard row is not declared degenerate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from legofn import _core
from legofn.sensors import load_preset
from legofn.sim import simulate


def odometry_steps(sensor: str, stride: int, frames: int, seed: int):
    """(estimated T_prev_curr, true T_prev_curr, degenerate count) of front end + odometry."""
    seq = simulate(scenario="demo", sensor=sensor, seed=seed, frames=frames, stride=stride)
    frontend = _core.FrontEnd(dataclasses.asdict(load_preset(sensor)))
    odometry = _core.Odometry()
    steps, degenerate = [], 0
    for scan, times in zip(seq.scans, seq.point_times, strict=True):
        r = odometry.update(frontend.process(scan[:, :3].astype(np.float64), time=times))
        steps.append(r["T_prev_curr"])
        degenerate += r["degenerate"]
    gt = np.asarray(seq.poses)
    return np.array(steps[1:]), np.linalg.inv(gt[:-1]) @ gt[1:], degenerate


@pytest.mark.parametrize(("sensor", "stride"), [("rs16", 5), ("hdl64", 4)])
def test_large_steps_are_not_short(sensor, stride):
    """Every 4th-5th sweep: 0.5-0.7 m and up to 2 deg per step. The summed step length is within
    5 % of the truth (measured 0.1 % to 3.0 % over, seeds 0-1: the crowns' silhouettes pull it
    short on noise-free sweeps, the realism's motion distortion long) and the steps within a few
    cm: mean measured 2.3-3.7 cm, set by the grass, bumps and porous crowns rather than by the
    step size (stride 1 gives ~2 cm). Rough ground leaves 10-30 flat matches, so a sweep whose
    roll or tz is frozen at the constant-velocity prior can be off by up to 15 cm in tz (seed 1);
    0.2 m bounds that, a lost axis lands far above."""
    est, true, _ = odometry_steps(sensor, stride, frames=20, seed=0)
    length_est = np.linalg.norm(est[:, :3, 3], axis=1).sum()
    length_true = np.linalg.norm(true[:, :3, 3], axis=1).sum()
    assert length_true > 8.0
    assert abs(length_est / length_true - 1.0) < 0.05
    error_m = np.linalg.norm((np.linalg.inv(true) @ est)[:, :3, 3], axis=1)
    assert error_m.mean() < 0.05 and error_m.max() < 0.20


def test_orchard_row_is_not_degenerate():
    """Trunk rows constrain (tx, ty, yaw), the ground (tz, roll, pitch) even where rough ground
    leaves only 10-30 flat matches per sweep, all inside the aisle. LOAM's raw eigenvalue
    threshold (10, m and rad mixed) flagged 15-21 of 24 such sweeps; counted in matches
    (unit-free equations, threshold 1) 0-2 are (seeds 0-2)."""
    _, _, degenerate = odometry_steps("rs16", 1, frames=25, seed=1)
    assert degenerate <= 2
