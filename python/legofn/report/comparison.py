"""One HTML page for a `legofn compare` folder: Table 1 and every method's trajectory, error over
distance and loops side by side, one figure per kind with all methods in it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from legofn.errors import LegofnError
from legofn.eval.evaluate import Evaluation
from legofn.eval.run import evaluate_run_full
from legofn.eval.table import COLUMNS, Row
from legofn.report import html, plots
from legofn.report.rundata import read_run

REPORT_NAME = "report.html"
ALIGN_NAMES = {"se3": "SE(3) ", "sim3": "Sim(3) ", "none": "no "}
TABLE_NOTE = (
    "Time and CPU occupancy (% of one core) are measured around each method's own process. "
    "ATE after {align}alignment; STD as the paper's eq. 11. Sim(3) scale: Umeyama alignment "
    "with scale of the estimate onto the ground truth (above 1: the estimate is too small). "
    "Length error: estimated minus ground-truth path length per 100 m of ground-truth path, "
    "through the same matched poses, one per metre of ground truth (negative: the estimate is "
    "short)."
)


@dataclass(eq=False)
class _Method:
    row: Row
    xy_m: np.ndarray  # the trajectory from above, in the ground truth's frame when aligned
    loops: list[tuple[int, int]] | None  # None: the method writes no loop list (a peer)
    candidates: int
    evaluation: Evaluation | None


def write_comparison_report(
    out_dir: str | Path,
    rows: list[Row],
    gt_path: str | Path | None,
    title: str,
    align: str = "se3",
) -> Path:
    """Writes out_dir/report.html (self-contained) and its PNGs from the method folders
    out_dir/<method>; returns the page. A method whose folder cannot be read stays in the table
    and is named in a note."""
    out_dir = Path(out_dir)
    methods, notes = [], []
    for row in rows:
        if not (row.status == "ok" or row.status.startswith("not evaluated")):
            continue
        try:
            methods.append(_read_method(out_dir / row.method, row, gt_path, align))
        except LegofnError as e:
            notes.append(f"{row.algorithm}: not drawn: {e}")

    table = html.table([t for _, t in COLUMNS], [r.cells() for r in rows])
    table_note = TABLE_NOTE.format(align=ALIGN_NAMES.get(align, f"{align} "))
    notes_html = "".join(html.note(n) for n in notes)
    sections = [("Table 1", table + f"<p>{table_note}</p>" + notes_html)]
    if methods:
        sections += _figures(out_dir, methods)
    else:
        sections.append(("Figures", html.note("No method produced a trajectory.")))
    gt_text = f"ground truth {gt_path}" if gt_path else "no ground truth"
    subtitle = f"{out_dir.resolve()} · {gt_text} · {len(rows)} methods"
    page = out_dir / REPORT_NAME
    page.write_text(html.page(f"LeGO-LOAM-FN comparison: {title}", subtitle, sections), "utf-8")
    return page


def _read_method(run_dir: Path, row: Row, gt_path, align: str) -> _Method:
    run = read_run(run_dir)
    evaluation = None
    if gt_path is not None and row.status == "ok":
        evaluation = evaluate_run_full(run_dir, gt_path, align)
    positions = run.trajectory.positions_m
    if evaluation is not None:
        positions = evaluation.ate.alignment.apply(positions)
    has_loops = (run_dir / "loops.csv").is_file()
    return _Method(
        row,
        positions[:, :2],
        run.accepted_loops() if has_loops else None,
        len(run.loops),
        evaluation,
    )


def _figures(out_dir: Path, methods: list[_Method]) -> list[tuple[str, str]]:
    evaluated = [m for m in methods if m.evaluation is not None]
    # the ground truth over the poses the methods were scored on (not a longer recording's)
    gt_xy = (
        max((m.evaluation.gt for m in evaluated), key=len).positions_m[:, :2] if evaluated else None
    )
    drawn = evaluated if evaluated else methods
    sections = []
    fig = plots.methods_trajectory_figure([(m.row.algorithm, m.xy_m) for m in drawn], gt_xy)
    caption = "Every method's trajectory from above" + (
        ", aligned to the ground truth (dashed)" if evaluated else " (no ground truth)"
    )
    left_out = [m.row.algorithm for m in methods if m not in drawn]
    text = html.figure(_save(fig, out_dir, "report_trajectories"), caption)
    if left_out:
        names = ", ".join(left_out)
        text += html.note(f"Not evaluated, so not drawn over the ground truth: {names}")
    sections.append(("Trajectories", text))

    if evaluated:
        curves = [
            (m.row.algorithm, m.evaluation.distance_along_gt_m(), m.evaluation.ate.errors_m)
            for m in evaluated
        ]
        png = _save(plots.methods_error_figure(curves), out_dir, "report_errors")
        sections.append(("Error over distance", html.figure(png, "ATE per pose, every method")))
    else:
        sections.append(("Error over distance", html.note("No ground truth: no errors.")))

    panels = [(m.row.algorithm, m.xy_m, m.loops, m.candidates) for m in methods]
    png = _save(plots.methods_loops_figure(panels, gt_xy), out_dir, "report_loops")
    sections.append(("Loops", html.figure(png, "Accepted loop edges on each method's trajectory")))
    return sections


def _save(fig, out_dir: Path, name: str) -> Path:
    path = out_dir / f"{name}.png"
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
