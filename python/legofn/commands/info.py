"""`legofn info DATA`: what the loaders make of a recording, without running anything."""

from __future__ import annotations

import argparse
import json

from legofn.commands import add_command
from legofn.datasets import FORMATS, LOADERS, open_dataset
from legofn.sensors import detect_sensor


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "info",
        "show how a recording would be read: loader, frames, points, fields, sensor",
        "legofn info recordings/orchard.bag --topic /velodyne_points",
        description="Shows which loader reads DATA, its frame count, points per scan (over a "
        "sample of frames), the fields present (ring, per-point time, intensity), and the sensor "
        "preset `--sensor auto` would pick, with the reason.",
    )
    p.add_argument("data", metavar="DATA", help="folder of scans, scan file, bag or .pcap")
    p.add_argument("--format", choices=FORMATS, help="force a loader instead of guessing")
    p.add_argument("--topic", help="PointCloud2 topic of a bag (default: the only one)")
    p.add_argument("--gt", metavar="FILE", help="ground-truth trajectory (KITTI or TUM)")
    p.add_argument("--sample", type=int, default=5, metavar="N", help="frames to read (default 5)")
    p.add_argument("--json", action="store_true", help="print the description as JSON")
    return p


def main(args: argparse.Namespace) -> int:
    ds = open_dataset(args.data, format=args.format, topic=args.topic, gt=args.gt)
    frames = ds.sample_frames(max(1, args.sample))
    info = ds.describe(frames)
    info["sensor"], info["sensor_reason"] = detect_sensor(frames)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    loader = next((lo.description for lo in LOADERS if lo.name == info["loader"]), "")
    pts = info["points_per_scan"]
    yes = {True: "yes", False: "no"}
    fields = info["fields"]
    rows = [
        ("loader", f"{info['loader']} ({loader})" if loader else info["loader"]),
        (
            "frames",
            f"{info['frames']} over {info['duration_s']:.1f} s"
            + (f" (times: {info['timestamps']})" if "timestamps" in info else ""),
        ),
        (
            "points/scan",
            f"min {pts['min']}, median {pts['median']}, max {pts['max']} "
            f"(frames {', '.join(map(str, info['sampled_frames']))})",
        ),
        (
            "fields",
            f"ring {yes[fields['ring']]}, per-point time {yes[fields['time']]}, "
            f"intensity {yes[fields['intensity']]}",
        ),
        ("NaN/inf", f"{info['invalid_points']} points dropped in the sampled frames"),
        ("ground truth", info["ground_truth"] or "none"),
        ("sensor", f"{info['sensor']}: {info['sensor_reason']}"),
    ]
    for key in ("topic", "metadata", "calibration", "scan_folder"):
        if key in info and info[key] != info["path"]:
            rows.insert(1, (key.replace("_", " "), str(info[key])))
    print(info["path"])
    for key, value in rows:
        print(f"  {key:<13} {value}")
    return 0
