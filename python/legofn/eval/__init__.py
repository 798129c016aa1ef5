"""Trajectory evaluation: alignment, ATE / RPE / KITTI drift, association, ground truth files.

Numbers agree with evo on the same inputs (tests/unit/test_eval_evo.py), except that STD follows the
paper's eq. 11 (divides by d - 1).
"""

from legofn.eval.align import Similarity, umeyama
from legofn.eval.associate import associate_stamps, match_trajectories
from legofn.eval.evaluate import RPE_DELTAS_M, Evaluation, evaluate
from legofn.eval.files import FORMATS, load_trajectory
from legofn.eval.gnss import geodetic_to_enu
from legofn.eval.metrics import (
    ALIGNMENTS,
    KITTI_SEGMENTS_M,
    AteResult,
    ate,
    body_rotation,
    error_stats,
    kitti_drift,
    rpe,
    rpe_errors,
    segment_pairs,
)
from legofn.eval.run import evaluate_run, evaluate_run_full, load_run_estimate
from legofn.trajectory import Trajectory, cumulative_distance_m, path_length_m

__all__ = [
    "ALIGNMENTS",
    "FORMATS",
    "KITTI_SEGMENTS_M",
    "RPE_DELTAS_M",
    "AteResult",
    "Evaluation",
    "Similarity",
    "Trajectory",
    "associate_stamps",
    "ate",
    "body_rotation",
    "cumulative_distance_m",
    "error_stats",
    "evaluate",
    "evaluate_run",
    "evaluate_run_full",
    "geodetic_to_enu",
    "load_run_estimate",
    "load_trajectory",
    "kitti_drift",
    "match_trajectories",
    "path_length_m",
    "rpe",
    "rpe_errors",
    "segment_pairs",
    "umeyama",
]
