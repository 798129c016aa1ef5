"""Matching two trajectories pose by pose: by timestamp (TUM, GNSS) or by index (KITTI)."""

from __future__ import annotations

import numpy as np

from legofn.errors import InputError
from legofn.trajectory import Trajectory

DEFAULT_MAX_DIFF_S = 0.01  # evo's default, TUM RGB-D's associate.py uses 0.02


def associate_stamps(
    stamps_a: np.ndarray, stamps_b: np.ndarray, max_diff_s: float = DEFAULT_MAX_DIFF_S
) -> tuple[np.ndarray, np.ndarray]:
    """Indices (ia, ib) of matched stamps: each stamp of the shorter list is matched to the
    nearest stamp of the longer one and kept when they differ by at most max_diff_s (evo's rule;
    ties go to the earlier stamp).
    """
    a = np.asarray(stamps_a, dtype=float)
    b = np.asarray(stamps_b, dtype=float)
    swap = len(b) < len(a)
    short, long_ = (b, a) if swap else (a, b)
    order = np.argsort(long_, kind="stable")
    sorted_long = long_[order]
    pos = np.searchsorted(sorted_long, short)
    left = np.clip(pos - 1, 0, len(sorted_long) - 1)
    right = np.clip(pos, 0, len(sorted_long) - 1)
    d_left = np.abs(sorted_long[left] - short)
    d_right = np.abs(sorted_long[right] - short)
    nearest = np.where(d_left <= d_right, left, right)
    diff = np.minimum(d_left, d_right)
    keep = diff <= max_diff_s
    i_short = np.flatnonzero(keep)
    i_long = order[nearest[keep]]
    return (i_long, i_short) if swap else (i_short, i_long)


def match_trajectories(
    gt: Trajectory, est: Trajectory, max_diff_s: float = DEFAULT_MAX_DIFF_S
) -> tuple[Trajectory, Trajectory]:
    """The matched sub-trajectories: by stamp when both have stamps, else by index."""
    if gt.stamps_s is not None and est.stamps_s is not None:
        ig, ie = associate_stamps(gt.stamps_s, est.stamps_s, max_diff_s)
        if len(ig) == 0:
            raise InputError(
                None,
                f"no timestamps of the estimate are within {max_diff_s} s of the ground truth "
                f"(ground truth {gt.stamps_s[0]:.3f}..{gt.stamps_s[-1]:.3f} s, estimate "
                f"{est.stamps_s[0]:.3f}..{est.stamps_s[-1]:.3f} s)",
            )
        return gt.subset(ig), est.subset(ie)
    if len(gt) != len(est):
        raise InputError(
            None,
            f"ground truth has {len(gt)} poses and the estimate {len(est)}; without timestamps "
            "on both, poses are matched by index and the counts must agree",
        )
    return gt, est
