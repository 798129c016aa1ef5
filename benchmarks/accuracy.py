"""Accuracy against the strongest odometry: fn, none, KISS-ICP and KISS-SLAM on the same simulated
orchards, in one run, with the goals checked per sequence.

For each scene x realism (the simulator's realistic default and --ideal) x sensor x seed, the
sequence is simulated once into --work and `legofn compare` runs every method on it (each in its
own process, peers with their defaults). The table gives ATE RMSE, the Sim(3) scale and the
length error per 100 m; the goals (one PASS/FAIL line each, per sequence):

- Sim(3) scale of fn within 0.1 % of 1;
- fn's ATE at most 0.8x KISS-ICP's, and below KISS-SLAM's;
- fn's ATE at most 0.67x none's where the scene has several loops (scene2, scene3).

    .venv/bin/python benchmarks/accuracy.py                          # cut-down scenes, rs16
    .venv/bin/python benchmarks/accuracy.py --full                   # every scene, realism,
                                                                     # rs16/vlp16/hdl64, 3 seeds
    .venv/bin/python benchmarks/accuracy.py --scenes scene1-short --sensors rs16 --seeds 0
    .venv/bin/python benchmarks/accuracy.py --markdown docs/results.md

KISS-ICP and KISS-SLAM come from PyPI (kiss-icp, kiss-slam) and are installed into the venv
when missing; a peer that cannot run is a row with its reason, never a silent pass. KISS-SLAM's
Open3D needs libusb (Debian: `apt-get install libusb-1.0-0`).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SEVERAL_LOOPS = ("scene2", "scene3")  # the paper's several-loop scenes
FULL_SCENES = "scene1,scene2,scene3,farm"
SHORT_SCENES = "scene1-short,scene3-short"
PEERS = {"kiss-icp": "kiss_icp", "kiss-slam": "kiss_slam"}


def ensure_peers() -> None:
    for package, module in PEERS.items():
        if importlib.util.find_spec(module) is None:
            subprocess.run([sys.executable, "-m", "pip", "install", "-q", package], check=False)


def simulate(work: Path, scene: str, sensor: str, seed: int, ideal: bool, frames: int | None):
    from legofn.sim import simulate, write_kitti

    name = f"{scene}-{sensor}-{'ideal' if ideal else 'real'}-s{seed}" + (
        f"-n{frames}" if frames else ""
    )
    folder = work / name
    if not (folder / "poses.txt").exists():
        t0 = time.perf_counter()
        seq = simulate(
            scene, sensor=sensor, seed=seed, frames=frames, realism="ideal" if ideal else "default"
        )
        write_kitti(seq, folder)
        print(f"simulated {name}: {len(seq.scans)} scans in {time.perf_counter() - t0:.0f} s")
    return name, folder


def compare(folder: Path, out: Path, methods: list[str], sensor: str) -> dict[str, dict]:
    """`legofn compare` on one sequence; its table.csv rows by method."""
    cmd = [sys.executable, "-m", "legofn", "compare", str(folder), "--methods", ",".join(methods)]
    cmd += ["--out", str(out), "--", "--sensor", sensor, "--no-report"]
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
    table = out / "table.csv"
    if not table.is_file():
        return {}
    with table.open() as f:
        return {row["method"]: row for row in csv.DictReader(f)}


def number(row: dict | None, key: str) -> float | None:
    try:
        return float(row[key]) if row and row.get(key) not in (None, "") else None
    except ValueError:
        return None


def goals(name: str, scene: str, rows: dict[str, dict]) -> list[str]:
    fn, none = rows.get("fn"), rows.get("none")
    icp, slam = rows.get("kiss-icp"), rows.get("kiss-slam")
    out = []

    def check(ok: bool | None, text: str) -> None:
        out.append(f"{'PASS' if ok else 'FAIL' if ok is not None else 'N/A '}  {name}: {text}")

    scale = number(fn, "scale")
    check(None if scale is None else abs(scale - 1.0) <= 1e-3, f"fn Sim(3) scale {scale}")
    a_fn, a_icp = number(fn, "rmse_m"), number(icp, "rmse_m")
    ratio = a_fn / a_icp if a_fn is not None and a_icp else None
    check(None if ratio is None else ratio <= 0.8, f"fn ATE / KISS-ICP's = {ratio}")
    a_slam = number(slam, "rmse_m")
    beats = None if a_fn is None or a_slam is None else a_fn < a_slam
    check(beats, f"fn {a_fn} < KISS-SLAM {a_slam}")
    if scene.split("-")[0] in SEVERAL_LOOPS:
        a_none = number(none, "rmse_m")
        r = a_fn / a_none if a_fn is not None and a_none else None
        check(None if r is None else r <= 0.67, f"fn ATE / none's = {r}")
    return out


def markdown(results: list[tuple[str, dict[str, dict]]], methods: list[str]) -> str:
    head = "| sequence | " + " | ".join(f"{m} ATE (m) / scale" for m in methods) + " |"
    lines = [head, "|---" * (len(methods) + 1) + "|"]
    for name, rows in results:
        cells = []
        for m in methods:
            a, s = number(rows.get(m), "rmse_m"), number(rows.get(m), "scale")
            status = (rows.get(m) or {}).get("status", "missing")
            cells.append(f"{a:.3f} / {s:.4f}" if a is not None and s is not None else status)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--full", action="store_true", help="every scene, realism, sensor, 3 seeds")
    p.add_argument("--scenes", help=f"comma-separated (default {SHORT_SCENES})")
    p.add_argument("--sensors", help="comma-separated (default rs16; --full: rs16,vlp16,hdl64)")
    p.add_argument("--seeds", help="comma-separated (default 0; --full: 0,1,2)")
    p.add_argument("--realism", default=None, help="real,ideal (default real; --full: both)")
    p.add_argument("--frames", type=int, help="keep the first N scans of each sequence")
    p.add_argument("--methods", default="fn,none,kiss-icp,kiss-slam")
    p.add_argument("--work", default=str(ROOT / "build" / "bench-accuracy"))
    p.add_argument("--markdown", help="append the table and goals to this Markdown file")
    a = p.parse_args()
    scenes = (a.scenes or (FULL_SCENES if a.full else SHORT_SCENES)).split(",")
    sensors = (a.sensors or ("rs16,vlp16,hdl64" if a.full else "rs16")).split(",")
    seeds = [int(s) for s in (a.seeds or ("0,1,2" if a.full else "0")).split(",")]
    realisms = (a.realism or ("real,ideal" if a.full else "real")).split(",")
    methods = a.methods.split(",")
    if any(m in PEERS for m in methods):
        ensure_peers()
    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)

    results, lines = [], []
    for scene in scenes:
        for sensor in sensors:
            for realism in realisms:
                for seed in seeds:
                    name, folder = simulate(work, scene, sensor, seed, realism == "ideal", a.frames)
                    rows = compare(folder, work / "runs" / name, methods, sensor)
                    results.append((name, rows))
                    lines += goals(name, scene, rows)
                    print(markdown(results[-1:], methods).splitlines()[-1], flush=True)
    table = markdown(results, methods)
    print("\n" + table + "\n\n" + "\n".join(lines))
    if a.markdown:
        stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        with open(a.markdown, "a") as f:
            title = f"Accuracy against KISS-ICP and KISS-SLAM ({stamp}, {platform.node()})"
            f.write(f"\n### {title}\n\n")
            f.write(table + "\n\n```\n" + "\n".join(lines) + "\n```\n")
    return 0 if all(not line.startswith("FAIL") for line in lines) else 1


if __name__ == "__main__":
    sys.exit(main())
