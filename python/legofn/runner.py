"""The run loop behind `legofn run`: dataset in, one run folder out.

Everything a run produces goes to one folder; files that grow during the run (poses, timing)
are flushed line by line so an interrupted run keeps what it had, and the rest is written
atomically at the end (also after Ctrl-C).
"""

from __future__ import annotations

import csv
import json
import resource
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from legofn.datasets.prefetch import Prefetcher
from legofn.io import TrajectoryWriter, write_pcd, write_poses_kitti, write_poses_tum
from legofn.io._atomic import atomic_open

LOOP_FIELDS = ["query", "match", "method", "fitness", "inliers", "accepted", "reason", "time_ms"]
# loops_poses.csv, one row per loops.csv row (same order): the registered T_match_query as KITTI's
# row-major 3x4, and for accepted loops the loop factor's standard deviations (sqrt of the
# diagonal of the inverse information, rx ry rz in rad, tx ty tz in m; 0 when not accepted),
# and the gate that decided it (rule: accepted, fitness, overlap, slid, odometry, ambiguous, ...).
LOOP_POSE_FIELDS = [
    "query",
    "match",
    "accepted",
    *[f"T{r}{c}" for r in range(3) for c in range(4)],
    *[f"sigma_{a}" for a in ("rx", "ry", "rz", "tx", "ty", "tz")],
    "rule",
]


@dataclass
class RunOptions:
    out_dir: Path
    start: int = 0
    max_frames: int | None = None
    progress: bool = True
    map_format: str = "pcd"  # or "ply"
    prefetch: int = 2  # scans loaded ahead in a background thread


@dataclass
class RunState:
    frames_done: int = 0
    degenerate_scans: int = 0
    heading_weak_scans: int = 0
    skipped_scans: int = 0
    invalid_points: int = 0
    interrupted: bool = False
    timestamps: list[float] = field(default_factory=list)


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="scan",
        disable=not enabled,
        dynamic_ncols=True,
        file=sys.stderr,
        smoothing=0.1,
    )


class _TimingWriter:
    """timing.csv: one row per scan, stage times in ms (loop_registration_ms: all loop
    candidates' target sub-maps and registrations) and loop_candidates (how many were
    registered), flushed per row."""

    def __init__(self, path: Path):
        self._file = open(path, "w", newline="")  # noqa: SIM115 - closed in close()
        self._writer: csv.writer | None = None
        self._stages: list[str] = []

    def write(self, scan: int, stages: dict[str, float], loop_candidates: int = 0) -> None:
        if self._writer is None:
            self._stages = list(stages)
            self._writer = csv.writer(self._file)
            self._writer.writerow(["scan", *[f"{s}_ms" for s in self._stages], "loop_candidates"])
        times = [f"{stages.get(s, 0.0):.3f}" for s in self._stages]
        self._writer.writerow([scan, *times, int(loop_candidates)])
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def write_loops_csv(path: Path, events: list[dict]) -> None:
    rows = [",".join(LOOP_FIELDS)]
    for e in events:
        rows.append(
            ",".join(
                [
                    str(int(e["query"])),
                    str(int(e["match"])),
                    str(e["method"]),
                    f"{float(e['fitness']):.6f}",
                    str(int(e["inliers"])),
                    "1" if e["accepted"] else "0",
                    str(e["reason"]).replace(",", ";"),
                    f"{float(e['time_ms']):.3f}",
                ]
            )
        )
    atomic_write_text(path, "\n".join(rows) + "\n")


def _loop_sigmas(information) -> list[float]:
    info = np.asarray(information if information is not None else np.zeros((6, 6)), float)
    if not np.any(info):
        return [0.0] * 6
    try:
        return np.sqrt(np.clip(np.diag(np.linalg.inv(info)), 0.0, None)).tolist()
    except np.linalg.LinAlgError:
        return [float("inf")] * 6


def write_loop_poses_csv(path: Path, events: list[dict]) -> None:
    """loops_poses.csv: the registered pose and factor sigmas of every loops.csv row."""
    rows = [",".join(LOOP_POSE_FIELDS)]
    for e in events:
        T = np.asarray(e.get("T_match_query", np.eye(4)), float)
        values = [f"{v:.9g}" for v in T[:3, :4].reshape(-1)]
        sigmas = [f"{v:.6g}" for v in _loop_sigmas(e.get("information"))]
        accepted = "1" if e["accepted"] else "0"
        ids = [str(int(e["query"])), str(int(e["match"])), accepted]
        rows.append(",".join([*ids, *values, *sigmas, str(e.get("rule", ""))]))
    atomic_write_text(path, "\n".join(rows) + "\n")


def atomic_write_text(path: Path, text: str) -> None:
    with atomic_open(path) as f:
        f.write(text)


def path_length(poses: np.ndarray) -> float:
    if len(poses) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1).sum())


class RunLoop:
    """One run folder fed one scan at a time. `run_sequence` drives it from a dataset, the ROS
    node (legofn.ros) from received clouds: `step` per scan, `snapshot` writes the whole folder
    mid-run and keeps streaming, `finish` writes it at the end."""

    def __init__(
        self,
        pipeline,
        options: RunOptions,
        resolved_config: dict,
        dataset_name: str = "",
        warn=None,
    ):
        self.pipeline = pipeline
        self.out = Path(options.out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        config_text = yaml.safe_dump(resolved_config, sort_keys=False)
        atomic_write_text(self.out / "config.yaml", config_text)
        self._method = resolved_config.get("loop", {}).get("method", "unknown")
        self._dataset_name = dataset_name
        self._warn = warn or (lambda message: print(message, file=sys.stderr))
        self.state = RunState()
        self._traj = TrajectoryWriter(self.out / "poses_kitti.txt", self.out / "poses_tum.txt")
        self._timing = _TimingWriter(self.out / "timing.csv")
        self._usage0 = resource.getrusage(resource.RUSAGE_SELF)
        self._t0 = time.perf_counter()
        self._streaming = True

    def step(self, index: int, frame, publish=None) -> np.ndarray:
        """Processes one frame; returns its T_world_lidar. `publish(T, info)`, called right
        after the pipeline, may return extra timing.csv columns (name -> ms)."""
        T = self.pipeline.process(
            frame.points,
            frame.timestamp,
            intensity=frame.intensity,
            ring=frame.ring,
            time=frame.time,
        )
        info = self.pipeline.last_frame()
        extra_times = publish(T, info) if publish is not None else None
        state = self.state
        state.frames_done += 1
        state.timestamps.append(float(frame.timestamp))
        state.invalid_points += int(getattr(frame, "num_invalid", 0))
        state.degenerate_scans += bool(info.get("degenerate", False))
        state.heading_weak_scans += bool(info.get("heading_weak", False))
        if info.get("skipped", False):
            state.skipped_scans += 1
            # Not an error: the scan still gets a pose line (extrapolated motion).
            self._warn(
                f"warning: scan {index} ({getattr(frame, 'source', '')}): too few points, "
                "pose extrapolated"
            )
        self._traj.write(frame.timestamp, T)
        times = info.get("times_ms", {})
        if extra_times:
            times = {**times, **extra_times}
        self._timing.write(index, times, info.get("loop_candidates", 0))
        return T

    def close_streams(self) -> None:
        if self._streaming:
            self._traj.close()
            self._timing.close()
            self._streaming = False

    def finish(self, extra_summary: dict | None = None) -> dict:
        """Writes the run folder; returns summary.json's dict."""
        self.close_streams()
        return self._write(extra_summary, final=True)

    def snapshot(self, extra_summary: dict | None = None) -> dict:
        """Writes the run folder of the scans so far; the following scans append to it."""
        if not self._streaming:
            return self._write(extra_summary)
        self._traj.close()
        summary = self._write(extra_summary)
        self._traj = _AppendingTrajectoryWriter(
            self.out / "poses_kitti.txt", self.out / "poses_tum.txt"
        )
        return summary

    def _write(self, extra_summary: dict | None, final: bool = False) -> dict:
        state, pipeline, out = self.state, self.pipeline, self.out
        wall = time.perf_counter() - self._t0
        usage1 = resource.getrusage(resource.RUSAGE_SELF)
        usage0 = self._usage0
        cpu = (usage1.ru_utime - usage0.ru_utime) + (usage1.ru_stime - usage0.ru_stime)

        # The optimised trajectory replaces the live one (same lines count, atomically).
        poses = np.asarray(pipeline.trajectory()).reshape(-1, 4, 4)
        stamps = np.asarray(state.timestamps[: len(poses)])
        if len(poses) == state.frames_done:
            write_poses_kitti(out / "poses_kitti.txt", poses)
            write_poses_tum(out / "poses_tum.txt", stamps, poses)
        # At the end, the final pass of dynamic-object removal: movers the last keyframes saw
        # leave the map (a snapshot mid-run leaves the pipeline as it is).
        finish_s = 0.0
        if final and hasattr(pipeline, "finish"):
            t_finish = time.perf_counter()
            pipeline.finish()
            finish_s = time.perf_counter() - t_finish
        events = list(pipeline.loop_events())
        write_loops_csv(out / "loops.csv", events)
        write_loop_poses_csv(out / "loops_poses.csv", events)
        map_points = np.asarray(pipeline.map(), dtype=np.float64).reshape(-1, 3)
        write_pcd(
            out / "map.pcd", {"x": map_points[:, 0], "y": map_points[:, 1], "z": map_points[:, 2]}
        )

        summary = {
            "method": self._method,
            "dataset": self._dataset_name,
            "frames": state.frames_done,
            "interrupted": state.interrupted,
            "wall_time_s": round(wall, 3),
            "cpu_time_s": round(cpu, 3),
            "cpu_percent": round(100.0 * cpu / wall, 1) if wall > 0 else 0.0,
            "peak_rss_mb": round(usage1.ru_maxrss / 1024.0, 1),
            "scans_per_s": round(state.frames_done / wall, 2) if wall > 0 else 0.0,
            "dynamic_final_pass_s": round(finish_s, 3),
            "path_length_m": round(path_length(poses), 3),
            "loops_tried": len(events),
            "loops_accepted": sum(bool(e["accepted"]) for e in events),
            # Candidates by the gate that decided them (loops_poses.csv's rule column).
            "loop_rules": dict(Counter(str(e.get("rule", "")) for e in events)),
            "degenerate_scans": state.degenerate_scans,
            # Heading taken from the motion model (bare ground, no structure in range).
            "heading_weak_scans": state.heading_weak_scans,
            "skipped_scans": state.skipped_scans,
            "invalid_points_dropped": state.invalid_points,
            "map_points": int(len(map_points)),
        }
        summary.update(pipeline.stats() if hasattr(pipeline, "stats") else {})
        summary.update(extra_summary or {})
        write_summary(out, summary)
        return summary


class _AppendingTrajectoryWriter(TrajectoryWriter):
    """Continues pose files that a snapshot rewrote (appends where TrajectoryWriter truncates)."""

    def __init__(self, path_kitti: Path, path_tum: Path):
        super().__init__(None, None)
        for path, is_tum in ((path_kitti, False), (path_tum, True)):
            self._files.append((open(path, "a", encoding="utf-8"), is_tum))  # noqa: SIM115


def run_sequence(dataset, pipeline, options: RunOptions, resolved_config: dict) -> dict:
    """Runs `pipeline` over `dataset` and writes the run folder. Returns summary.json's dict."""
    stop = len(dataset)
    if options.max_frames is not None:
        stop = min(stop, options.start + options.max_frames)
    indices = range(options.start, stop)
    bar = None
    run = RunLoop(
        pipeline,
        options,
        resolved_config,
        dataset_name=getattr(dataset, "name", ""),
        warn=lambda message: bar.write(message, file=sys.stderr),
    )
    bar = _progress(len(indices), options.progress)
    # The next scans load in a thread while the C++ pipeline (GIL released) runs on this one.
    prefetch = Prefetcher(dataset, indices, depth=options.prefetch)
    try:
        for i, frame in zip(indices, prefetch, strict=False):
            run.step(i, frame)
            bar.update(1)
    except KeyboardInterrupt:
        run.state.interrupted = True
        print("\ninterrupted: writing what was done", file=sys.stderr)
    finally:
        prefetch.close()
        bar.close()
        run.close_streams()
    return run.finish()


def write_summary(out: Path, summary: dict) -> None:
    atomic_write_text(Path(out) / "summary.json", json.dumps(summary, indent=2) + "\n")
