"""`legofn eval`: ATE, RPE, drift and path length of an estimated trajectory."""

from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path

from legofn.commands import add_command
from legofn.errors import InputError
from legofn.eval import ALIGNMENTS, FORMATS, evaluate, load_run_estimate, load_trajectory
from legofn.eval.associate import DEFAULT_MAX_DIFF_S


def add_parser(sub) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "eval",
        "accuracy of a trajectory against ground truth (ATE, RPE, drift)",
        "legofn eval --gt 00.txt --est runs/00/poses_kitti.txt --align se3",
        description=textwrap.fill(
            "ATE after alignment (RMSE, mean, median, STD as the paper's eq. 11, max), "
            "the Sim(3) scale and the length error per 100 m of path, "
            "RPE over 1/10/100 m, KITTI-style drift and path length. Poses are matched by "
            "timestamp when both files have them (TUM, GNSS), else by index (KITTI).",
            88,
        ),
    )
    p.add_argument(
        "--gt", required=True, help="ground truth: KITTI, TUM, GNSS positions or NavSatFix bag"
    )
    p.add_argument("--est", required=True, help="estimated trajectory (KITTI, TUM or run folder)")
    p.add_argument("--format", choices=FORMATS, help="format of both files (default: by content)")
    p.add_argument("--gt-format", choices=FORMATS, help="format of the ground truth only")
    p.add_argument("--align", choices=ALIGNMENTS, default="se3", help="alignment (default se3)")
    p.add_argument(
        "--max-diff",
        type=float,
        default=DEFAULT_MAX_DIFF_S,
        metavar="S",
        help=f"largest stamp difference of a matched pair (default {DEFAULT_MAX_DIFF_S} s)",
    )
    p.add_argument(
        "--positions-only", action="store_true", help="ignore ground-truth orientations (GNSS)"
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    return p


def main(args: argparse.Namespace) -> int:
    gt = load_trajectory(args.gt, args.gt_format or args.format, args.positions_only)
    run_folder = Path(args.est).is_dir()
    if run_folder:  # LiDAR poses of `legofn run`: the ground truth may be another body's
        est = load_run_estimate(args.est, stamped=gt.stamps_s is not None)
    else:
        est = load_trajectory(args.est, args.format)
    try:
        summary = evaluate(gt, est, args.align, args.max_diff, body_frames=run_folder).summary
    except InputError as e:
        if e.path is not None:
            raise
        raise InputError(args.est, e.problem) from None  # the estimate does not fit the gt
    summary.update(gt_path=str(args.gt), est_path=str(args.est))
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


def format_summary(s: dict) -> str:
    """Human-readable report of an evaluation summary."""
    a = s["ate"]
    lines = [
        f"matched poses  {s['poses_matched']} (ground truth {s['poses_gt']}, "
        f"estimate {s['poses_est']}), alignment {s['align']}"
        + (f" (scale {s['scale']:.4f})" if s["align"] == "sim3" else ""),
        f"path length    estimate {s['path_length_m']:.3f} m, "
        f"ground truth {s['gt_path_length_m']:.3f} m",
        f"ATE (m)        rmse {a['rmse']:.4f}  mean {a['mean']:.4f}  median {a['median']:.4f}  "
        f"std {a['std']:.4f}  max {a['max']:.4f}",
        format_scale(s),
    ]
    for key, r in s["rpe"].items():
        if r is None:
            lines.append(f"RPE {key:<10} trajectory shorter than {key}")
            continue
        t = r["trans_m"]
        text = f"RPE {key:<10} trans rmse {t['rmse']:.4f} m  mean {t['mean']:.4f} m"
        if r["rot_deg"] is not None:
            text += f"  rot rmse {r['rot_deg']['rmse']:.4f} deg"
        lines.append(text + f"  ({r['pairs']} pairs)")
    d = s["drift"]
    if d is None:
        lines.append("drift          trajectory shorter than 100 m")
    else:
        rot = d["r_err_deg_per_100m"]
        lines.append(
            f"drift          {d['t_err_pct']:.3f} %"
            + ("" if rot is None else f"  {rot:.4f} deg/100 m")
            + f"  ({d['segments']} segments of {d['lengths_m'][0]:g}-{d['lengths_m'][-1]:g} m)"
        )
    return "\n".join(lines)


def format_scale(s: dict) -> str:
    """The scale line: Sim(3) scale of the estimate onto the ground truth (above 1: the
    estimate is too small) and the signed path length error (one matched pose per metre)."""
    parts = []
    if s.get("sim3_scale") is not None:
        parts.append(
            f"Sim(3) scale {s['sim3_scale']:.5f} (ATE rmse after it {s['sim3_ate_rmse_m']:.4f} m)"
        )
    if s.get("length_error_m_per_100m") is not None:
        parts.append(
            f"length error {s['length_error_m_per_100m']:+.3f} m per 100 m "
            f"({s['length_est_m']:.3f} m for {s['length_gt_m']:.3f} m of ground truth, "
            f"a matched pose every {s['length_step_m']:g} m)"
        )
    return "scale          " + ("  ".join(parts) if parts else "undefined (no motion)")
