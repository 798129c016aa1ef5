"""Dynamic-object removal benchmark: LeGO-LOAM-FN's removal against DUFOMap on labelled
simulated orchards (walking pickers, a vehicle), the KTH dynamic-map benchmark's scores.

For each sequence (scenario, seed, first --frames scans) LeGO-LOAM-FN runs twice in this
process, with dynamic-object removal (online per keyframe and the final pass) and without it.
DUFOMap (PyPI `dufomap`, its Python bindings) is fed the same keyframe scans (the raw points
in each scan's LiDAR frame) and the same poses (the keyframes' final estimates of the run with
removal), all integrated first, then each scan segmented: its own example's recipe (run every
scan with a 4x4 T_world_lidar and cloud_transform=True, oncePropagateCluster, segment).
benchmarks/dufomap_check.py checks that convention on synthetic scans (the same labels as world
points with the sensor's position; a person walking towards the sensor removed) and why DUFOMap
finds almost nothing here: a mover on a track parallel to the path is crossed by each of the 16
beams at one height, and d_p >= 1 inflates the unknown space between the beam lines over the
free voxels there (with every scan and true poses instead of the keyframes: DA 0.1 % at 0.1 m,
3.0 % at 0.2 m on demo seed 0). Scores:

- SA (static points kept / static points) and DA (dynamic points removed / dynamic points),
  per point (legofn.eval.dynamic.static_dynamic_accuracy; simulator label 4 = dynamic): for
  LeGO-LOAM-FN per point of its map (the map's voxels kept, and every removed point on the
  same voxel grid), for DUFOMap the same on that grid and, in brackets, per point of its input
  scans (the KTH benchmark's own way);
- ghost points: map points inside the boxes the movers swept during the keyframe scans
  (legofn.eval.dynamic.ghost_points), in brackets without removal; DUFOMap's map is its kept
  points on the same voxel grid as LeGO-LOAM-FN's map (map_voxel_m), its input on that grid
  (whole scans, not a map of features and clusters) the one without removal;
- the removal's time per keyframe: LeGO-LOAM-FN's online removal (dynamic_ms, in the run's
  thread) plus the beside-thread free-space tracing (free_space_ms), and its final pass over
  the keyframes; DUFOMap's integration and segmentation over the keyframes.

    .venv/bin/python benchmarks/dynamic_removal.py --scenarios demo --seeds 0,1,2 --frames 200
    .venv/bin/python benchmarks/dynamic_removal.py --markdown table.md --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from legofn.eval.dynamic import (
    ghost_points,
    labelled_cloud,
    map_scores,
    on_grid,
    removed_on_grid,
    static_dynamic_accuracy,
)
from legofn.pipeline import Pipeline
from legofn.sim import simulate


def run_legofn(seq, removal: bool):
    p = Pipeline(
        {"loop": {"method": "none"}, "dynamic_removal": {"enabled": removal}}, sensor="rs16"
    )
    online_ms = 0.0
    for i, scan in enumerate(seq.scans):
        p.process(scan[:, :3], seq.times[i], time=seq.point_times[i])
        t = p.last_frame()["times_ms"]
        online_ms += t.get("dynamic", 0.0) + t.get("free_space", 0.0)
    t0 = time.perf_counter()
    p.finish()
    final_s = time.perf_counter() - t0
    scores = map_scores(p, seq.labels, seq.scans, seq.boxes)
    n_kf = max(len(p.keyframe_scans()), 1)
    scores["ms_per_keyframe_online"] = online_ms / n_kf
    scores["ms_per_keyframe_final"] = 1000.0 * final_s / n_kf
    return p, scores


def run_dufomap(seq, pipeline, voxel_m: float, resolution_m: float, d_p: int, args):
    from dufomap import dufomap

    traj = pipeline.trajectory()
    kf = pipeline.keyframe_scans()
    d = dufomap(resolution_m, args.dufomap_d_s, d_p, num_threads=0)
    t0 = time.perf_counter()
    for i in kf:
        d.run(np.asarray(seq.scans[i])[:, :3], np.asarray(traj[i]), cloud_transform=True)
    d.oncePropagateCluster(if_propagate=True, if_cluster=False)
    kept, removed = [], []
    for i in kf:
        pts = np.asarray(seq.scans[i], dtype=np.float64)[:, :3]
        dyn = d.segment(pts, np.asarray(traj[i]), cloud_transform=True).astype(bool)
        T = np.asarray(traj[i])
        world = pts @ T[:3, :3].T + T[:3, 3]
        kept.append(world[~dyn])
        removed.append(world[dyn])
    elapsed = time.perf_counter() - t0
    kept, removed = np.concatenate(kept), np.concatenate(removed)
    cloud, labels = labelled_cloud(traj, seq.labels, seq.scans, kf)
    # Per input point (the KTH benchmark's own way) and, like LeGO-LOAM-FN's, per point of a
    # map on the map's voxel grid.
    scores = static_dynamic_accuracy(cloud, labels, kept, removed, radius_m=1e-6)
    kept_map = on_grid(kept, voxel_m)
    grid = static_dynamic_accuracy(
        cloud, labels, kept_map, removed_on_grid(kept_map, removed, voxel_m), radius_m=0.3
    )
    scores["SA_map"], scores["DA_map"] = grid["SA"], grid["DA"]
    scores["map_points"] = len(kept_map)
    scores["ghost_points"] = ghost_points(kept_map, seq.boxes, kf)
    # Its input (every point of the keyframe scans) on the same grid: the ghosts without removal.
    everything = on_grid(np.concatenate([kept, removed]), voxel_m)
    scores["ghost_points_input"] = ghost_points(everything, seq.boxes, kf)
    scores["ms_per_keyframe"] = 1000.0 * elapsed / max(len(kf), 1)
    return scores


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenarios", default="demo")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--no-dufomap", action="store_true")
    # DUFOMap's defaults for the KTH benchmark (its config): 0.1 m voxels, hits inflated 0.2 m,
    # unknown inflated by 1 voxel.
    # resolution (m) : d_p (voxels) pairs. Also 0.2 m (the voxel of LeGO-LOAM-FN's free space)
    # without the unknown inflation: a 16-beam scan leaves most voxels between beams unknown.
    ap.add_argument("--dufomap", default="0.1:1,0.2:1,0.2:0", help="resolution:d_p, ...")
    ap.add_argument("--dufomap-d-s", type=float, default=0.2)
    ap.add_argument("--json")
    ap.add_argument("--markdown")
    args = ap.parse_args(argv)
    rows = []
    for scenario in args.scenarios.split(","):
        for seed in [int(s) for s in args.seeds.split(",")]:
            seq = simulate(scenario=scenario, sensor="rs16", seed=seed, frames=args.frames)
            name = f"{scenario} seed {seed}, {len(seq.scans)} scans"
            p_on, on = run_legofn(seq, True)
            _, off = run_legofn(seq, False)
            row = {"sequence": name, "legofn": on, "no_removal": off}
            if not args.no_dufomap:
                voxel_m = float(p_on.resolved_config()["map_voxel_m"])
                for pair in args.dufomap.split(","):
                    res, d_p = float(pair.split(":")[0]), int(pair.split(":")[1])
                    row[f"dufomap {res:g} m, d_p {d_p}"] = run_dufomap(
                        seq, p_on, voxel_m, res, d_p, args
                    )
            rows.append(row)
            print(json.dumps(row), flush=True)
    lines = [
        "| sequence | method | SA % | DA % | ghost points (no removal) | ms / keyframe |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        on, off = r["legofn"], r["no_removal"]
        lines.append(
            f"| {r['sequence']} | LeGO-LOAM-FN | {100 * on['SA']:.2f} | {100 * on['DA']:.1f} | "
            f"{on['ghost_points']} ({off['ghost_points']}) | {on['ms_per_keyframe_online']:.1f}"
            f" + {on['ms_per_keyframe_final']:.1f} final |"
        )
        for key in [k for k in r if k.startswith("dufomap")]:
            d = r[key]
            lines.append(
                f"| | DUFOMap 1.1.1, {key[8:]} | "
                f"{100 * d['SA_map']:.2f} ({100 * d['SA']:.2f}) | "
                f"{100 * d['DA_map']:.1f} ({100 * d['DA']:.1f}) | "
                f"{d['ghost_points']} ({d['ghost_points_input']}) | {d['ms_per_keyframe']:.1f} |"
            )
    table = "\n".join(lines)
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table + "\n")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
