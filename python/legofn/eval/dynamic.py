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


def _scan_with_labels(scans, labels_per_scan, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Scan i's (N, 3) input points and its N labels, or an InputError saying what is missing."""
    try:
        cloud = np.asarray(scans[i], dtype=np.float64)[:, :3]
        labels = np.asarray(labels_per_scan[i]).reshape(-1)
    except (IndexError, KeyError):
        raise InputError(None, f"keyframe scan {i} has no points or labels") from None
    if len(labels) != len(cloud):
        raise InputError(None, f"scan {i}: {len(labels)} labels for {len(cloud)} points")
    return cloud, labels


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
        cloud, labels = _scan_with_labels(scans, labels_per_scan, i)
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


BOX_MARGIN_M = 0.2  # around each moving box: de-skew and pose errors
GROUND_CLEARANCE_M = 0.3  # map points this close to a box's bottom are ground, not the object


def ghost_points(points: np.ndarray, boxes_per_scan, scans) -> int:
    """Map points (world = first scan frame) inside a moving object's box at one of the given
    scans, the box grown by BOX_MARGIN_M and its lowest GROUND_CLEARANCE_M left out (ground):
    the trails the movers left in the map. boxes_per_scan: the simulator's boxes.json "scans"."""
    return int(ghost_mask(points, boxes_per_scan, scans).sum())


def ghost_mask(points: np.ndarray, boxes_per_scan, scans) -> np.ndarray:
    """Which of the points ghost_points counts (a bool per point), for drawing them."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    inside = np.zeros(len(points), dtype=bool)
    for i in scans:
        if i >= len(boxes_per_scan):
            continue
        for b in boxes_per_scan[i]:
            T = np.asarray(b["T_ref_box"])
            q = (points - T[:3, 3]) @ T[:3, :3]
            half = 0.5 * np.asarray(b["size"])
            inside |= np.all(np.abs(q) <= half + BOX_MARGIN_M, axis=1) & (
                q[:, 2] > -half[2] + GROUND_CLEARANCE_M
            )
    return inside


def labelled_cloud(trajectory, labels_per_scan, scans, scan_indices):
    """The input points of the given scans in the world frame (their estimated poses), with
    their labels: the ground truth a cleaned map is scored against."""
    pts, labs = [], []
    for i in scan_indices:
        cloud, labels = _scan_with_labels(scans, labels_per_scan, i)
        T = np.asarray(trajectory[i])
        pts.append(cloud @ T[:3, :3].T + T[:3, 3])
        labs.append(labels)
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(pts), np.concatenate(labs)


def _voxel_keys(points: np.ndarray, voxel_m: float) -> np.ndarray:
    k = np.floor(points / voxel_m).astype(np.int64) + (1 << 20)
    return (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]


def removed_on_grid(kept: np.ndarray, removed: np.ndarray, voxel_m: float) -> np.ndarray:
    """One removed point per voxel of voxel_m, none in a voxel a kept point lies in: removed
    points counted like the points of a map downsampled on that grid."""
    removed = np.asarray(removed, dtype=np.float64).reshape(-1, 3)
    if len(removed) == 0:
        return removed
    keys = _voxel_keys(removed, voxel_m)
    _, first = np.unique(keys, return_index=True)
    kept = np.asarray(kept, dtype=np.float64).reshape(-1, 3)
    first = first[~np.isin(keys[first], _voxel_keys(kept, voxel_m))]
    return removed[np.sort(first)]


def on_grid(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """The first point of every voxel of voxel_m."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    _, first = np.unique(_voxel_keys(points, voxel_m), return_index=True)
    return points[np.sort(first)]


def static_dynamic_accuracy(
    cloud: np.ndarray,
    labels: np.ndarray,
    kept: np.ndarray,
    removed: np.ndarray,
    radius_m: float = 0.3,
    dynamic_label: int = DYNAMIC_LABEL,
) -> dict:
    """SA and DA as the KTH dynamic-map benchmark defines them, per point.

    kept: the points a method kept, removed: those it took out (world frame); each takes the
    label of the nearest labelled input point (cloud, labels) within radius_m (farther points
    are not scored). SA = static points kept / static points; DA = dynamic points removed /
    dynamic points (NaN when there are none).
    """
    from scipy.spatial import cKDTree

    cloud = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
    labels = np.asarray(labels).reshape(-1)
    tree = cKDTree(cloud) if len(cloud) else None

    def dynamic_flags(points):
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if tree is None or len(points) == 0:
            return np.zeros(0, dtype=bool)
        d, nn = tree.query(points, distance_upper_bound=radius_m)
        ok = np.isfinite(d)
        return labels[nn[ok]] == dynamic_label

    kept_dyn, removed_dyn = dynamic_flags(kept), dynamic_flags(removed)
    n_static = int((~kept_dyn).sum() + (~removed_dyn).sum())
    n_dynamic = int(kept_dyn.sum() + removed_dyn.sum())
    return {
        "SA": float((~kept_dyn).sum() / n_static) if n_static else float("nan"),
        "DA": float(removed_dyn.sum() / n_dynamic) if n_dynamic else float("nan"),
        "static_points_scored": n_static,
        "dynamic_points_scored": n_dynamic,
    }


def map_scores(
    pipeline,
    labels_per_scan,
    scans,
    boxes_per_scan=None,
    radius_m: float = 0.3,
) -> dict:
    """SA / DA of a finished run's map, per map point (static_dynamic_accuracy): kept = the
    points of pipeline.map(), removed = every point dynamic-object removal took out (online and
    final pass) at the estimated poses, on the map's voxel grid (map_voxel_m) and without the
    voxels the map still holds, so both count points of one grid; labels from the keyframe
    scans. With the simulator's boxes, also the ghost points left in the map (ghost_points)."""
    traj = pipeline.trajectory()
    kf = pipeline.keyframe_scans()
    cloud, labels = labelled_cloud(traj, labels_per_scan, scans, kf)
    kept = pipeline.map()
    removed = [
        pts @ np.asarray(traj[i])[:3, :3].T + np.asarray(traj[i])[:3, 3]
        for i, pts in pipeline.removed_dynamic_points()
        if len(pts)
    ]
    removed = np.concatenate(removed) if removed else np.zeros((0, 3))
    voxel_m = float(pipeline.resolved_config().get("map_voxel_m", 0.2)) or 0.2
    removed = removed_on_grid(kept, removed, voxel_m)
    out = static_dynamic_accuracy(cloud, labels, kept, removed, radius_m)
    out["map_points"] = len(kept)
    if boxes_per_scan is not None:
        out["ghost_points"] = ghost_points(kept, boxes_per_scan, kf)
    return out
