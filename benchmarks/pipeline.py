"""Pipeline benchmark: scans/s, CPU occupancy, peak RSS and ATE of `legofn run --loop none`,
`--loop icp`, `--loop fn` and KISS-ICP on the same simulated rs16 and hdl64 sequences, in one
run, with the ratios to KISS-ICP. Also checks that time per scan stays flat over the sequence.

    .venv/bin/python benchmarks/pipeline.py                 # ~1200-scan sequences
    .venv/bin/python benchmarks/pipeline.py --frames 4600   # the issue's long-run check
    .venv/bin/python benchmarks/pipeline.py --markdown docs/benchmarks.md

KISS-ICP comes from PyPI (`pip install kiss-icp`); it is installed into the venv if missing.
Each method runs in its own process behind a small wrapper that reports that process's peak RSS
(RUSAGE_CHILDREN of the wrapper), so the numbers of one method do not leak into another.
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KITTI00 = ROOT.parent / "shared" / "data" / "kitti-odometry-gt-poses" / "00.txt"
WRAPPER = (
    "import resource, subprocess, sys, time\n"
    "t0 = time.perf_counter()\n"
    "r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)\n"
    "u = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
    "print(r.returncode, time.perf_counter() - t0, u.ru_utime + u.ru_stime, u.ru_maxrss)\n"
    "sys.stderr.write(r.stderr.decode(errors='replace')[-2000:])\n"
)


def ensure_kiss_icp() -> None:
    if importlib.util.find_spec("kiss_icp") is None:
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "kiss-icp"], check=True)


def make_sequences(work: Path, frames: int, seed: int) -> dict[str, Path]:
    from legofn.sim import simulate, write_kitti

    specs = {
        "rs16-orchard": dict(scenario="scene2", sensor="rs16"),
        "hdl64-town": dict(scenario="town", sensor="hdl64", trajectory=str(KITTI00)),
    }
    out = {}
    for name, spec in specs.items():
        folder = work / name
        if not (folder / "poses.txt").exists():
            t0 = time.perf_counter()
            seq = simulate(seed=seed, frames=frames, **spec)
            write_kitti(seq, folder)
            print(f"simulated {name}: {len(seq.scans)} scans in {time.perf_counter() - t0:.0f} s")
        out[name] = folder
    return out


def command(method: str, data: Path, out: Path, sensor: str) -> list[str]:
    if method == "kiss-icp":
        return [sys.executable, "-m", "legofn.peers", "kiss-icp", str(data), "--out", str(out)]
    return [
        *(sys.executable, "-m", "legofn", "run", str(data), "--loop", method),
        *("--sensor", sensor, "--out", str(out), "--quiet", "--no-report"),
    ]


def measure(cmd: list[str]) -> dict:
    r = subprocess.run([sys.executable, "-c", WRAPPER, *cmd], capture_output=True, text=True)
    code, wall, cpu, rss_kb = r.stdout.split()
    return {
        "ok": code == "0",
        "error": r.stderr.strip().splitlines()[-1:] if code != "0" else [],
        "wall_s": float(wall),
        "cpu_percent": 100.0 * float(cpu) / float(wall),
        "peak_rss_mb": int(rss_kb) / 1024.0,
    }


def flatness(run_dir: Path) -> float | None:
    """Mean time per scan over the last fifth divided by the first fifth (1.0 = flat)."""
    path = run_dir / "timing.csv"
    if not path.exists():
        return None
    with path.open() as f:
        totals = np.array([float(r["total_ms"]) for r in csv.DictReader(f)])
    k = max(1, len(totals) // 5)
    return float(totals[-k:].mean() / max(totals[:k].mean(), 1e-9))


def bench(name: str, data: Path, methods: list[str], work: Path) -> list[dict]:
    from legofn.eval import evaluate_run

    sensor = name.split("-")[0]
    frames = len(list((data / "velodyne").glob("*.bin")))
    rows = []
    for method in methods:
        out = work / "runs" / name / method
        m = measure(command(method, data, out, sensor))
        row = {"sequence": name, "method": method, "frames": frames, **m}
        if m["ok"]:
            row["scans_per_s"] = frames / m["wall_s"]
            ate = evaluate_run(out, data / "poses.txt")
            row["ate_rmse_m"], row["ate_std_m"] = ate["rmse"], ate["std"]
            row["time_growth"] = flatness(out)
        rows.append(row)
        print(json.dumps(row))
    return rows


def table(rows: list[dict]) -> str:
    head = (
        "| sequence | method | scans/s | x KISS-ICP | CPU % | peak RSS (MB) | ATE RMSE (m) "
        "| STD (m) | time last/first fifth |"
    )
    lines = [head, "|" + "---|" * 9]
    for seq in dict.fromkeys(r["sequence"] for r in rows):
        group = [r for r in rows if r["sequence"] == seq]
        kiss = next((r for r in group if r["method"] == "kiss-icp" and r["ok"]), None)
        for r in group:
            if not r["ok"]:
                lines.append(f"| {seq} | {r['method']} | failed: {' '.join(r['error'])} |")
                continue
            ratio = r["scans_per_s"] / kiss["scans_per_s"] if kiss else float("nan")
            growth = r.get("time_growth")
            lines.append(
                f"| {seq} | {r['method']} | {r['scans_per_s']:.1f} | {ratio:.2f} | "
                f"{r['cpu_percent']:.0f} | {r['peak_rss_mb']:.0f} | {r['ate_rmse_m']:.3f} | "
                f"{r['ate_std_m']:.3f} | {'-' if growth is None else f'{growth:.2f}'} |"
            )
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--frames", type=int, default=1200)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--methods", default="none,icp,fn,kiss-icp")
    p.add_argument("--work", default=str(ROOT / "build" / "bench-pipeline"))
    p.add_argument("--markdown", help="append the table to this Markdown file")
    args = p.parse_args()
    methods = args.methods.split(",")
    if "kiss-icp" in methods:
        ensure_kiss_icp()
    work = Path(args.work) / f"f{args.frames}-s{args.seed}"
    rows = []
    for name, data in make_sequences(work, args.frames, args.seed).items():
        rows += bench(name, data, methods, work)
    text = table(rows)
    print(text)
    if args.markdown:
        stamp = time.strftime("%Y-%m-%d")
        machine = f"{platform.processor() or platform.machine()}, 2 cores"
        with open(args.markdown, "a") as f:
            f.write(f"\n## Pipeline ({stamp}, {machine}, {args.frames} scans)\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
