"""`legofn run DATA`: SLAM over a recording, one run folder out."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from legofn.commands import add_command
from legofn.errors import InputError, LegofnError

LOOP_METHODS = ["fn", "icp", "gicp", "none"]


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "run",
        "run SLAM over a recording (KITTI folder, PCD/PLY folder, ROS bag, pcap)",
        "legofn run ../shared/data/kitti-raw-sfnd-seq --sensor hdl64 --out runs/kitti-raw",
    )
    p.add_argument("data", help="recording: folder of scans, KITTI sequence, .bag, .db3, .mcap")
    p.add_argument(
        "--sensor", help="sensor preset name or YAML file (default: the config's, else auto)"
    )
    p.add_argument("--config", help="YAML file overriding the default configuration")
    p.add_argument("--out", help="run folder (default: runs/<data>-<time>)")
    p.add_argument("--gt", help="ground truth (KITTI or TUM poses) to evaluate against")
    p.add_argument("--start", type=int, default=0, help="first scan index")
    p.add_argument("--max-frames", type=int, help="process at most N scans")
    p.add_argument("--loop", choices=LOOP_METHODS, help="loop closure method (default fn)")
    p.add_argument("--loop-candidates", choices=["distance", "descriptor", "both"])
    p.add_argument("--no-dynamic-removal", action="store_true", help="keep moving objects")
    p.add_argument("--topic", help="PointCloud2 topic in a bag (default: the only one)")
    p.add_argument("--format", help="force a loader (see `legofn info --help`)")
    p.add_argument("--labels", help="folder of per-point .label files to score dynamic removal")
    p.add_argument("--no-report", action="store_true", help="skip the HTML report")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def build_config(args: argparse.Namespace) -> dict:
    """The one configuration path: C++ defaults < --config FILE < the flags actually given."""
    from legofn.config import default_config, load_config, merge_config

    config = default_config()
    if getattr(args, "config", None):
        config = merge_config(config, load_config(args.config), source=str(args.config))
    flags: dict = {}
    if getattr(args, "loop", None):
        flags.setdefault("loop", {})["method"] = args.loop
    if getattr(args, "loop_candidates", None):
        flags.setdefault("loop", {})["candidates"] = args.loop_candidates
    if getattr(args, "no_dynamic_removal", False):
        flags.setdefault("dynamic_removal", {})["enabled"] = False
    if getattr(args, "sensor", None):
        flags["sensor"] = args.sensor
    return merge_config(config, flags, source="command line")


def resolve_sensor(name: str, dataset):
    from legofn.sensors import auto_preset, load_preset

    if name != "auto":
        return load_preset(name), f"sensor {name}"
    # auto_preset measures the beam table itself when no preset fits (the generic sensor).
    return auto_preset(dataset.sample_frames(3))


def main(args: argparse.Namespace) -> int:
    from legofn.datasets import open_dataset
    from legofn.pipeline import Pipeline
    from legofn.runner import RunOptions, run_sequence

    dataset = open_dataset(args.data, format=args.format, topic=args.topic)
    if args.start < 0 or args.start >= len(dataset):
        raise InputError(args.data, f"--start {args.start} is outside 0..{len(dataset) - 1}")
    if args.labels and not Path(args.labels).is_dir():
        raise InputError(args.labels, "not a folder of .label files")
    # A bad ground-truth file fails before the run, not after it.
    gt_traj = None
    if args.gt:
        from legofn.eval import load_trajectory

        gt_traj = load_trajectory(args.gt)
    config = build_config(args)
    sensor, reason = resolve_sensor(str(config.get("sensor", "auto")), dataset)
    out = Path(args.out or f"runs/{Path(args.data).stem}-{time.strftime('%Y%m%d-%H%M%S')}")
    config["sensor"] = sensor.name
    pipeline = Pipeline(config, sensor=sensor)
    if not args.quiet:
        print(
            f"legofn run: {len(dataset)} scans from {args.data} ({dataset.loader}); "
            f"sensor {sensor.name} ({reason}); loop {config['loop']['method']}; out {out}",
            file=sys.stderr,
        )
    opts = RunOptions(
        out_dir=out, start=args.start, max_frames=args.max_frames, progress=not args.quiet
    )
    summary = run_sequence(dataset, pipeline, opts, pipeline.resolved_config())

    if args.labels:
        from legofn.runner import write_summary

        summary["dynamic_removal"] = score_dynamic_removal(pipeline, dataset, Path(args.labels))
        write_summary(out, summary)
    gt = ground_truth_for_run(args, dataset, gt_traj, out, summary["frames"])
    if gt:
        from legofn.eval import evaluate_run
        from legofn.runner import write_summary

        try:
            evaluation = evaluate_run(out, gt)
            summary["ate"] = evaluation["ate"]
            for key in ("sim3_scale", "length_error_m_per_100m"):  # beside the ATE
                summary[key] = evaluation[key]
            summary["evaluation"] = evaluation
            write_summary(out, summary)
        except LegofnError as e:  # the run's results stay; only the evaluation is missing
            print(f"legofn run: warning: not evaluated: {e}", file=sys.stderr)
            gt = None
    report = None
    if not args.no_report:
        from legofn.report import write_report

        report = write_report(out, gt_path=gt)
    print_summary(summary, out, report)
    return 130 if summary["interrupted"] else 0


def score_dynamic_removal(pipeline, dataset, labels_dir: Path) -> dict:
    """Precision and recall of the removed points against per-point labels (SemanticKITTI-style
    uint32 .label files, one per scan, named like the scans; the simulator writes them), SA and
    DA of the map (KTH benchmark) and, with the simulator's boxes.json next to the label folder,
    the ghost points left in the map."""
    import json

    from legofn.eval.dynamic import dynamic_removal_scores, map_scores

    labels, scans = {}, {}
    for i in pipeline.keyframe_scans():
        path = labels_dir / f"{i:06d}.label"
        if not path.is_file():
            raise InputError(path, "missing label file for a keyframe scan")
        frame = dataset[i]
        scan_labels = np.fromfile(path, dtype=np.uint32) & 0xFFFF  # lower 16 bits: the class
        if len(scan_labels) != len(frame.points) + frame.num_invalid or frame.num_invalid:
            raise InputError(path, f"{len(scan_labels)} labels for {len(frame.points)} points")
        labels[i], scans[i] = scan_labels, frame.points
    boxes = None
    boxes_path = labels_dir.parent / "boxes.json"
    if boxes_path.is_file():
        try:
            boxes = json.loads(boxes_path.read_text())["scans"]
        except (ValueError, KeyError, TypeError):
            raise InputError(boxes_path, "not a boxes.json with a 'scans' list") from None
    scores = dynamic_removal_scores(pipeline, labels, scans)
    scores.update(map_scores(pipeline, labels, scans, boxes))
    return scores


def ground_truth_for_run(args, dataset, gt_traj, out: Path, frames: int) -> Path | None:
    """The ground truth to evaluate against. Index-matched poses (KITTI files, the dataset's own)
    are cut to the processed scans and rebased on the first one, and written beside the results
    so the run folder evaluates on its own; time-stamped ones are matched by time."""
    from legofn.io import write_poses_kitti

    first, last = args.start, args.start + frames
    poses = None
    if gt_traj is not None:
        if gt_traj.stamps_s is not None or gt_traj.rotations is None:
            return Path(args.gt)
        if len(gt_traj.positions_m) != len(dataset):
            if first == 0 and len(gt_traj.positions_m) >= frames:
                last = frames
            else:
                raise InputError(
                    args.gt,
                    f"{len(gt_traj.positions_m)} poses for {len(dataset)} scans: "
                    "KITTI poses are matched by index",
                )
        poses = gt_traj.poses
    elif dataset.gt_poses is not None:
        poses = dataset.gt_poses
    if poses is None or frames == 0:
        return None
    path = out / "gt_poses_kitti.txt"
    write_poses_kitti(path, rebase(poses[first:last]))
    return path


def rebase(poses):
    """Poses relative to the first one: the run's world frame is the first processed scan."""
    return np.linalg.inv(poses[0]) @ poses


def print_summary(summary: dict, out: Path, report: Path | None) -> None:
    line = (
        f"{summary['frames']} scans in {summary['wall_time_s']:.1f} s "
        f"({summary['scans_per_s']:.1f} scans/s, CPU {summary['cpu_percent']:.0f}%), "
        f"path {summary['path_length_m']:.1f} m, "
        f"loops {summary['loops_accepted']}/{summary['loops_tried']} accepted"
    )
    if "ate" in summary:
        line += f", ATE RMSE {summary['ate']['rmse']:.3f} m (STD {summary['ate']['std']:.3f} m)"
    if summary.get("sim3_scale") is not None:
        line += f", Sim(3) scale {summary['sim3_scale']:.4f}"
    if summary.get("length_error_m_per_100m") is not None:
        line += f", length error {summary['length_error_m_per_100m']:+.2f} m/100 m"
    print(line)
    print(f"results: {out}")
    if report:
        print(f"report:  {report}")
