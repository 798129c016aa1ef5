"""`legofn ros`: SLAM live as a ROS 1 node; the run folder of `legofn run` on save and exit."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from legofn.commands import add_command
from legofn.errors import LegofnError


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "ros",
        "run SLAM live as a ROS 1 node (PointCloud2 in; odometry, path, map, loops, TF out)",
        "legofn ros --sensor rs16 --points-topic /points_raw --out runs/robot",
        description=(
            "Subscribes to sensor_msgs/PointCloud2 and publishes /legofn/odometry, /legofn/path,\n"
            "/legofn/map, /legofn/loops and TF map -> the cloud's frame. The service\n"
            "/legofn/save (std_srvs/Trigger) writes the run folder, as does shutting the node\n"
            "down (Ctrl-C, rosnode kill). Needs a ROS master (roscore) and ROS 1:\n"
            "bash scripts/setup.sh ros. See the README's section on ROS 1."
        ),
    )
    p.add_argument("--config", help="YAML file overriding the default configuration")
    p.add_argument(
        "--sensor", default="auto", help="sensor preset name or YAML file (auto: from 3 scans)"
    )
    p.add_argument(
        "--points-topic", default="/points_raw", help="PointCloud2 topic (default /points_raw)"
    )
    p.add_argument("--out", help="run folder (default: runs/ros-<time>)")
    p.add_argument("--queue", type=int, default=10, help="scans buffered before dropping (10)")
    p.add_argument("--no-report", action="store_true", help="skip the HTML report")
    # roslaunch appends __name:=... __log:=... (and users may add name:=value remappings).
    p.add_argument("ros_args", nargs="*", help=argparse.SUPPRESS)
    return p


def main(args: argparse.Namespace) -> int:
    from legofn.commands.run import build_config
    from legofn.ros import import_rospy
    from legofn.runner import RunOptions

    bad = [a for a in args.ros_args if ":=" not in a]
    if bad:
        raise LegofnError(f"unexpected argument {bad[0]!r} (only ROS remappings name:=value)")
    if args.queue < 1:
        raise LegofnError("--queue must be at least 1")
    import_rospy()  # fails first, with the install command, when ROS is missing
    # The same configuration path as `legofn run`: defaults < --config FILE < --sensor.
    config = build_config(
        argparse.Namespace(
            config=args.config or None, loop=None, loop_candidates=None, no_dynamic_removal=False
        )
    )
    sensor_name = args.sensor or str(config.pop("sensor", "auto"))
    out = Path(args.out or f"runs/ros-{time.strftime('%Y%m%d-%H%M%S')}")

    def make_pipeline(frames):
        from legofn.pipeline import Pipeline
        from legofn.sensors import auto_preset, load_preset

        if sensor_name == "auto":
            sensor, reason = auto_preset(frames)
        else:
            sensor, reason = load_preset(sensor_name), f"--sensor {sensor_name}"
        pipeline = Pipeline({**config, "sensor": sensor.name}, sensor=sensor)
        return pipeline, pipeline.resolved_config(), reason

    from legofn.ros.live import AUTO_SENSOR_SCANS
    from legofn.ros.ros1 import run_node

    options = RunOptions(out_dir=out, progress=False)
    live, summary = run_node(
        make_pipeline,
        options,
        topic=args.points_topic,
        auto_frames=AUTO_SENSOR_SCANS if sensor_name == "auto" else 0,
        queue_size=args.queue,
        report=not args.no_report,
    )
    if live.failed:
        raise LegofnError(live.failed)
    if summary is None:
        print(f"legofn ros: no scan received on {args.points_topic}; nothing written")
        return 0
    lat = summary["latency_ms"]
    print(
        f"{summary['frames']} scans processed of {live.received} received "
        f"({live.dropped} dropped, {sum(live.bad.values())} bad), latency p50 "
        f"{lat.get('p50', 0):.1f} ms p95 {lat.get('p95', 0):.1f} ms, "
        f"loops {summary['loops_accepted']}/{summary['loops_tried']} accepted",
        file=sys.stderr,
    )
    print(f"results: {out}")
    return 0
