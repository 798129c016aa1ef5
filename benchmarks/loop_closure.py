"""Loop-closure benchmark: the paper's Table 1 on full-length simulated orchard scenes.

For each scene (scene1: one loop; scene3, scene2: several loops; farm: 1.4 km between the two
visits of its loops) the same rs16 sequence is run with `legofn run --loop none|icp|fn` (and
KISS-ICP when installed), and the table gives path length, time, CPU occupancy, ATE RMSE and
STD (paper eq. 10-11), the loops accepted and how many of them are false, and the RMSE
reduction of fn against icp next to the paper's reductions against LeGO-LOAM.

A loop is false when its constraint is wrong: after optimisation its two scans' relative pose
is off the ground truth's by more than --false-loop-m (a wrong constraint is what the pose graph
enforces). Loops between overlapping places one tree row apart carry a true constraint and are
not false; the simulator's revisits (within 3 m) are a subset of the true loops. The loop pose
error is the accepted constraints' own accuracy (registered T_match_query from loops_poses.csv
against the ground truth; per loop: benchmarks/loop_errors.py).

    .venv/bin/python benchmarks/loop_closure.py --scenes scene1,scene2,scene3,farm
    .venv/bin/python benchmarks/loop_closure.py --scenes farm --markdown docs/results.md
    .venv/bin/python benchmarks/loop_closure.py --scenes demo --stride 3 --methods none,fn

--stride / --frames cut the sequences down (for checking the script, not for the table).

Sequences are simulated once into --work and reused; each method runs in its own process.
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The paper's RMSE reductions of LeGO-LOAM-FN against LeGO-LOAM, per kind of scene.
PAPER_REDUCTION = {"scene1": "24 % (one loop)", "scene2": "36 % (several loops)"}
PAPER_REDUCTION.update({"scene3": "67 % (several loops, jittery motion)", "farm": "-"})


def _benchmark(name: str):
    """Another script of benchmarks/ as a module: pipeline.py for its per-process measurement
    (wall, CPU, peak RSS), loop_errors.py for the loops' pose errors."""
    spec = importlib.util.spec_from_file_location(
        f"bench_{name}", ROOT / "benchmarks" / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def simulate_scene(
    work: Path, scene: str, seed: int, stride: int = 1, frames: int | None = None
) -> Path:
    from legofn.sim import simulate, write_kitti

    cut = "" if stride == 1 and frames is None else f"-k{stride}-n{frames or 'all'}"
    folder = work / f"{scene}-s{seed}{cut}"
    if not (folder / "poses.txt").exists():
        t0 = time.perf_counter()
        seq = simulate(scene, sensor="rs16", seed=seed, stride=stride, frames=frames)
        write_kitti(seq, folder)
        print(f"simulated {scene}: {len(seq.scans)} scans in {time.perf_counter() - t0:.0f} s")
    return folder


def _poses(path: Path) -> np.ndarray:
    rows = np.loadtxt(path).reshape(-1, 3, 4)
    out = np.tile(np.eye(4), (len(rows), 1, 1))
    out[:, :3, :] = rows
    return out


def loop_counts(run_dir: Path, gt: np.ndarray, false_loop_m: float) -> tuple[int, int]:
    """(accepted, false accepted) from loops.csv: a loop is false when its two scans' relative
    pose in the run's (optimised) trajectory is off the ground truth's by over false_loop_m."""
    path = run_dir / "loops.csv"
    if not path.exists():
        return 0, 0
    with path.open() as f:
        accepted = [r for r in csv.DictReader(f) if r["accepted"] == "1"]
    est = _poses(run_dir / "poses_kitti.txt")
    false = 0
    for r in accepted:
        q, m = int(r["query"]), int(r["match"])
        rel_gt = np.linalg.inv(gt[m]) @ gt[q]
        rel_est = np.linalg.inv(est[m]) @ est[q]
        false += np.linalg.norm(rel_gt[:3, 3] - rel_est[:3, 3]) > false_loop_m
    return len(accepted), int(false)


def loop_pose_error_m(run_dir: Path, gt: np.ndarray) -> float | None:
    """Median translation error of the accepted loops' registered T_match_query against the
    ground truth (loops_poses.csv, benchmarks/loop_errors.py): the constraints' own accuracy."""
    if not (run_dir / "loops_poses.csv").exists():
        return None
    errors = [r["reg_m"] for r in _benchmark("loop_errors").loop_errors(run_dir, gt)]
    return float(np.median(errors)) if errors else None


def loop_times_ms(run_dir: Path) -> tuple[float, float] | None:
    """(median, max) registration time per loop candidate, from loops.csv."""
    path = run_dir / "loops.csv"
    if not path.exists():
        return None
    with path.open() as f:
        times = [float(r["time_ms"]) for r in csv.DictReader(f)]
    return (float(np.median(times)), max(times)) if times else None


def bench_scene(scene: str, data: Path, methods: list[str], work: Path, args) -> list[dict]:
    from legofn.eval import evaluate_run

    pb = _benchmark("pipeline")
    gt = _poses(data / "poses.txt")
    positions = gt[:, :3, 3]
    path_m = float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())
    rows = []
    for method in methods:
        cmd = pb.command(method, data, work / "runs" / data.name / method, "rs16")
        label = method
        if method not in ("none", "kiss-icp") and args.candidates != "distance":
            cmd += ["--loop-candidates", args.candidates]
            label = f"{method} ({args.candidates})"
        out = work / "runs" / data.name / label.replace(" (", "-").rstrip(")")
        cmd[cmd.index("--out") + 1] = str(out)
        m = pb.measure(cmd, None)
        row = {"scene": scene, "method": label, "loop": method, "scans": len(gt), "path_m": path_m}
        row.update(m)
        if m["ok"]:
            ate = evaluate_run(out, data / "poses.txt")
            row["ate_rmse_m"], row["ate_std_m"] = ate["rmse"], ate["std"]
            row["loops"], row["false_loops"] = loop_counts(out, gt, args.false_loop_m)
            row["loop_ms"] = loop_times_ms(out)
            row["loop_pose_err_m"] = loop_pose_error_m(out, gt)
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def _reduction(group: dict[str, dict], better: str, base: str) -> str:
    a, b = group.get(better), group.get(base)
    if not (a and b and a["ok"] and b["ok"]):
        return "-"
    return f"{100.0 * (1.0 - a['ate_rmse_m'] / b['ate_rmse_m']):+.0f} %".replace("+", "")


def _ms(times: tuple[float, float] | None) -> str:
    return "-" if not times else f"{times[0]:.0f}, {times[1]:.0f}"


def _err(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def table(rows: list[dict]) -> str:
    head = (
        "| scene | method | scans | path (m) | time (s) | CPU % | ATE RMSE (m) | STD (m) "
        "| loops accepted (false) | loop pose error (median m) "
        "| loop reg. ms/candidate (median, max) |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        if not r["ok"]:
            lines.append(f"| {r['scene']} | {r['method']} | failed: {' '.join(r['error'])} |")
            continue
        lines.append(
            f"| {r['scene']} | {r['method']} | {r['scans']} | {r['path_m']:.0f} | "
            f"{r['wall_s']:.0f} | {r['cpu_percent']:.0f} | {r['ate_rmse_m']:.3f} | "
            f"{r['ate_std_m']:.3f} | {r['loops']} ({r['false_loops']}) | "
            f"{_err(r.get('loop_pose_err_m'))} | {_ms(r.get('loop_ms'))} |"
        )
    lines += ["", "| scene | RMSE reduction fn vs icp | fn vs none | paper (vs LeGO-LOAM) |"]
    lines.append("|---|---|---|---|")
    for scene in dict.fromkeys(r["scene"] for r in rows):
        group = {r["loop"]: r for r in rows if r["scene"] == scene}
        lines.append(
            f"| {scene} | {_reduction(group, 'fn', 'icp')} | {_reduction(group, 'fn', 'none')} "
            f"| {PAPER_REDUCTION.get(scene, '-')} |"
        )
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--scenes", default="scene1,scene2,scene3,farm")
    p.add_argument("--methods", default="none,icp,fn,kiss-icp")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--false-loop-m", type=float, default=0.5)
    p.add_argument(
        "--candidates",
        default="distance",
        choices=("distance", "descriptor", "both"),
        help="loop candidates of icp/fn (--loop-candidates); the farm's revisits come after a "
        "turn odometry cannot see, beyond any radius: both",
    )
    p.add_argument("--stride", type=int, default=1, help="every k-th sweep (short checks)")
    p.add_argument("--frames", type=int, default=None, help="first n sweeps (short checks)")
    p.add_argument("--work", default=str(ROOT / "build" / "bench-loops"))
    p.add_argument("--markdown", help="append the table to this Markdown file")
    args = p.parse_args()
    methods = args.methods.split(",")
    if "kiss-icp" in methods and importlib.util.find_spec("kiss_icp") is None:
        print("kiss-icp not installed: skipping it (pip install kiss-icp)")
        methods.remove("kiss-icp")
    work = Path(args.work)
    rows = []
    for scene in args.scenes.split(","):
        data = simulate_scene(work, scene, args.seed, args.stride, args.frames)
        rows += bench_scene(scene, data, methods, work, args)
    text = table(rows)
    print(text)
    if args.markdown:
        stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        machine = f"{platform.processor() or platform.machine()}, {platform.system()}, 2 cores"
        with open(args.markdown, "a") as f:
            f.write(f"\n### Loop closure, seed {args.seed} ({stamp}; {machine})\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
