"""`legofn demo`: simulate a small orchard with one loop, run the full SLAM on it, evaluate."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from legofn.commands import add_command


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "demo",
        "simulate a small orchard, run LeGO-LOAM-FN on it, evaluate and write a report",
        "legofn demo --out runs/demo",
    )
    p.add_argument("--out", default="runs/demo", help="folder for the data and the results")
    p.add_argument("--sensor", default="rs16", help="simulated sensor preset (rs16)")
    p.add_argument("--seed", type=int, default=0, help="simulation seed")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(args: argparse.Namespace) -> int:
    from legofn.cli import main as cli_main
    from legofn.sim import simulate, write_kitti

    out = Path(args.out)
    data = out / "data"
    t0 = time.perf_counter()
    print(f"legofn demo: simulating the 'demo' orchard with a {args.sensor} (seed {args.seed})")
    seq = simulate(scenario="demo", sensor=args.sensor, seed=args.seed)
    write_kitti(seq, data)
    print(
        f"  {len(seq.scans)} scans, {seq.meta.get('path_length_m', 0):.0f} m "
        f"in {time.perf_counter() - t0:.1f} s -> {data}"
    )
    run_args = ["run", str(data), "--sensor", args.sensor, "--out", str(out / "fn")]
    if args.quiet:
        run_args.append("--quiet")
    return cli_main(run_args)
