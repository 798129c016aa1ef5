"""Assembles a run's report from its folder."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from legofn.errors import InputError
from legofn.eval.files import load_trajectory
from legofn.eval.run import evaluate_run_full
from legofn.report import html, plots
from legofn.report.rundata import RunData, read_run

SUMMARY_ROWS = [
    ("method", "method (loop closure)"),
    ("frames", "scans"),
    ("path_length_m", "path length (m)"),
    ("wall_time_s", "time consumption (s)"),
    ("cpu_time_s", "CPU time (s)"),
    ("cpu_percent", "CPU occupancy (% of one core)"),
    ("scans_per_s", "scans per second"),
    ("peak_rss_mb", "peak memory (MB)"),
    ("loops_tried", "loop candidates"),
    ("loops_accepted", "loops accepted"),
    ("degenerate_scans", "degenerate scans"),
    ("heading_weak_scans", "scans with a weakly observed heading"),
]


def write_report(run_dir: str | Path, gt_path: str | Path | None = None) -> Path:
    """Writes report.html and trajectory/error/map/timing PNGs into run_dir; returns the page."""
    run_dir = Path(run_dir)
    run = read_run(run_dir)
    sections: list[tuple[str, str]] = [("Summary", _summary_table(run))]
    est_xy = run.trajectory.positions_m[:, :2]
    loops = run.accepted_loops()

    evaluation, gt_problem = None, None
    if gt_path is not None:
        try:
            evaluation = evaluate_run_full(run_dir, gt_path, run.summary.get("align", "se3"))
        except InputError as e:  # the report still shows what the run produced
            gt_problem = f"Ground truth not used: {e}"
    if evaluation is not None:
        S = evaluation.ate.alignment
        gt_xy = load_trajectory(gt_path).positions_m[:, :2]
        est_in_gt = S.apply(run.trajectory.positions_m)[:, :2]
        sections.append(("Accuracy", _accuracy_tables(evaluation.summary)))
        traj_png = _save(plots.trajectory_figure(est_in_gt, gt_xy, loops), run_dir, "trajectory")
        sections.append(
            ("Trajectory", html.figure(traj_png, "Estimate aligned to ground truth, from above"))
        )
        err_png = _save(plots.error_figure(evaluation), run_dir, "error")
        sections.append(("Error over distance", html.figure(err_png, "ATE per pose")))
    else:
        traj_png = _save(plots.trajectory_figure(est_xy, None, loops), run_dir, "trajectory")
        sections.append(("Trajectory", html.figure(traj_png, "Estimated trajectory from above")))
        sections.append(("Error over distance", html.note(gt_problem or "No ground truth given.")))

    sections.append(("Loops", _loop_section(run, traj_png)))
    sections.append(("Map", _map_section(run, est_xy)))
    if run.timing:
        timing_png = _save(plots.timing_figure(run.timing), run_dir, "timing")
        sections.append(("Timing", html.figure(timing_png, "Time per stage and per scan")))
    else:
        sections.append(("Timing", html.note("timing.csv is missing.")))

    method = run.summary.get("method", "?")
    subtitle = f"{run_dir.resolve()} · method: {method} · {len(run.trajectory)} poses"
    out = run_dir / "report.html"
    out.write_text(html.page("LeGO-LOAM-FN run report", subtitle, sections), encoding="utf-8")
    return out


def _save(fig, run_dir: Path, name: str) -> Path:
    path = run_dir / f"{name}.png"
    fig.savefig(path, bbox_inches="tight")  # keeps labels of unusually shaped maps
    plt.close(fig)
    return path


def _summary_table(run: RunData) -> str:
    rows = [
        [label, run.summary[key]] for key, label in SUMMARY_ROWS if run.summary.get(key) is not None
    ]
    if not rows:
        return html.note("summary.json is missing: only the trajectory is shown.")
    return html.table(["", "value"], rows)


def _accuracy_tables(s: dict) -> str:
    a = s["ate"]
    ate = html.table(
        ["ATE (m)", "RMSE", "mean", "median", "STD", "max", "poses"],
        [[s["align"], a["rmse"], a["mean"], a["median"], a["std"], a["max"], a["n"]]],
    )
    rows = []
    scale = html.table(
        ["Scale", "Sim(3) scale", "ATE RMSE after Sim(3) (m)", "length error (m per 100 m)",
         "path, 1 m steps (m)", "ground-truth path, 1 m steps (m)"],
        [["estimate onto ground truth", _fixed(s.get("sim3_scale"), "{:.5f}"),
          s.get("sim3_ate_rmse_m"), _fixed(s.get("length_error_m_per_100m"), "{:+.3f}"),
          s.get("length_est_m"), s.get("length_gt_m")]],
    )  # fmt: skip
    for key, r in s["rpe"].items():
        if r is None:
            rows.append([key, None, None, None, "too short"])
            continue
        rot = r["rot_deg"]["rmse"] if r["rot_deg"] else None
        rows.append([key, r["trans_m"]["rmse"], r["trans_m"]["mean"], rot, r["pairs"]])
    rpe = html.table(["RPE", "trans RMSE (m)", "trans mean (m)", "rot RMSE (deg)", "pairs"], rows)
    d = s["drift"]
    drift = (
        html.note("KITTI drift: trajectory shorter than 100 m.")
        if d is None
        else html.table(
            ["KITTI drift", "translation (%)", "rotation (deg/100 m)", "segments"],
            [[_lengths(d["lengths_m"]), d["t_err_pct"], d["r_err_deg_per_100m"], d["segments"]]],
        )
    )
    return ate + scale + rpe + drift


def _fixed(value: float | None, pattern: str) -> str | None:
    """A number with the digits it needs (a scale error of 0.3 % is in the fourth decimal)."""
    return None if value is None else pattern.format(value)


def _lengths(lengths_m: list[float]) -> str:
    lo, hi = min(lengths_m), max(lengths_m)
    return f"{lo:g} m segments" if lo == hi else f"{lo:g}-{hi:g} m segments"


def _loop_section(run: RunData, traj_png: Path) -> str:
    if not run.loops:
        return html.note("No loop candidates (loops.csv empty or missing).")
    accepted = run.accepted_rows()
    rows = [
        [r["query"], r["match"], r.get("method"), r.get("fitness"), r.get("inliers")]
        for r in accepted[:30]
    ]
    text = (
        f"<p>{len(accepted)} of {len(run.loops)} candidates accepted; accepted loops are the red "
        f"segments in {traj_png.name}.</p>"
    )
    return text + (
        html.table(["query", "match", "method", "fitness", "inliers"], rows) if rows else ""
    )


def _map_section(run: RunData, est_xy: np.ndarray) -> str:
    pcd = run.run_dir / "map.pcd"
    if not pcd.is_file():
        return html.note("map.pcd is missing.")
    from legofn.io import read_pcd

    fields = read_pcd(pcd)
    xyz = np.stack([fields["x"], fields["y"], fields["z"]], axis=1).astype(float)
    xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
    if len(xyz) == 0:
        return html.note("map.pcd has no points.")
    png = _save(plots.map_figure(xyz, est_xy), run.run_dir, "map")
    return html.figure(png, "Map from above: highest point per cell")
