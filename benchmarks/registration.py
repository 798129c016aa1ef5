"""Registration benchmark: legofn against small_gicp, Open3D and PCL on the same pairs.

    .venv/bin/python benchmarks/registration.py [--repeats 3] [--markdown]
    .venv/bin/python benchmarks/registration.py --repeats 1 --pairs kitti00 --threads 1  # quick
    .venv/bin/python benchmarks/registration.py --sweep 0 1 2  # 27 pairs, accuracy summary

Every method gets the same raw clouds, the same 0.25 m downsampling (timed: each call starts
from raw points), the same 1 m correspondence gate, 64 iterations at most, the same
convergence thresholds and 20 neighbours for covariances, and a start perturbed by 0.5 m and
5 degrees. Errors are the mean over 8 voxel-grid phases (--phases; both clouds shifted by
the same fraction of a voxel), the time the median of --repeats unshifted runs. Each thread
count runs in its own process with OMP_NUM_THREADS set, so libraries that only read it (Open3D)
use the same count. Installs its peers itself: small_gicp and open3d
with pip into this interpreter (every installed package held at its version, then `pip check`),
PCL with apt (libpcl-dev) plus the small program in benchmarks/pcl, built into build/bench-pcl.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from registration_peers import (  # beside this script, which Python puts on sys.path
    PCL_BUILD,
    VOXEL_M,
    Runner,
    ensure_pcl_bench,
    ensure_python_peers,
    legofn_runner,
    open3d_runner,
    pcl_runner,
    small_gicp_runner,
)
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / ".." / "shared" / "data"

Pair = tuple[np.ndarray, np.ndarray, np.ndarray]  # source, target, T_target_source


def kitti_pairs() -> dict[str, Pair]:
    kitti = DATA / "kitti00-scancontext"
    calib = dict(line.split(":", 1) for line in (kitti / "calib.txt").read_text().splitlines())
    Tr = np.vstack([np.array(calib["Tr"].split(), dtype=float).reshape(3, 4), [0, 0, 0, 1]])
    gt = np.loadtxt(DATA / "kitti-odometry-gt-poses" / "00.txt")

    def lidar_pose(frame: int) -> np.ndarray:
        P = np.vstack([gt[frame].reshape(3, 4), [0, 0, 0, 1]])
        return np.linalg.inv(Tr) @ P @ Tr

    def scan(frame: int) -> np.ndarray:
        raw = np.fromfile(kitti / f"{frame:06d}.bin", dtype=np.float32).reshape(-1, 4)
        return raw[:, :3].astype(np.float64)

    return {
        f"kitti00 {a}-{b}": (scan(b), scan(a), np.linalg.inv(lidar_pose(a)) @ lidar_pose(b))
        for a, b in ((94, 95), (198, 199))
    }


def av2_pair() -> dict[str, Pair]:
    from legofn.datasets import open_dataset

    ds = open_dataset(DATA / "av2-lidar-pair")  # ground truth: T_ego0_ego
    return {"av2": (ds[1].points, ds[0].points, ds.gt_poses[1])}


def sim_pairs(max_pairs: int = 2, seed: int = 0) -> dict[str, Pair]:
    """Orchard loop pairs from legofn.sim: two scans of the same place >= 30 s apart (the
    simulator's revisits, evenly spaced), de-skewed (no motion distortion) so that the ground
    truth is exact."""
    try:
        from legofn.sim import simulate
    except ImportError:
        print("legofn.sim not available: orchard pairs skipped", file=sys.stderr)
        return {}
    seq = simulate("demo", sensor="rs16", seed=seed, stride=5, motion_distortion=False)
    pairs = {}
    step = max(1, len(seq.revisits) // max_pairs)
    tag = "" if seed == 0 else f" s{seed}"
    for i, j in seq.revisits[::step][:max_pairs]:
        T = np.linalg.inv(seq.poses[i]) @ seq.poses[j]
        src, tgt = (seq.scans[k][:, :3].astype(np.float64) for k in (j, i))
        gap_s = seq.times[j] - seq.times[i]
        pairs[f"orchard{tag} {i}-{j} ({gap_s:.0f} s)"] = (src, tgt, T)
    return pairs


def sweep(seeds: list[int], per_seed: int, repeats: int) -> str:
    """Accuracy and CPU time on many pairs, 1 thread: KITTI, av2 and per_seed orchard revisit
    pairs of each simulator seed, against small_gicp's GICP on the same pair and start. CPU time
    (process time, best of repeats) is less disturbed by a shared machine than wall time."""
    pairs = {**kitti_pairs(), **av2_pair()}
    for seed in seeds:
        pairs |= sim_pairs(per_seed, seed)
    methods: dict[str, Runner] = {"small_gicp GICP": small_gicp_runner("GICP", 1)}
    for m in ("gicp", "faster_gicp", "ndt", "fn"):
        methods[f"legofn {m}"] = legofn_runner(m, 1)
    methods["legofn fn, no polish"] = legofn_runner("fn", 1, gicp_polish=False)
    err = {m: [] for m in methods}
    cpu = {m: [] for m in methods}
    for index, (src, tgt, T_true) in enumerate(pairs.values()):
        init = perturbed(T_true, seed=index)
        for name, run in methods.items():
            best = np.inf
            for _ in range(repeats):
                start = time.process_time()
                T = run(src, tgt, init)
                best = min(best, time.process_time() - start)
            err[name].append(100 * errors(T, T_true)[0])
            cpu[name].append(best)
    base_e, base_t = np.array(err["small_gicp GICP"]), np.array(cpu["small_gicp GICP"])
    lines = [f"sweep: {len(pairs)} pairs (KITTI, av2, orchard seeds {seeds}), 1 thread",
             "method                 t err cm median/mean  worse/better than small_gicp by"
             " > 0.1 cm   CPU time x small_gicp median/max"]  # fmt: skip
    for name in methods:
        e, ratio = np.array(err[name]), np.array(cpu[name]) / base_t
        lines.append(
            f"  {name:<21} {np.median(e):5.2f} / {e.mean():5.2f}   "
            f"{int((e > base_e + 0.1).sum()):2d} / {int((e < base_e - 0.1).sum()):2d}"
            f"                          {np.median(ratio):.2f} / {ratio.max():.2f}"
        )
    return "\n".join(lines)


def perturbed(T: np.ndarray, seed: int, meters: float = 0.5, degrees: float = 5.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axis, direction = rng.normal(size=3), rng.normal(size=3)
    E = np.eye(4)
    E[:3, :3] = Rotation.from_rotvec(np.radians(degrees) * axis / np.linalg.norm(axis)).as_matrix()
    E[:3, 3] = meters * direction / np.linalg.norm(direction)
    return T @ E


def errors(T: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    D = np.linalg.inv(T_true) @ T
    return float(np.linalg.norm(D[:3, 3])), float(
        np.degrees(np.linalg.norm(Rotation.from_matrix(D[:3, :3]).as_rotvec()))
    )


def grid_phase_offsets(phases: int) -> list[np.ndarray]:
    """Shifts of both clouds by fractions of a voxel along a skew diagonal. Which points share a
    0.25 m voxel depends on where the grid's origin falls; on a weakly constrained pair that
    alone moved every library's result by 0.4-8 cm, so errors are averaged over grid phases
    (the same for every method) rather than read off one lucky or unlucky origin. 8, not 4: on
    orchard 0-89 single phases range 2.5-9.8 cm (small_gicp) and 2.5-8.2 cm (ours), and the
    4-phase means (3.8 vs 4.4 cm) ranked the two the other way round from 8 (4.8 vs 4.5) and
    16 phases (4.9 vs 4.7)."""
    direction = np.array([1.0, 0.618, 0.382])
    return [VOXEL_M * (k / phases) * direction for k in range(phases)]


def measure(threads: int, repeats: int, only: str | None, phases: int) -> list[dict]:
    """Runs in a child process with OMP_NUM_THREADS = threads; returns one row per run."""
    pairs = {**kitti_pairs(), **av2_pair(), **sim_pairs()}
    # Each pair's start perturbation is seeded by its place in the full list, --pairs or not.
    seeds = {name: index for index, name in enumerate(pairs)}
    if only:
        pairs = {name: pair for name, pair in pairs.items() if only in name}
    runners: dict[str, Callable] = {
        f"legofn {m}": legofn_runner(m, threads) for m in ("gicp", "faster_gicp", "ndt", "fn")
    }
    runners |= {f"small_gicp {k}": small_gicp_runner(k, threads) for k in ("GICP", "VGICP")}
    runners |= {"open3d GICP": open3d_runner("GICP"), "open3d point2plane": open3d_runner("P2L")}
    exe = PCL_BUILD / "pcl_bench"
    tmp = Path(tempfile.mkdtemp())
    if exe.exists() and threads == 1:  # PCL's NDT and GICP are single-threaded
        runners |= {f"pcl {k.upper()}": pcl_runner(exe, k, tmp) for k in ("ndt", "gicp")}
    rows = []
    for pair, (src, tgt, T_true) in pairs.items():
        init = perturbed(T_true, seed=seeds[pair])
        for name, runner in runners.items():
            times, T = [], np.eye(4)
            for _ in range(1 if name.startswith("pcl") else repeats):  # PCL takes seconds
                start = time.perf_counter()
                out = runner(src, tgt, init)
                elapsed = time.perf_counter() - start
                T, elapsed = out if isinstance(out, tuple) else (out, elapsed)
                times.append(elapsed)
            phase_errors = [errors(T, T_true)]
            for offset in grid_phase_offsets(phases)[1:]:
                S = np.eye(4)
                S[:3, 3] = offset
                S_inv = np.linalg.inv(S)
                out = runner(src + offset, tgt + offset, S @ init @ S_inv)
                T_shifted = out[0] if isinstance(out, tuple) else out
                phase_errors.append(errors(S_inv @ T_shifted @ S, T_true))
            t_err, r_err = np.mean(phase_errors, axis=0)
            rows.append({"pair": pair, "method": name, "threads": threads,
                         "time_ms": 1000 * float(np.median(times)),
                         "t_err_cm": 100 * t_err, "r_err_deg": r_err,
                         "t_err_cm_phase0": 100 * phase_errors[0][0]})  # fmt: skip
    shutil.rmtree(tmp)
    return rows


def table(rows: list[dict], markdown: bool) -> str:
    base = {
        (r["pair"], r["threads"]): r["time_ms"] for r in rows if r["method"] == "small_gicp GICP"
    }
    head = ["pair", "threads", "method", "time ms", "x small_gicp", "t err cm", "r err deg"]
    lines = []
    for r in rows:
        ratio = r["time_ms"] / base[(r["pair"], r["threads"])]
        lines.append([r["pair"], str(r["threads"]), r["method"], f"{r['time_ms']:.1f}",
                      f"{ratio:.2f}", f"{r['t_err_cm']:.2f}", f"{r['r_err_deg']:.3f}"])  # fmt: skip
    if markdown:
        out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        return "\n".join(out + ["| " + " | ".join(line) + " |" for line in lines])
    widths = [max(len(x) for x in col) for col in zip(head, *lines, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join(fmt.format(*line) for line in [head, *lines])


def goal_check(rows: list[dict]) -> str:
    """The speed goal, per pair and thread count: our gicp and fn each take no more time than
    small_gicp's GICP, at equal or better error. "equal" allows 0.1 cm and 0.005 degrees."""
    by_key = {(r["pair"], r["threads"], r["method"]): r for r in rows}
    lines = ["goal: legofn gicp and fn take <= small_gicp GICP's time, at equal or better error"]
    for (pair, threads, method), r in by_key.items():
        if method not in ("legofn gicp", "legofn fn"):
            continue
        base = by_key[(pair, threads, "small_gicp GICP")]
        ratio = r["time_ms"] / base["time_ms"]
        t_ok = r["t_err_cm"] <= base["t_err_cm"] + 0.1
        r_ok = r["r_err_deg"] <= base["r_err_deg"] + 0.005
        lines.append(
            f"  {pair:<22} {threads} thr  {method:<12} time x{ratio:.2f} "
            f"({'met' if ratio <= 1.0 else 'NOT met'}), "
            f"t {r['t_err_cm']:.2f} vs {base['t_err_cm']:.2f} cm ({'ok' if t_ok else 'worse'}), "
            f"r {r['r_err_deg']:.3f} vs {base['r_err_deg']:.3f} deg ({'ok' if r_ok else 'worse'})"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    parser.add_argument("--pairs", help="only the pairs whose name contains this (e.g. kitti00)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="thread counts")
    parser.add_argument(
        "--phases", type=int, default=8,
        help="errors are the mean over this many voxel-grid phases (1: the unshifted clouds only)",
    )  # fmt: skip
    parser.add_argument(
        "--sweep", type=int, nargs="*", metavar="SEED",
        help="instead: accuracy and CPU time on KITTI, av2 and 8 orchard pairs per seed "
        "(default seeds 0 1 2), 1 thread, summarised against small_gicp's GICP",
    )  # fmt: skip
    parser.add_argument("--child-threads", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sweep is not None:
        ensure_python_peers()
        os.environ["OMP_NUM_THREADS"] = "1"
        print(sweep(args.sweep or [0, 1, 2], 8, args.repeats))
        return
    if args.child_threads:
        print(json.dumps(measure(args.child_threads, args.repeats, args.pairs, args.phases)))
        return
    ensure_python_peers()
    if ensure_pcl_bench() is None:
        print("PCL rows skipped", file=sys.stderr)
    rows = []
    for threads in args.threads:
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        cmd = [sys.executable, __file__, "--child-threads", str(threads), "--repeats"]
        cmd += [str(args.repeats), "--phases", str(args.phases)]
        cmd += ["--pairs", args.pairs] if args.pairs else []
        out = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if out.returncode != 0:
            sys.exit(out.stderr)
        rows += json.loads(out.stdout.strip().splitlines()[-1])
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    cpu = platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = [x for x in cpuinfo.read_text().splitlines() if x.startswith("model name")]
        cpu = names[0].split(":", 1)[1].strip() if names else cpu
    load = (
        " ".join(Path("/proc/loadavg").read_text().split()[:3])
        if Path("/proc/loadavg").exists()
        else "?"
    )
    print(f"# {platform.node()} {cpu}, {os.cpu_count()} cpus, {when}, load average {load}")
    print(f"errors: mean over {args.phases} voxel-grid phases; times: unshifted clouds")
    print(table(rows, args.markdown))
    print()
    print(goal_check(rows))


if __name__ == "__main__":
    main()
