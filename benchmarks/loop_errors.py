"""Loop constraints against ground truth: how accurate, how many and how strongly weighted.

For every accepted loop of one or more run folders (`legofn run ... --out RUN`), from loops.csv
and loops_poses.csv:

- reg: the registered T_match_query against the ground truth's relative pose (translation error
  in m, rotation error in rad): the constraint's own accuracy;
- opt: the same relative pose in the run's optimised trajectory (poses_kitti.txt) against the
  ground truth's: what the pose graph made of it (the benchmark's false-loop check);
- pull: the optimised relative pose against the registered one: how far the graph left the
  constraint unenforced (robust loss, weak weighting, conflicting loops);
- sigma: the loop factor's translation and rotation standard deviations (from its information).

    .venv/bin/python benchmarks/loop_errors.py --gt DATA/poses.txt RUN_icp RUN_fn
    .venv/bin/python benchmarks/loop_errors.py --gt DATA/poses.txt RUN_fn --all   # every loop
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np


def kitti_poses(path: Path) -> np.ndarray:
    rows = np.loadtxt(path).reshape(-1, 3, 4)
    out = np.tile(np.eye(4), (len(rows), 1, 1))
    out[:, :3, :] = rows
    return out


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(translation m, rotation rad) of T_a^-1 T_b."""
    E = np.linalg.inv(T_a) @ T_b
    angle = float(np.arccos(np.clip((np.trace(E[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)))
    return float(np.linalg.norm(E[:3, 3])), angle


def read_loops(run: Path) -> list[dict]:
    """loops.csv joined row by row with loops_poses.csv (written in the same order)."""
    with (run / "loops.csv").open() as f:
        loops = list(csv.DictReader(f))
    poses_path = run / "loops_poses.csv"
    if not poses_path.exists():
        raise SystemExit(f"error: {poses_path} missing (run made before loops_poses.csv existed)")
    with poses_path.open() as f:
        poses = list(csv.DictReader(f))
    if len(poses) != len(loops):
        raise SystemExit(f"error: {run}: loops.csv and loops_poses.csv differ in length")
    out = []
    for row, p in zip(loops, poses, strict=True):
        if (row["query"], row["match"]) != (p["query"], p["match"]):
            raise SystemExit(f"error: {run}: loops.csv and loops_poses.csv rows disagree")
        T = np.eye(4)
        T[:3, :4] = np.array([float(p[f"T{r}{c}"]) for r in range(3) for c in range(4)]).reshape(
            3, 4
        )
        sig = [float(p[f"sigma_{a}"]) for a in ("rx", "ry", "rz", "tx", "ty", "tz")]
        out.append({**row, "T": T, "sigma_rot": max(sig[:3]), "sigma_trans": max(sig[3:])})
    return out


def loop_errors(run: Path, gt: np.ndarray, every: bool = False) -> list[dict]:
    est_path = run / "poses_kitti.txt"
    est = kitti_poses(est_path) if est_path.exists() else None
    rows = []
    for e in read_loops(run):
        if not every and e["accepted"] != "1":
            continue
        q, m = int(e["query"]), int(e["match"])
        if max(q, m) >= len(gt):
            raise SystemExit(f"error: {run}: scan {max(q, m)} beyond the ground truth")
        rel_gt = np.linalg.inv(gt[m]) @ gt[q]
        r = {"query": q, "match": m, "accepted": e["accepted"] == "1", "reason": e["reason"]}
        r["gap_m"] = float(np.linalg.norm(rel_gt[:3, 3]))
        r["fitness"] = float(e["fitness"])
        r["reg_m"], r["reg_rad"] = pose_error(rel_gt, e["T"])
        r["sigma_m"], r["sigma_rad"] = e["sigma_trans"], e["sigma_rot"]
        if est is not None and max(q, m) < len(est):
            rel_est = np.linalg.inv(est[m]) @ est[q]
            r["opt_m"], r["opt_rad"] = pose_error(rel_gt, rel_est)
            r["pull_m"], r["pull_rad"] = pose_error(e["T"], rel_est)
        rows.append(r)
    return rows


def report(name: str, rows: list[dict]) -> str:
    head = (
        f"{name}: {sum(r['accepted'] for r in rows)} accepted of {len(rows)} listed\n"
        "  query match  gap_m  fitness | reg_m  reg_rad | opt_m  opt_rad | pull_m | "
        "sigma_m sigma_rad | reason"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"  {r['query']:5d} {r['match']:5d} {r['gap_m']:6.2f} {r['fitness']:8.4f} | "
            f"{r['reg_m']:5.3f} {r['reg_rad']:7.4f} | {r.get('opt_m', np.nan):5.3f} "
            f"{r.get('opt_rad', np.nan):7.4f} | {r.get('pull_m', np.nan):6.3f} | "
            f"{r['sigma_m']:7.4f} {r['sigma_rad']:9.5f} | {r['reason'][:60]}"
        )
    acc = [r for r in rows if r["accepted"]]
    if acc:
        reg = np.array([r["reg_m"] for r in acc])
        rad = np.array([r["reg_rad"] for r in acc])
        lines.append(
            f"  accepted: reg error median {np.median(reg):.3f} m (max {reg.max():.3f}), "
            f"{np.median(rad):.4f} rad (max {rad.max():.4f}); "
            f"opt error median {np.nanmedian([r.get('opt_m', np.nan) for r in acc]):.3f} m"
        )
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run folders")
    p.add_argument("--gt", type=Path, required=True, help="ground truth poses.txt (KITTI)")
    p.add_argument("--all", action="store_true", help="every candidate, not only accepted")
    args = p.parse_args()
    gt = kitti_poses(args.gt)
    for run in args.runs:
        print(report(str(run), loop_errors(run, gt, args.all)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
