"""`legofn simulate`: writes a simulated LiDAR sequence with exact ground truth."""

from __future__ import annotations

import argparse
import time

from legofn.commands import add_command

# The named orchard scenarios of legofn.sim.scenarios (kept as names here so that building the
# parser does not import the simulator), plus the two driven along a recorded trajectory.
SCENARIOS = ["demo", "scene1", "scene2", "scene3", "farm"]
SCENARIOS += ["scene1-short", "scene3-short", "farm-short", "orchard", "town"]


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "simulate",
        "simulate an orchard (or town) LiDAR sequence with exact ground truth",
        "legofn simulate --scenario demo --sensor rs16 --seed 0 --out sim/demo",
        description=(
            "Simulates a spinning LiDAR driven through an orchard (or a town around a recorded\n"
            "trajectory) and writes a KITTI-style folder: velodyne/*.bin, poses.txt, times.txt,\n"
            "labels/*.label (0 ground, 1 trunk, 2 canopy, 3 structure, 4 dynamic),\n"
            "point_times/*.bin, gnss.txt (TUM), revisits.csv, boxes.json, meta.json.\n"
            "See docs/simulator.md."
        ),
    )
    p.add_argument(
        "--scenario",
        default="demo",
        choices=SCENARIOS,
        help="scene and path (default demo); orchard and town need --trajectory",
    )
    p.add_argument(
        "--sensor",
        default="rs16",
        help="sensor preset (rs16, vlp16, hdl32, hdl64, os1-64, ...) or YAML file",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed; same seed, same bytes")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--frames", type=int, default=None, help="keep only the first N scans (after --stride)"
    )
    p.add_argument("--stride", type=int, default=1, help="keep every K-th scan")
    p.add_argument(
        "--trajectory", default=None, help="drive a KITTI, TUM or MTLS RTK-GNSS pose file"
    )
    p.add_argument(
        "--ideal",
        action="store_true",
        help="a perfect sensor in the same orchard: exact ranges, no dropouts or mixed pixels, "
        "no motion distortion",
    )
    p.add_argument(
        "--no-motion-distortion",
        action="store_true",
        help="all points of a sweep from its start pose",
    )
    return p


def main(args: argparse.Namespace) -> int:
    from legofn.sim import simulate, write_kitti

    overrides = {"motion_distortion": False} if args.no_motion_distortion else {}
    start = time.perf_counter()
    seq = simulate(
        scenario=args.scenario,
        sensor=args.sensor,
        seed=args.seed,
        frames=args.frames,
        stride=args.stride,
        trajectory=args.trajectory,
        realism="ideal" if args.ideal else "default",
        **overrides,
    )
    out = write_kitti(seq, args.out)
    m = seq.meta
    print(
        f"wrote {m['scans']} scans ({m['path_length_m']:.1f} m, {m['duration_s']:.1f} s, "
        f"{len(seq.revisits)} revisit pairs) to {out} in {time.perf_counter() - start:.1f} s"
    )
    return 0
