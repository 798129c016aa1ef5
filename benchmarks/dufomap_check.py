"""Is DUFOMap fed right? A synthetic check of the input convention benchmarks/dynamic_removal.py
uses (each scan's points in its LiDAR frame, its 4x4 T_world_lidar, cloud_transform=True).

A flat floor (sensor 1 m above it), a wall beside the path and a row of posts; the sensor drives
along x at 1.45 m/s (10 Hz, the path turned by 0.5 rad in the world, so a wrong rotation shows)
with 16 beams of +-15 deg like the rs16. Two movers, one per run:

- person: walks towards the sensor in a lane 3 m to the side, with a wall 20 m out behind it;
- vehicle: drives along a track 15 m to the side, parallel to the path (the orchard's vehicle
  beyond the last row).

Each run feeds DUFOMap three ways: the harness's (LiDAR frame + 4x4), the points moved to the
world first with only the sensor's position (cloud_transform=False; must give the same labels),
and the pose inverted (a wrong convention). SA / DA per input point, simulated labels.

The person must be removed (DUFOMap's recipe: 0.1 m, d_s 0.2, d_p 1). The vehicle is not, at
any of those settings: on a parallel track the sensor's distance to it stays put, so each beam
crosses the track at one height (2 deg apart: 0.52 m at 15 m) and the voxels between the beam
lines are never observed; DUFOMap's d_p = 1 inflates that unknown space over every free voxel
there. Without the inflation (d_p 0) it goes, and so do most static points.

    .venv/bin/pip install dufomap==1.1.1
    .venv/bin/python benchmarks/dufomap_check.py
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

FEEDS = ("lidar frame + 4x4", "world + position", "inverted pose (wrong)")


def _rays(beams: int = 16, columns: int = 1800) -> np.ndarray:
    el = np.deg2rad(np.linspace(-15.0, 15.0, beams))
    az = np.linspace(-np.pi, np.pi, columns, endpoint=False)
    e, a = np.meshgrid(el, az, indexing="ij")
    return np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], -1).reshape(-1, 3)


def _first_box_hit(origin: np.ndarray, dirs: np.ndarray, boxes) -> tuple[np.ndarray, np.ndarray]:
    """Range to the first of the axis-aligned boxes (lo, hi) along each ray, and which one."""
    best = np.full(len(dirs), np.inf)
    which = np.full(len(dirs), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        for k, (lo, hi) in enumerate(boxes):
            t1, t2 = (lo - origin) * inv, (hi - origin) * inv
            near = np.nanmax(np.minimum(t1, t2), axis=1)
            far = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (far >= near) & (near > 0.1) & (near < best)
            best[hit], which[hit] = near[hit], k
    return best, which


def scene(mover: str, scans: int = 150, yaw: float = 0.5):
    """Scans (LiDAR frame), poses (T_world_lidar) and per-point mover labels."""
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0, 0, 1]])
    static = [(np.array([-5.0, 6.0, 0.0]), np.array([40.0, 6.5, 3.0]))]
    static += [(np.array([-5.0, -20.5, 0.0]), np.array([40.0, -20.0, 3.0]))]
    static += [(np.array([x, 2.5, 0.0]), np.array([x + 0.3, 2.8, 2.0])) for x in range(0, 36, 6)]
    dirs = _rays()
    out_scans, out_poses, out_labels = [], [], []
    for k in range(scans):
        t = 0.1 * k
        position = np.array([1.45 * t, 0.0, 1.0])  # the path's frame: x along it
        if mover == "person":
            c = np.array([30.0 - 1.2 * t, -3.0, 0.0])
            box = (c - [0.25, 0.25, 0.0], c + [0.25, 0.25, 1.7])
        else:
            c = np.array([2.0 + 0.85 * t, -15.0, 0.0])
            box = (c - [1.9, 0.85, 0.0], c + [1.9, 0.85, 1.8])
        r_box, which = _first_box_hit(position, dirs, [*static, box])
        with np.errstate(divide="ignore"):
            r_floor = np.where(dirs[:, 2] < 0, -position[2] / dirs[:, 2], np.inf)
        r = np.minimum(r_box, r_floor)
        ok = r < 60.0
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, R @ position  # the LiDAR's axes are the path's
        out_scans.append((dirs[ok] * r[ok, None]).astype(np.float32))
        out_poses.append(T)
        out_labels.append((which[ok] == len(static)) & (r_box[ok] <= r_floor[ok]))
    return out_scans, out_poses, out_labels


def dufomap_labels(scans, poses, resolution_m: float, d_s: float, d_p: int, feed: str):
    """DUFOMap's dynamic flags per point of every scan: all scans integrated, then segmented."""
    from dufomap import dufomap

    def args(points, T):
        if feed == FEEDS[0]:
            return points, T, True
        if feed == FEEDS[1]:
            world = points @ T[:3, :3].T + T[:3, 3]
            return world, [*map(float, T[:3, 3]), 1.0, 0.0, 0.0, 0.0], False
        return points, np.linalg.inv(T), True

    d = dufomap(resolution_m, d_s, d_p, num_threads=0)
    for points, T in zip(scans, poses, strict=True):
        d.run(*args(points, T))
    d.oncePropagateCluster(if_propagate=True, if_cluster=False)
    return [d.segment(*args(p, T)).astype(bool) for p, T in zip(scans, poses, strict=True)]


def scores(labels, dynamic) -> tuple[float, float]:
    lab, dyn = np.concatenate(labels), np.concatenate(dynamic)
    return float(1.0 - (dyn & ~lab).sum() / (~lab).sum()), float((dyn & lab).sum() / lab.sum())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--settings", default="0.1:1,0.2:1,0.2:0", help="resolution:d_p, ...")
    ap.add_argument("--d-s", type=float, default=0.2)
    args = ap.parse_args(argv)
    print("| mover | feed | resolution, d_p | SA % | DA % |\n|---|---|---|---|---|")
    for mover in ("person", "vehicle"):
        scans, poses, labels = scene(mover)
        for feed in FEEDS:
            for pair in args.settings.split(","):
                res, d_p = float(pair.split(":")[0]), int(pair.split(":")[1])
                sa, da = scores(labels, dufomap_labels(scans, poses, res, args.d_s, d_p, feed))
                print(f"| {mover} | {feed} | {res:g} m, {d_p} | {100 * sa:.2f} | {100 * da:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
