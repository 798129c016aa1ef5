"""Trajectory error metrics: ATE (paper eq. 10-11), RPE over path segments, KITTI drift.

Conventions follow evo so that numbers agree with it on the same files: RPE pairs are
consecutive pairs whose estimated path length first reaches delta, and the relative error of
pair (i, j) is (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) with Q the ground truth and P the estimate. The one
deliberate difference is STD: the paper's eq. 11 divides by d - 1 (sample deviation) where evo
divides by d; `std` here is the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legofn.errors import InputError
from legofn.eval.align import Similarity, umeyama
from legofn.geometry import invert_poses, rotation_angle_rad
from legofn.trajectory import Trajectory, cumulative_distance_m

ALIGNMENTS = ("se3", "sim3", "none")
KITTI_SEGMENTS_M = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)


def error_stats(errors: np.ndarray) -> dict[str, float]:
    """RMSE (eq. 10), mean, median, STD (eq. 11, divides by d - 1), min, max, SSE and count."""
    e = np.asarray(errors, dtype=float).reshape(-1)
    if len(e) == 0:
        raise ValueError("no errors to summarise")
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "mean": float(np.mean(e)),
        "median": float(np.median(e)),
        "std": float(np.std(e, ddof=1)) if len(e) > 1 else 0.0,
        "min": float(np.min(e)),
        "max": float(np.max(e)),
        "sse": float(np.sum(e**2)),
        "n": len(e),
    }


@dataclass(frozen=True)
class AteResult:
    errors_m: np.ndarray  # per matched pose, after alignment
    aligned: Trajectory  # the estimate moved onto the ground truth
    alignment: Similarity
    stats: dict[str, float]


def align_estimate(gt: Trajectory, est: Trajectory, align: str = "se3") -> Similarity:
    """The transform that moves est onto gt (positions matched index by index)."""
    if align not in ALIGNMENTS:
        raise InputError(None, f"unknown alignment '{align}' (use one of {', '.join(ALIGNMENTS)})")
    if align == "none":
        return Similarity.identity()
    return umeyama(est.positions_m, gt.positions_m, with_scale=align == "sim3")


def ate(gt: Trajectory, est: Trajectory, align: str = "se3") -> AteResult:
    """Absolute trajectory error of positions matched index by index."""
    _check_matched(gt, est)
    S = align_estimate(gt, est, align)
    aligned = est.transformed(S.R, S.t, S.scale)
    errors = np.linalg.norm(aligned.positions_m - gt.positions_m, axis=1)
    return AteResult(errors, aligned, S, error_stats(errors))


def segment_pairs(positions_m: np.ndarray, delta_m: float) -> np.ndarray:
    """Consecutive pose pairs (K, 2) spaced by delta_m of path along the given positions.

    The first pose starts the first segment; a pose ends a segment once the path since the
    previous end reaches delta_m (evo's consecutive-pairs rule; evo's 2018 releases dropped
    the segment that starts at the first pose).
    """
    if delta_m <= 0:
        raise InputError(None, f"segment length must be positive, got {delta_m}")
    steps = np.linalg.norm(np.diff(positions_m, axis=0), axis=1)
    ends = [0]
    travelled = 0.0
    for i, step in enumerate(steps, start=1):
        travelled += step
        if travelled >= delta_m:
            ends.append(i)
            travelled = 0.0
    ends = np.asarray(ends, dtype=int)
    return np.stack([ends[:-1], ends[1:]], axis=1) if len(ends) > 1 else np.zeros((0, 2), int)


def relative_errors(
    gt: Trajectory, est: Trajectory, pairs: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None]:
    """Translation (m) and rotation (rad) errors of the relative motion over each pair.

    With full poses: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j). With position-only ground truth the
    motion cannot be expressed in the body frame, so the error is the difference of the
    world-frame displacements (est must already be aligned) and there is no rotation error.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    if not (gt.has_orientation and est.has_orientation):
        d_gt = gt.positions_m[j] - gt.positions_m[i]
        d_est = est.positions_m[j] - est.positions_m[i]
        return np.linalg.norm(d_est - d_gt, axis=1), None
    Q, P = gt.matrices(), est.matrices()
    rel_q = invert_poses(Q[i]) @ Q[j]
    rel_p = invert_poses(P[i]) @ P[j]
    E = invert_poses(rel_q) @ rel_p
    return np.linalg.norm(E[:, :3, 3], axis=1), rotation_angle_rad(E[:, :3, :3])


def rpe_errors(
    gt: Trajectory, est: Trajectory, delta_m: float, pairs_from: str = "est"
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Pairs (K, 2), translation errors (m) and rotation errors (rad) over delta_m segments.

    Segments are cut along the estimate's path by default, as evo does, or along the ground
    truth's (pairs_from="gt").
    """
    _check_matched(gt, est)
    if pairs_from not in ("est", "gt"):
        raise ValueError(f"pairs_from must be 'est' or 'gt', got {pairs_from!r}")
    path = est if pairs_from == "est" else gt
    pairs = segment_pairs(path.positions_m, delta_m)
    if len(pairs) == 0:
        return pairs, np.zeros(0), None
    t_err, r_err = relative_errors(gt, est, pairs)
    return pairs, t_err, r_err


def rpe(gt: Trajectory, est: Trajectory, delta_m: float, pairs_from: str = "est") -> dict | None:
    """RPE statistics over delta_m segments: translation (m) and rotation (deg, None with
    position-only ground truth). None when the path is shorter than one segment."""
    pairs, t_err, r_err = rpe_errors(gt, est, delta_m, pairs_from)
    if len(pairs) == 0:
        return None
    return {
        "delta_m": delta_m,
        "pairs": len(pairs),
        "trans_m": error_stats(t_err),
        "rot_deg": None if r_err is None else error_stats(np.degrees(r_err)),
    }


def kitti_drift(
    gt: Trajectory,
    est: Trajectory,
    lengths_m: tuple[float, ...] = KITTI_SEGMENTS_M,
    step_frames: int = 10,
) -> dict | None:
    """KITTI odometry benchmark drift: translation error in % of segment length and rotation
    error in deg per 100 m, averaged over all segments of the given lengths that start every
    step_frames poses (the devkit's evaluate_odometry). None if no segment fits.
    """
    _check_matched(gt, est)
    dist = cumulative_distance_m(gt.positions_m)
    starts, ends, seg_len = [], [], []
    for first in range(0, len(gt), step_frames):
        for length in lengths_m:
            # first index whose path from `first` exceeds the segment length
            last = int(np.searchsorted(dist, dist[first] + length, side="right"))
            if last < len(gt):
                starts.append(first)
                ends.append(last)
                seg_len.append(length)
    if not starts:
        return None
    pairs = np.stack([starts, ends], axis=1)
    seg_len = np.asarray(seg_len)
    t_err, r_err = relative_errors(gt, est, pairs)
    return {
        "t_err_pct": float(np.mean(t_err / seg_len) * 100.0),
        "r_err_deg_per_100m": (
            None if r_err is None else float(np.degrees(np.mean(r_err / seg_len)) * 100.0)
        ),
        "segments": len(pairs),
        "lengths_m": sorted({float(x) for x in seg_len}),
    }


def body_rotation(gt: Trajectory, est: Trajectory) -> np.ndarray:
    """The constant rotation R_estbody_gtbody that best maps the estimate's body axes onto the
    ground truth's (chordal mean of R_est_i^T R_gt_i), for an estimate in another sensor frame
    (LiDAR vs KITTI's camera). Poses must be aligned already.
    """
    if not (gt.has_orientation and est.has_orientation):
        return np.eye(3)
    M = np.einsum("nji,njk->ik", est.rotations, gt.rotations)
    U, _, Vt = np.linalg.svd(M)
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ S @ Vt


def _check_matched(gt: Trajectory, est: Trajectory) -> None:
    if len(gt) != len(est):
        raise ValueError(f"trajectories are not matched: {len(gt)} vs {len(est)} poses")
