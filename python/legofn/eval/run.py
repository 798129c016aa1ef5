"""Evaluation of a `legofn run` output folder against a ground-truth file."""

from __future__ import annotations

from pathlib import Path

from legofn.errors import InputError
from legofn.eval.associate import DEFAULT_MAX_DIFF_S
from legofn.eval.evaluate import Evaluation, evaluate
from legofn.eval.files import load_trajectory
from legofn.trajectory import Trajectory


def load_run_estimate(run_dir: str | Path, stamped: bool) -> Trajectory:
    """The run's trajectory: poses_tum.txt when matching by stamp, else poses_kitti.txt."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(run_dir, "not a run folder")
    names = ["poses_tum.txt", "poses_kitti.txt"] if stamped else ["poses_kitti.txt"]
    for name in names:
        if (run_dir / name).is_file():
            return load_trajectory(run_dir / name, "tum" if name.endswith("tum.txt") else "kitti")
    raise InputError(run_dir, f"run folder has no {' or '.join(names)}")


def evaluate_run_full(
    run_dir: str | Path,
    gt_path: str | Path,
    align: str = "se3",
    max_diff_s: float = DEFAULT_MAX_DIFF_S,
) -> Evaluation:
    """Evaluation of a run folder, with the per-pose arrays the report plots."""
    gt = load_trajectory(gt_path)
    est = load_run_estimate(run_dir, stamped=gt.stamps_s is not None)
    # The run's poses are the LiDAR's; ground truth may be another body (KITTI: camera).
    return evaluate(gt, est, align, max_diff_s, body_frames=True)


def evaluate_run(run_dir: str | Path, gt_path: str | Path, align: str = "se3") -> dict:
    """JSON-ready evaluation of a run folder: the full summary of evaluate() (ate, rpe, drift,
    align, scale, poses_matched, path lengths, body_rotation_deg) plus gt_path, with the ATE
    statistics also at the top level (rmse, mean, median, std as eq. 11, min, max, n) so that
    both result["ate"]["rmse"] and result["rmse"] work."""
    s = evaluate_run_full(run_dir, gt_path, align).summary
    return {**s["ate"], **s, "gt_path": str(gt_path)}
