"""Batch benchmark: the wall time of a 6-run plan (3 simulated recordings x loop none, icp) on a
local two-node Ray cluster (one CPU per node, like two machines with one core each), and on the
local Ray that `legofn batch` starts without --address, against the same 6 runs as serial
`legofn run` processes, one after another.

    .venv/bin/python benchmarks/batch.py                  # 3 x 150-scan demo recordings
    .venv/bin/python benchmarks/batch.py --frames 60      # a quick check
    .venv/bin/python benchmarks/batch.py --markdown docs/benchmarks.md

The cluster is started (`ray start --head` on 127.0.0.2 and a second `ray start --address`,
which finds itself on 127.0.0.1) and stopped (`ray stop --force`) by the script. The batch time
is that of the whole `legofn batch` command: joining or starting Ray, the runs, the tables.
Both sides write no HTML report. The serial runs use the core's default threads (every core); a
Ray task with one CPU gets OMP_NUM_THREADS=1 from Ray.
"""

from __future__ import annotations

import argparse
import os
import platform
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

RAY = Path(sys.executable).with_name("ray")
VARIANTS = ("none", "icp")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# Ray turns 127.0.0.1 into the machine's outward address; another loopback address it keeps.
HEAD_IP = "127.0.0.2"
ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_TOKEN": secrets.token_hex(32)}


def ray(*args: str) -> None:
    subprocess.run([str(RAY), *args], env=ENV, check=True, capture_output=True, timeout=180)


def simulate(root: Path, frames: int) -> list[Path]:
    out = []
    for seed in range(3):
        path = root / f"demo-seed{seed}"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "legofn",
                "simulate",
                "--scenario",
                "demo",
                "--seed",
                str(seed),
                "--frames",
                str(frames),
                "--out",
                str(path),
            ],
            check=True,
            capture_output=True,
        )
        out.append(path)
    return out


def serial(recordings: list[Path], out: Path) -> float:
    t0 = time.perf_counter()
    for rec in recordings:
        for loop in VARIANTS:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "legofn",
                    "run",
                    str(rec),
                    "--sensor",
                    "rs16",
                    "--loop",
                    loop,
                    "--out",
                    str(out / rec.name / loop),
                    "--quiet",
                    "--no-report",
                ],
                check=True,
                capture_output=True,
            )
    return time.perf_counter() - t0


def write_plan(recordings: list[Path], out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    plan = out.parent / "plan.yaml"
    plan.write_text(
        yaml.safe_dump(
            {
                "recordings": [{"path": str(r), "sensor": "rs16"} for r in recordings],
                "variants": [{"loop": v} for v in VARIANTS],
                "report": False,
            }
        )
    )
    return plan


def run_batch(plan: Path, out: Path, address: list[str]) -> float:
    """Wall time of the whole `legofn batch` command."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "legofn", "batch", str(plan), "--out", str(out), "--quiet"]
    subprocess.run([*cmd, *address], env=ENV, check=True, capture_output=True)
    return time.perf_counter() - t0


def batch_local(recordings: list[Path], out: Path) -> float:
    """`legofn batch` without --address: it starts a local Ray with this machine's cores."""
    return run_batch(write_plan(recordings, out), out, [])


def batch_cluster(recordings: list[Path], out: Path) -> float:
    """`legofn batch --address` on a two-node cluster (one CPU each) started here."""
    plan = write_plan(recordings, out)
    port = free_port()
    temp = Path(tempfile.mkdtemp(prefix="rb", dir="/tmp"))
    head = [f"--port={port}", f"--node-ip-address={HEAD_IP}", "--include-dashboard=false"]
    common = ["--num-cpus=1", "--disable-usage-stats"]
    try:
        ray("start", "--head", *head, *common, f"--temp-dir={temp / 'h'}")
        ray("start", f"--address={HEAD_IP}:{port}", *common, f"--temp-dir={temp / 'n'}")
        return run_batch(plan, out, ["--address", f"{HEAD_IP}:{port}"])
    finally:
        subprocess.run([str(RAY), "stop", "--force"], capture_output=True, timeout=180)
        shutil.rmtree(temp, ignore_errors=True)


def same_poses(a: Path, b: Path, recordings: list[Path]) -> bool:
    return all(
        (a / r.name / v / "poses_kitti.txt").read_bytes()
        == (b / r.name / v / "poses_kitti.txt").read_bytes()
        for r in recordings
        for v in VARIANTS
    )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=150, help="scans per recording (default 150)")
    p.add_argument("--markdown", help="append the result to this Markdown file")
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix="legofn-batch-bench-") as tmp:
        root = Path(tmp)
        recordings = simulate(root / "data", args.frames)
        load0 = os.getloadavg()
        t_serial = serial(recordings, root / "serial")
        t_cluster = batch_cluster(recordings, root / "cluster" / "out")
        t_local = batch_local(recordings, root / "local" / "out")
        load1 = os.getloadavg()
        same = all(
            same_poses(root / "serial", root / kind / "out", recordings)
            for kind in ("cluster", "local")
        )
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    lines = [
        f"### Run of {stamp} ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average {load0[0]:.1f} before, {load1[0]:.1f} after)",
        "",
        f"6 runs: 3 simulated demo recordings x {args.frames} rs16 scans x loop none, icp.",
        "",
        "| | wall time (s) (speed-up) |",
        "|---|---:|",
        f"| serial `legofn run`, one after another | {t_serial:.1f} |",
        f"| `legofn batch --address`, two one-CPU Ray nodes | {t_cluster:.1f} "
        f"({t_serial / t_cluster:.2f}x) |",
        f"| `legofn batch`, local Ray ({os.cpu_count()} CPUs) | {t_local:.1f} "
        f"({t_serial / t_local:.2f}x) |",
        "",
        f"Poses identical to the serial runs, byte for byte: {'yes' if same else 'NO'}.",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        with open(args.markdown, "a") as f:
            f.write("\n" + text)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
