"""Map sharpness without ground truth: how well each scan, placed by its estimated pose, lies on
the surfaces of the map.

For every (sub-sampled) point of a scan moved into the world by its pose, a plane is fitted (PCA)
to its k nearest map points and the point's distance to that plane is taken. A blurred map (poses
off by a few cm or a fraction of a degree) doubles surfaces, so the distances grow; a sharp one
leaves them at the sensor noise plus the map's own sampling. Points without k map neighbours
within max_radius_m (seen by no keyframe) are left out. The measure is relative: compare it
with the same scans under perturbed or other poses (see tests/acceptance/test_map_sharpness.py).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from legofn.errors import InputError


@dataclass(frozen=True)
class Sharpness:
    median_m: float  # median point-to-plane distance
    rms_m: float  # RMS of the distances, each capped at max_radius_m
    inlier_share: float  # share of the points within inlier_m of their plane
    points: int  # points that had a map neighbourhood


def plane_distances(
    points_world: np.ndarray, tree: cKDTree, k: int = 8, max_radius_m: float = 1.0
) -> np.ndarray:
    """Distance of each point to the PCA plane of its k nearest map points; NaN where the k-th
    neighbour is farther than max_radius_m."""
    if len(points_world) == 0:
        return np.empty(0)
    dist, idx = tree.query(points_world, k=k, distance_upper_bound=max_radius_m)
    ok = np.isfinite(dist[:, -1])
    out = np.full(len(points_world), np.nan)
    if not ok.any():
        return out
    nbrs = tree.data[idx[ok]]  # (m, k, 3)
    mean = nbrs.mean(axis=1)
    centred = nbrs - mean[:, None]
    cov = np.einsum("mki,mkj->mij", centred, centred)
    normal = np.linalg.eigh(cov)[1][:, :, 0]  # smallest eigenvalue's vector
    out[ok] = np.abs(np.einsum("mi,mi->m", points_world[ok] - mean, normal))
    return out


def map_sharpness(
    scans: Iterable[np.ndarray],
    poses: Sequence[np.ndarray] | np.ndarray,
    map_points: np.ndarray,
    *,
    k: int = 8,
    max_radius_m: float = 1.0,
    inlier_m: float = 0.05,
    max_points_per_scan: int = 4000,
) -> Sharpness:
    """Sharpness of scans[i] (N_i x 3+, LiDAR frame) placed by poses[i] (4x4 T_world_lidar)
    against map_points (M x 3, world). Each scan is thinned to every n-th point so that at most
    max_points_per_scan are used (deterministic)."""
    map_points = np.asarray(map_points, dtype=np.float64)
    if map_points.ndim != 2 or map_points.shape[1] != 3 or len(map_points) < k:
        raise InputError(None, f"map must be an (M, 3) array of at least {k} points")
    tree = cKDTree(map_points)
    distances = []
    scans = list(scans)
    if len(scans) != len(poses):
        raise InputError(None, f"{len(scans)} scans for {len(poses)} poses")
    for scan, T in zip(scans, poses, strict=True):
        pts = np.asarray(scan, dtype=np.float64)[:, :3]
        pts = pts[np.isfinite(pts).all(axis=1)]
        step = max(1, -(-len(pts) // max_points_per_scan))
        pts = pts[::step]
        T = np.asarray(T, dtype=np.float64)
        distances.append(plane_distances(pts @ T[:3, :3].T + T[:3, 3], tree, k, max_radius_m))
    d = np.concatenate(distances) if distances else np.empty(0)
    d = d[np.isfinite(d)]
    if len(d) == 0:
        raise InputError(None, "no scan point has a map neighbourhood: poses and map disagree")
    return Sharpness(
        median_m=float(np.median(d)),
        rms_m=float(np.sqrt(np.mean(np.minimum(d, max_radius_m) ** 2))),
        inlier_share=float(np.mean(d <= inlier_m)),
        points=int(len(d)),
    )
