"""One call that computes everything `legofn eval` prints and a run's summary stores."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legofn.errors import InputError
from legofn.eval.align import umeyama
from legofn.eval.associate import DEFAULT_MAX_DIFF_S, match_trajectories
from legofn.eval.metrics import (
    AteResult,
    ate,
    body_rotation,
    error_stats,
    kitti_drift,
    rpe,
    segment_pairs,
)
from legofn.geometry import rotation_angle_rad
from legofn.trajectory import Trajectory, cumulative_distance_m, path_length_m

RPE_DELTAS_M = (1.0, 10.0, 100.0)
LENGTH_STEP_M = 1.0  # path lengths for the length error: one pose per metre of ground truth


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
    """ATE after alignment, RPE per delta, KITTI drift, path lengths of gt vs est, and the
    estimate's scale error whatever the alignment (scale_summary).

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
        **scale_summary(gt_m, est_m),
    }
    return Evaluation(gt_m, aligned, result, summary)


def scale_summary(gt: Trajectory, est: Trajectory, step_m: float = LENGTH_STEP_M) -> dict:
    """How much too short or too long the estimate is, two ways, on matched poses.

    sim3_scale: the scale of the Sim(3) alignment (Umeyama with scale) of the estimate onto the
    ground truth; above 1 means the estimate is too small. sim3_ate_rmse_m: the ATE RMSE left
    after that alignment. length_error_m_per_100m: the estimate's path length minus the ground
    truth's per 100 m of ground-truth path; negative means the estimate is short. Both lengths
    run through the same matched poses, one per step_m of ground-truth path: through every pose
    at 10 Hz, centimetres of jitter in either trajectory would add more length than a 0.3 %
    scale error takes away. None when the ground truth does not move; the Sim(3) values are
    None when the estimate does not.
    """
    try:
        S = umeyama(est.positions_m, gt.positions_m, with_scale=True)
        sim3_errors = np.linalg.norm(S.apply(est.positions_m) - gt.positions_m, axis=1)
        scale, sim3_rmse = S.scale, error_stats(sim3_errors)["rmse"]
    except InputError:  # only reachable with align "none": the others need the same fit
        scale, sim3_rmse = None, None
    index = length_sample_index(gt.positions_m, step_m)
    length_est = path_length_m(est.positions_m[index])
    length_gt = path_length_m(gt.positions_m[index])
    length_error = 100.0 * (length_est - length_gt) / length_gt if length_gt > 1e-9 else None
    return {
        "sim3_scale": scale,
        "sim3_ate_rmse_m": sim3_rmse,
        "length_error_m_per_100m": length_error,
        "length_step_m": step_m,
        "length_est_m": length_est,
        "length_gt_m": length_gt,
    }


def length_sample_index(positions_m: np.ndarray, step_m: float) -> np.ndarray:
    """Indices of the first pose and of each pose where the path since the previous one first
    reaches step_m (the RPE segment rule), and of the last pose."""
    pairs = segment_pairs(positions_m, step_m)
    index = np.concatenate([[0], pairs[:, 1], [len(positions_m) - 1]])
    return np.unique(index)


def _delta_key(delta_m: float) -> str:
    return f"{delta_m:g}m"
