"""Pipeline benchmark: scans/s, CPU occupancy, peak RSS and ATE of `legofn run --loop none`,
`--loop icp`, `--loop fn` and KISS-ICP on the same simulated rs16 and hdl64 sequences, in one
run, with the ratios to KISS-ICP and the speed goals checked (>= 2x KISS-ICP's scans/s on
16 beams, >= 1x on 64, at lower ATE). Also reports time per scan over the first and last fifth.

    .venv/bin/python benchmarks/pipeline.py                   # 600-scan rs16 + hdl64 sequences
    .venv/bin/python benchmarks/pipeline.py --frames 100      # a quick check
    .venv/bin/python benchmarks/pipeline.py --long            # all of scene2 (~4600 rs16 scans):
                                                              # time per scan flat, RSS < 1 GB
    .venv/bin/python benchmarks/pipeline.py --long --frames 60 --methods none   # check --long
    .venv/bin/python benchmarks/pipeline.py --markdown docs/benchmarks.md

KISS-ICP comes from PyPI (`pip install kiss-icp`); it is installed into the venv if missing. It
runs with its default configuration (as its docs advise) through `legofn.peers`, which hands it
per-point time normalised to the sweep and reports its poses at the sweep start like ours.
Each method runs in its own process behind a small wrapper that reports that process's peak RSS
(RUSAGE_CHILDREN of the wrapper), so the numbers of one method do not leak into another.
--threads N caps both sides alike (OMP_NUM_THREADS for legofn, max_num_threads for KISS-ICP).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import os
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


def sequence_specs(frames: int | None, long: bool) -> dict[str, dict]:
    if long:  # the whole of scene2: the 4600-scan flatness run
        return {"rs16-orchard-long": dict(scenario="scene2", sensor="rs16", frames=frames)}
    return {
        "rs16-orchard": dict(scenario="scene2", sensor="rs16", frames=frames),
        "hdl64-town": dict(scenario="town", sensor="hdl64", trajectory=str(KITTI00), frames=frames),
    }


def make_sequences(work: Path, specs: dict[str, dict], seed: int) -> dict[str, Path]:
    from legofn.sim import simulate, write_kitti

    out = {}
    for name, spec in specs.items():
        folder = work / name
        if not (folder / "poses.txt").exists():
            t0 = time.perf_counter()
            seq = simulate(seed=seed, **spec)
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


def measure(cmd: list[str], threads: int | None) -> dict:
    env = dict(os.environ)
    if threads:
        env["OMP_NUM_THREADS"] = str(threads)
        env["kiss_icp_registration"] = json.dumps({"max_num_threads": threads})
    r = subprocess.run(
        [sys.executable, "-c", WRAPPER, *cmd], capture_output=True, text=True, env=env
    )
    code, wall, cpu, rss_kb = r.stdout.split()
    return {
        "ok": code == "0",
        "error": r.stderr.strip().splitlines()[-1:] if code != "0" else [],
        "wall_s": float(wall),
        "cpu_percent": 100.0 * float(cpu) / float(wall),
        "peak_rss_mb": int(rss_kb) / 1024.0,
    }


def time_per_scan(run_dir: Path) -> dict:
    """Mean time per scan (timing.csv total_ms) over the first and the last fifth of the run."""
    path = run_dir / "timing.csv"
    if not path.exists():
        return {}
    with path.open() as f:
        totals = np.array([float(r["total_ms"]) for r in csv.DictReader(f)])
    k = max(1, len(totals) // 5)
    first, last = float(totals[:k].mean()), float(totals[-k:].mean())
    # The sub-map fills during the first ~50 keyframes (~50 m): the second fifth is past that.
    second = float(totals[k : 2 * k].mean()) if len(totals) >= 2 * k + 1 else first
    return {
        "ms_first_fifth": first,
        "ms_second_fifth": second,
        "ms_last_fifth": last,
        "time_growth": last / max(first, 1e-9),
    }


def bench(name: str, data: Path, methods: list[str], work: Path, threads: int | None) -> list[dict]:
    from legofn.eval import evaluate_run

    sensor = name.split("-")[0]
    frames = len(list((data / "velodyne").glob("*.bin")))
    rows = []
    for method in methods:
        out = work / "runs" / name / method
        m = measure(command(method, data, out, sensor), threads)
        row = {"sequence": name, "method": method, "frames": frames, **m}
        if m["ok"]:
            row["scans_per_s"] = frames / m["wall_s"]
            # CPU time per scan (all threads): on a shared machine it moves less than wall time.
            row["cpu_ms_per_scan"] = 10.0 * m["cpu_percent"] * m["wall_s"] / frames
            ate = evaluate_run(out, data / "poses.txt")
            row["ate_rmse_m"], row["ate_std_m"] = ate["rmse"], ate["std"]
            row.update(time_per_scan(out))
        rows.append(row)
        print(json.dumps(row))
    return rows


def table(rows: list[dict]) -> str:
    head = (
        "| sequence | method | scans/s | x KISS-ICP | CPU % | CPU ms/scan | peak RSS (MB) "
        "| ATE RMSE (m) | STD (m) | ms/scan first fifth | last fifth | last/first |"
    )
    lines = [head, "|" + "---|" * 12]
    for seq in dict.fromkeys(r["sequence"] for r in rows):
        group = [r for r in rows if r["sequence"] == seq]
        kiss = next((r for r in group if r["method"] == "kiss-icp" and r["ok"]), None)
        for r in group:
            if not r["ok"]:
                lines.append(f"| {seq} | {r['method']} | failed: {' '.join(r['error'])} |")
                continue
            ratio = f"{r['scans_per_s'] / kiss['scans_per_s']:.2f}" if kiss else "-"
            timing = (
                f"{r['ms_first_fifth']:.1f} | {r['ms_last_fifth']:.1f} | {r['time_growth']:.2f}"
                if "time_growth" in r
                else "- | - | -"
            )
            lines.append(
                f"| {seq} | {r['method']} | {r['scans_per_s']:.1f} | {ratio} | "
                f"{r['cpu_percent']:.0f} | {r['cpu_ms_per_scan']:.0f} | {r['peak_rss_mb']:.0f} | "
                f"{r['ate_rmse_m']:.3f} | "
                f"{r['ate_std_m']:.3f} | {timing} |"
            )
    return "\n".join(lines)


def goals(rows: list[dict], long: bool) -> list[str]:
    """The speed goals, one line each: PASS/FAIL with the numbers behind it."""
    out = []
    for r in rows:
        if not r["ok"] or r["method"] == "kiss-icp":
            continue
        seq = r["sequence"]
        if long:
            flat = r["time_growth"] <= 1.2
            out.append(
                f"{'PASS' if flat else 'FAIL'} {seq} {r['method']}: time per scan "
                f"{r['ms_first_fifth']:.1f} -> {r['ms_last_fifth']:.1f} ms "
                f"(x{r['time_growth']:.2f}, goal flat: <= 1.2; second fifth, sub-map full: "
                f"{r['ms_second_fifth']:.1f} ms)"
            )
            small = r["peak_rss_mb"] < 1024
            out.append(
                f"{'PASS' if small else 'FAIL'} {seq} {r['method']}: peak RSS "
                f"{r['peak_rss_mb']:.0f} MB (goal < 1024)"
            )
        kiss = next(
            (k for k in rows if k["sequence"] == seq and k["method"] == "kiss-icp" and k["ok"]),
            None,
        )
        if kiss is None:
            continue
        need = 1.0 if seq.startswith(("hdl64", "os1-64")) else 2.0
        speed = r["scans_per_s"] / kiss["scans_per_s"]
        ok = speed >= need and r["ate_rmse_m"] < kiss["ate_rmse_m"]
        out.append(
            f"{'PASS' if ok else 'FAIL'} {seq} {r['method']}: {speed:.2f}x KISS-ICP's scans/s "
            f"(goal >= {need:g}x), ATE {r['ate_rmse_m']:.3f} vs {kiss['ate_rmse_m']:.3f} m"
        )
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--frames", type=int, help="scans per sequence (default 600; --long: all of scene2)"
    )
    p.add_argument("--long", action="store_true", help="the whole of scene2 on rs16 (~4600 scans)")
    p.add_argument(
        "--seed", type=int, help="simulator seed (default 1; --long: 0, the sequence of Table 1)"
    )
    p.add_argument(
        "--methods", help="comma-separated (default none,icp,fn,kiss-icp; --long: none,kiss-icp)"
    )
    p.add_argument("--threads", type=int, help="threads per method (default: all cores)")
    p.add_argument("--work", default=str(ROOT / "build" / "bench-pipeline"))
    p.add_argument("--markdown", help="append the table to this Markdown file")
    args = p.parse_args()
    if args.seed is None:
        args.seed = 0 if args.long else 1
    methods = (args.methods or ("none,kiss-icp" if args.long else "none,icp,fn,kiss-icp")).split(
        ","
    )
    if "kiss-icp" in methods:
        ensure_kiss_icp()
    frames = args.frames if args.frames or args.long else 600
    label = ("long" if args.long else "") + (f"f{frames}" if frames else "")
    work = Path(args.work) / f"{label}-s{args.seed}"
    rows = []
    specs = sequence_specs(frames, args.long)
    for name, data in make_sequences(work, specs, args.seed).items():
        rows += bench(name, data, methods, work, args.threads)
    text = table(rows)
    verdicts = goals(rows, args.long)
    print(text)
    print("\n".join(verdicts))
    if args.markdown:
        stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
        machine = (
            f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"load average at the end {load}"
        )
        scans = f"{frames} scans" if frames else "scene2 in full"
        with open(args.markdown, "a") as f:
            f.write(f"\n## Pipeline ({stamp}, {machine}, {scans})\n\n{text}\n\n")
            f.writelines(f"- {v}\n" for v in verdicts)
    return 0


if __name__ == "__main__":
    sys.exit(main())
