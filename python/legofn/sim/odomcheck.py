"""How hard is a simulated sequence for LiDAR odometry? Runs KISS-ICP (optional dependency,
`pip install kiss-icp`) on it and reports drift against the exact ground truth.

    python -m legofn.sim.odomcheck demo [scene1 ...]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from legofn.errors import InputError
from legofn.sim.scene import GROUND
from legofn.sim.simulator import Sequence, simulate


def umeyama_rmse(est: np.ndarray, gt: np.ndarray) -> float:
    """RMSE of positions after the best rigid alignment (rotation + translation)."""
    me, mg = est.mean(0), gt.mean(0)
    u, _, vt = np.linalg.svd((gt - mg).T @ (est - me))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    r = u @ d @ vt
    aligned = (est - me) @ r.T + mg
    return float(np.sqrt(np.mean(np.sum((aligned - gt) ** 2, 1))))


def relative_drift(est: np.ndarray, gt: np.ndarray, segment_m: float = 10.0) -> float:
    """Mean translation error over segments of segment_m of ground-truth travel, as a fraction
    of the segment length (KITTI-style, translation part only, poses (M, 4, 4))."""
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1))])
    errs = []
    for i in range(0, len(gt), 5):
        j = int(np.searchsorted(s, s[i] + segment_m))
        if j >= len(gt):
            break
        d_gt = np.linalg.inv(gt[i]) @ gt[j]
        d_est = np.linalg.inv(est[i]) @ est[j]
        errs.append(np.linalg.norm((np.linalg.inv(d_gt) @ d_est)[:3, 3]) / segment_m)
    return float(np.mean(errs)) if errs else float("nan")


def run_kiss_icp(
    seq: Sequence, voxel_size_m: float = 0.5, progress: bool = False, drop_ground: bool = False
) -> dict[str, float]:
    """KISS-ICP on the sequence; drop_ground feeds it the non-ground points only (by label)."""
    try:
        from kiss_icp.config import load_config
        from kiss_icp.kiss_icp import KissICP
    except ImportError:
        raise InputError(None, "kiss-icp is not installed (pip install kiss-icp)") from None
    cfg = load_config(None)
    cfg.data.max_range = 100.0
    cfg.data.min_range = 0.5
    cfg.data.deskew = True
    cfg.mapping.voxel_size = voxel_size_m
    cfg.registration.max_num_threads = 1  # comparable timings on a shared machine
    odom = KissICP(cfg)
    period = seq.meta["scan_period_s"]
    est = []
    start = time.perf_counter()
    for k, (scan, pt, lab) in enumerate(zip(seq.scans, seq.point_times, seq.labels, strict=True)):
        keep = lab != GROUND if drop_ground else slice(None)
        xyz, t = scan[keep, :3].astype(np.float64), (pt[keep] / period).astype(np.float64)
        odom.register_frame(xyz, t)
        est.append(odom.last_pose.copy())
        if progress and k % 100 == 0:
            print(f"  scan {k}/{len(seq.scans)}", file=sys.stderr, flush=True)
    est = np.array(est)
    # KISS-ICP de-skews to the middle of each sweep: compare with the true mid-sweep poses.
    gt = seq.pose_at(seq.times + 0.5 * period)
    gt = np.linalg.inv(gt[0]) @ gt
    return {
        "scans": len(est),
        "path_m": seq.meta["path_length_m"],
        "ate_rmse_m": umeyama_rmse(est[:, :3, 3], gt[:, :3, 3]),
        "end_error_m": float(np.linalg.norm(est[-1, :3, 3] - gt[-1, :3, 3])),
        "drift_10m_pct": 100 * relative_drift(est, gt),
        "kiss_s_per_scan": (time.perf_counter() - start) / len(est),
    }


def main(argv: list[str]) -> int:
    """Arguments: SCENARIO[:default|off][:noground], e.g. demo demo:off demo:default:noground."""
    for arg in argv or ["demo", "demo:off"]:
        name, *opts = arg.split(":")
        mode = next((o for o in opts if o in ("default", "off")), "default")
        t = time.process_time()
        seq = simulate(name, seed=0, realism=mode)
        sim_s = time.process_time() - t
        r = run_kiss_icp(seq, progress=True, drop_ground="noground" in opts)
        print(arg, f"sim {sim_s:.1f} s CPU", {k: round(v, 3) for k, v in r.items()}, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
