"""Dynamic-object removal scored against per-point ground-truth labels."""

from __future__ import annotations

import numpy as np

from legofn.errors import InputError

DYNAMIC_LABEL = 4  # the simulator's label for moving objects (legofn.sim)


def _nearest_index(points: np.ndarray, cloud: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Index of the nearest cloud point for each point (brute force, chunked)."""
    out = np.empty(len(points), dtype=np.int64)
    sq = (cloud**2).sum(1)
    for s in range(0, len(points), chunk):
        p = points[s : s + chunk]
        d = sq[None, :] - 2.0 * p @ cloud.T
        out[s : s + chunk] = np.argmin(d, axis=1)
    return out


def dynamic_removal_scores(
    pipeline,
    labels_per_scan,
    scans,
    dynamic_label: int = DYNAMIC_LABEL,
    match_radius_m: float = 0.3,
) -> dict:
    """Scores dynamic-object removal against per-point ground-truth labels.

    labels_per_scan[i] and scans[i] (lists, or dicts keyed by scan index) hold the labels and
    the (N, 3+) input points of scan i; only keyframe scans (pipeline.keyframe_scans()) are
    read, so a caller can keep just those. Each removed point takes the label of the nearest
    input point of its scan (the removed points are de-skewed, the input is not: match_radius_m
    bounds the difference). Over the keyframe scans (the only ones filtered), an input point
    counts as removed when a removed point took its label. precision = removed points labelled
    dynamic / removed points; recall = removed dynamic input points / dynamic input points;
    static_removed_share = removed static input points / static input points. NaN when a
    denominator is 0.
    """
    removed = dict(pipeline.removed_dynamic_points())
    n_removed = n_removed_dynamic = 0
    hit_dynamic = hit_static = total_dynamic = total_static = 0
    for i in pipeline.keyframe_scans():
        try:
            cloud = np.asarray(scans[i], dtype=np.float64)[:, :3]
            labels = np.asarray(labels_per_scan[i]).reshape(-1)
        except (IndexError, KeyError):
            raise InputError(None, f"keyframe scan {i} has no points or labels") from None
        if len(labels) != len(cloud):
            raise InputError(None, f"scan {i}: {len(labels)} labels for {len(cloud)} points")
        is_dynamic = labels == dynamic_label
        total_dynamic += int(is_dynamic.sum())
        total_static += int((~is_dynamic).sum())
        pts = removed.get(i)
        if pts is None or len(pts) == 0:
            continue
        nn = _nearest_index(pts, cloud)
        near = np.linalg.norm(cloud[nn] - pts, axis=1) <= match_radius_m
        n_removed += len(pts)
        n_removed_dynamic += int((near & is_dynamic[nn]).sum())
        taken = np.unique(nn[near])
        hit_dynamic += int(is_dynamic[taken].sum())
        hit_static += int((~is_dynamic[taken]).sum())

    def ratio(a: int, b: int) -> float:
        return a / b if b else float("nan")

    return {
        "precision": ratio(n_removed_dynamic, n_removed),
        "recall": ratio(hit_dynamic, total_dynamic),
        "static_removed_share": ratio(hit_static, total_static),
        "removed_points": n_removed,
        "dynamic_points": total_dynamic,
    }
