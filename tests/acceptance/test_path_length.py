"""Scale: the estimated path is as long as the driven one. Simulated rs16 (16 beams), default
realism (bumpy ground with floor relief and grass clumps, crowns of fixed leaves, range noise,
mixed pixels, motion distortion, the ride over the floor), between tree rows, loop closure off so
that the odometry and mapping are what is measured.

Sequences scored elsewhere came out 0.3-0.8 % short (Sim(3) scale 1.003-1.008). Causes found
here: mapping matched silhouette edges (trunk flanks, crown outlines) against sub-map edges laid
down from earlier viewpoints; a silhouette's place on the object moves with the viewer, so those
matches pulled each scan back towards the keyframes (MappingConfig::edge_weight). Between porous
crowns the canopy's surface matches do the same, the more the farther the scan is from the newest
keyframe: with keyframes every 1 m the straight drive was 0.17-0.31 % short (seeds 0-2), every
0.5 m (KeyframeConfig::distance_m) it keeps its length on average over seeds. The loop with
headland turns is still short: a strict expected failure."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from legofn.pipeline import Pipeline
from legofn.sim import scenarios, simulate
from legofn.sim.orchard import Block

# Path length over poses 2 s apart (every 20th sweep): the per-sweep jitter of a few cm would
# otherwise add its own length (~1 % over 0.1 m steps) to the estimate.
STEP_SWEEPS = 20
TOLERANCE = 0.001  # 0.1 % of the path: the goal, for the bias (the mean over seeds)
GUARD = 0.002  # 0.2 %: any one seed (the spread over seeds is ~0.1 %)
SEEDS = [0, 1, 2, 3, 4]


def _straight() -> scenarios.Plan:
    """A 60 m block of six rows, driven straight down the middle aisle at 1 m/s."""
    b = Block(6, 60.0)
    return scenarios.Plan([b], b.aisle(3, True, x_from=2.0, x_to=58.0), 1.0, people=0)


def _length_m(poses: np.ndarray) -> float:
    p = poses[::STEP_SWEEPS, :3, 3]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _length_ratio(scenario: str, seed: int, frames: int) -> tuple[float, float]:
    """(estimated / true path length, true path length in m)."""
    mp = pytest.MonkeyPatch()
    mp.setitem(scenarios.SCENARIOS, "straight_path_length_test", _straight)
    try:
        seq = simulate(scenario, sensor="rs16", seed=seed, frames=frames)
    finally:
        mp.undo()
    pipeline = Pipeline({"loop": {"method": "none"}}, sensor="rs16")
    for points, t_s, point_times in zip(seq.scans, seq.times, seq.point_times, strict=True):
        pipeline.process(points[:, :3], float(t_s), time=point_times)
    est, gt = np.asarray(pipeline.trajectory()), np.asarray(seq.poses)
    assert est.shape == gt.shape
    return _length_m(est) / _length_m(gt), _length_m(gt)


@functools.cache
def _straight_ratio(seed: int) -> tuple[float, float]:
    return _length_ratio("straight_path_length_test", seed, 300)


@pytest.mark.parametrize("seed", SEEDS)
def test_straight_drive_between_rows_stays_within_a_fifth_of_a_percent(seed):
    """300 sweeps, 29 m. Measured (seeds 0-4): 1.00045, 1.00011, 1.00076, 0.99894, 0.99873; with
    keyframes every 1 m (seeds 0-2) 0.99833, 0.99691, 0.99778."""
    ratio, true_m = _straight_ratio(seed)
    assert true_m > 25.0
    assert abs(ratio - 1.0) < GUARD, f"seed {seed}: estimated / true length {ratio:.5f}"


def test_straight_drive_between_rows_keeps_its_length_on_average():
    """No scale bias: the mean over the seeds is within 0.1 % (measured +0.0 %; with keyframes
    every 1 m it was -0.23 % over seeds 0-2)."""
    ratios = [_straight_ratio(seed)[0] for seed in SEEDS]
    assert abs(np.mean(ratios) - 1.0) < TOLERANCE, f"ratios {np.round(ratios, 5)}"


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="the demo loop (15 m rows, headland turns) comes out 0.2-0.4 % short (0.9962 / "
    "0.9984 / 0.9957, seeds 0-2; with keyframes every 1 m 0.9942, seed 0), where the straight "
    "drive keeps its length: the turns, whose heading is weakly observed between short rows",
)
@pytest.mark.parametrize("seed", [0])
def test_loop_between_rows_keeps_its_length(seed):
    """The demo scene: out in aisle 2, back in aisle 3, into aisle 2 again (540 sweeps, 66 m)."""
    ratio, true_m = _length_ratio("demo", seed, None)
    assert true_m > 60.0
    assert abs(ratio - 1.0) < TOLERANCE, f"seed {seed}: estimated / true length {ratio:.5f}"
