"""Other LiDAR odometry/SLAM systems run on the same data, for `legofn compare`.

    python -m legofn.peers kiss-icp DATA --out DIR [--start N] [--max-frames N]

writes the files `legofn run` writes that a comparison needs (poses_kitti.txt, poses_tum.txt,
timing.csv, summary.json). Peers are optional (`pip install "lego-loam-fn[peers]"`); a missing
one is reported in one line, never with a traceback.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import resource
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from legofn.errors import InputError, LegofnError

INSTALL_HINT = 'pip install "lego-loam-fn[peers]"'


class PeerUnavailable(LegofnError):
    """The peer's package is not installed (or fails to import)."""


@dataclass
class PeerResult:
    poses: np.ndarray  # (N, 4, 4) T_lidar0_lidar, one per input scan
    stamps_s: np.ndarray  # (N,)
    scan_time_ms: np.ndarray  # (N,) time spent in the peer per scan
    extra: dict = field(default_factory=dict)  # e.g. loops_accepted


def _normalised_time(time_s: np.ndarray | None, n: int) -> np.ndarray:
    """Per-point time as the fraction of the sweep (what KISS-ICP's de-skewing expects)."""
    if time_s is None or len(time_s) != n:
        return np.zeros(0)
    t = np.asarray(time_s, dtype=np.float64)
    span = float(t.max() - t.min()) if n else 0.0
    return (t - t.min()) / span if span > 0 else np.zeros(0)


def _sweep_start_pose(
    T_world_end: np.ndarray, T_prev_curr: np.ndarray, deskewed: bool
) -> np.ndarray:
    """KISS-ICP (>= 1.0) de-skews every point to the time of the sweep's last point, so with
    per-point time its pose is the sensor's at the sweep end, one sweep after the pose that
    `legofn run` and ground truth give (the sweep start, Frame.timestamp). Its own constant-
    velocity model puts the sweep start one estimated motion back: T_end * T_prev_curr^-1.
    Without per-point time KISS-ICP does not de-skew and its pose is already the scan's."""
    return T_world_end.copy() if not deskewed else T_world_end @ np.linalg.inv(T_prev_curr)


def run_kiss_icp(frames: Iterable) -> PeerResult:
    from kiss_icp.config import load_config
    from kiss_icp.kiss_icp import KissICP

    config = load_config(None)  # the defaults, as KISS-ICP's docs advise for most data
    odometry = KissICP(config)
    poses, stamps, times = [], [], []
    for frame in frames:
        points = np.asarray(frame.points, dtype=np.float64)
        sweep_fraction = _normalised_time(frame.time, len(points))
        t0 = time.perf_counter()
        odometry.register_frame(points, sweep_fraction)
        times.append((time.perf_counter() - t0) * 1e3)
        deskewed = config.data.deskew and len(sweep_fraction) > 0
        poses.append(_sweep_start_pose(odometry.last_pose, odometry.last_delta, deskewed))
        stamps.append(frame.timestamp)
    return PeerResult(np.asarray(poses), np.asarray(stamps), np.asarray(times))


def run_kiss_slam(frames: Iterable) -> PeerResult:
    from kiss_slam.config import load_config
    from kiss_slam.slam import KissSLAM

    slam = KissSLAM(load_config(None))
    stamps, times = [], []
    for frame in frames:
        points = np.asarray(frame.points, dtype=np.float64)
        t0 = time.perf_counter()
        slam.process_scan(points, _normalised_time(frame.time, len(points)))
        times.append((time.perf_counter() - t0) * 1e3)
        stamps.append(frame.timestamp)
    # as kiss-slam's own pipeline ends: close the last local map, then optimise every pose
    t0 = time.perf_counter()
    slam.generate_new_node()
    slam.local_map_graph.erase_last_local_map()
    poses, _ = slam.fine_grained_optimization()
    if times:
        times[-1] += (time.perf_counter() - t0) * 1e3
    extra = {"loops_accepted": len(slam.get_closures())}
    return PeerResult(np.asarray(poses), np.asarray(stamps), np.asarray(times), extra)


# name -> (module that must import, runner)
PEERS: dict[str, tuple[str, Callable[[Iterable], PeerResult]]] = {
    "kiss-icp": ("kiss_icp", run_kiss_icp),
    "kiss-slam": ("kiss_slam", run_kiss_slam),
}


def missing_reason(name: str) -> str | None:
    """None when the peer can run, else a one-line reason why not."""
    if name not in PEERS:
        raise InputError(None, f"unknown peer '{name}' (known: {', '.join(PEERS)})")
    module = PEERS[name][0]
    if importlib.util.find_spec(module) is None:
        return f"{name} is not installed ({INSTALL_HINT})"
    try:
        importlib.import_module(module)
    except Exception as e:  # a broken install (e.g. a missing system library) is a skip too
        return f"{name} is installed but does not import: {str(e).splitlines()[0]}"
    return None


def run_peer_on_dataset(
    name: str, data: str, out: Path, start: int = 0, max_frames: int | None = None, **open_args
) -> dict:
    """Runs a peer over a recording and writes its run folder; returns its summary."""
    reason = missing_reason(name)
    if reason:
        raise PeerUnavailable(reason)
    from legofn.datasets import open_dataset
    from legofn.io import write_poses_kitti, write_poses_tum
    from legofn.trajectory import path_length_m

    dataset = open_dataset(data, **{k: v for k, v in open_args.items() if v is not None})
    stop = len(dataset) if max_frames is None else min(len(dataset), start + max_frames)
    usage0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    result = PEERS[name][1](dataset.frames(range(start, stop)))
    wall_s = time.perf_counter() - t0
    usage1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu_s = (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)

    out.mkdir(parents=True, exist_ok=True)
    write_poses_kitti(out / "poses_kitti.txt", result.poses)
    write_poses_tum(out / "poses_tum.txt", result.stamps_s, result.poses)
    with (out / "timing.csv").open("w") as f:
        f.write("scan,total_ms\n")
        f.writelines(f"{start + i},{t:.3f}\n" for i, t in enumerate(result.scan_time_ms))
    n = len(result.poses)
    summary = {
        "method": name,
        "frames": n,
        "wall_time_s": wall_s,
        "cpu_time_s": cpu_s,
        "cpu_percent": 100.0 * cpu_s / wall_s if wall_s > 0 else 0.0,
        "peak_rss_mb": usage1.ru_maxrss / 1024.0,
        "scans_per_s": n / wall_s if wall_s > 0 else 0.0,
        "path_length_m": path_length_m(result.poses[:, :3, 3]) if n else 0.0,
        "loops_tried": None,
        "loops_accepted": result.extra.get("loops_accepted"),
        "degenerate_scans": None,
        "heading_weak_scans": None,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m legofn.peers", description=__doc__.split("\n")[0])
    p.add_argument("name", help=f"peer: {', '.join(PEERS)}")
    p.add_argument("data", help="recording, as for `legofn run`")
    p.add_argument("--out", required=True, type=Path, help="run folder to write")
    p.add_argument("--start", type=int, default=0, help="first scan index")
    p.add_argument("--max-frames", type=int, help="process at most N scans")
    p.add_argument("--format", help="force a loader")
    p.add_argument("--topic", help="PointCloud2 topic in a bag")
    args = p.parse_args(argv)
    try:
        summary = run_peer_on_dataset(
            args.name, args.data, args.out, args.start, args.max_frames,
            format=args.format, topic=args.topic,
        )  # fmt: skip
    except LegofnError as e:
        print(f"legofn.peers {args.name}: {e}", file=sys.stderr)
        return 3 if isinstance(e, PeerUnavailable) else 2
    print(f"{args.name}: {summary['frames']} scans in {summary['wall_time_s']:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
