"""One call that computes everything `legofn eval` prints and a run's summary stores."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legofn.eval.associate import DEFAULT_MAX_DIFF_S, match_trajectories
from legofn.eval.metrics import AteResult, ate, body_rotation, kitti_drift, rpe
from legofn.geometry import rotation_angle_rad
from legofn.trajectory import Trajectory, cumulative_distance_m, path_length_m

RPE_DELTAS_M = (1.0, 10.0, 100.0)


@dataclass(frozen=True)
class Evaluation:
    """The matched pair, the ATE details (for plots) and the JSON-ready summary."""

    gt: Trajectory
    est: Trajectory
    ate: AteResult
    summary: dict

    def distance_along_gt_m(self) -> np.ndarray:
        return cumulative_distance_m(self.gt.positions_m)


def evaluate(
    gt: Trajectory,
    est: Trajectory,
    align: str = "se3",
    max_diff_s: float = DEFAULT_MAX_DIFF_S,
    rpe_deltas_m: tuple[float, ...] = RPE_DELTAS_M,
    body_frames: bool = False,
) -> Evaluation:
    """ATE after alignment, RPE per delta, KITTI drift and path lengths of gt vs est.

    RPE and drift use the aligned estimate: invariant to an SE(3) alignment, and with Sim(3)
    they then measure the scale-corrected motion. body_frames=True first rotates the estimate's
    body axes onto the ground truth's (a LiDAR trajectory against KITTI's camera poses); the
    lever arm between the two sensors is neglected.
    """
    gt_m, est_m = match_trajectories(gt, est, max_diff_s)
    result = ate(gt_m, est_m, align)
    aligned = result.aligned
    body_deg = 0.0
    if body_frames and aligned.has_orientation and gt_m.has_orientation:
        R_x = body_rotation(gt_m, aligned)
        aligned = Trajectory(aligned.positions_m, aligned.rotations @ R_x, aligned.stamps_s)
        body_deg = float(np.degrees(rotation_angle_rad(R_x)))
    summary = {
        "align": align,
        "scale": result.alignment.scale,
        "poses_gt": len(gt),
        "poses_est": len(est),
        "poses_matched": len(gt_m),
        "gt_has_orientation": gt.has_orientation,
        "body_rotation_deg": body_deg,
        "ate": result.stats,
        "rpe": {_delta_key(d): rpe(gt_m, aligned, d) for d in rpe_deltas_m},
        "drift": kitti_drift(gt_m, aligned),
        "path_length_m": path_length_m(est.positions_m),
        "gt_path_length_m": path_length_m(gt.positions_m),
    }
    return Evaluation(gt_m, aligned, result, summary)


def _delta_key(delta_m: float) -> str:
    return f"{delta_m:g}m"
