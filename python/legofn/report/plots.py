"""The report's figures (matplotlib, no display needed). Each function returns a Figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # reports are written on headless machines too

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from legofn.eval.evaluate import Evaluation  # noqa: E402

EST_COLOR, GT_COLOR, LOOP_COLOR = "#1f77b4", "#444444", "#d62728"
MAP_MAX_PIXELS = 900


def trajectory_figure(
    est_xy_m: np.ndarray, gt_xy_m: np.ndarray | None, loops: list[tuple[int, int]]
) -> Figure:
    """Trajectory from above (x-y), ground truth beside it, accepted loops as red segments."""
    xy = est_xy_m if gt_xy_m is None else np.concatenate([est_xy_m, gt_xy_m])
    fig, ax = plt.subplots(figsize=_top_view_size(np.ptp(xy[:, 0]), np.ptp(xy[:, 1])), dpi=110)
    if gt_xy_m is not None:
        ax.plot(gt_xy_m[:, 0], gt_xy_m[:, 1], color=GT_COLOR, lw=1.6, ls="--", label="ground truth")
    ax.plot(est_xy_m[:, 0], est_xy_m[:, 1], color=EST_COLOR, lw=1.4, label="estimate")
    ax.plot(*est_xy_m[0], "o", color="green", ms=6, label="start")
    valid = [(q, m) for q, m in loops if 0 <= q < len(est_xy_m) and 0 <= m < len(est_xy_m)]
    for k, (q, m) in enumerate(valid):
        ax.plot(
            [est_xy_m[q, 0], est_xy_m[m, 0]],
            [est_xy_m[q, 1], est_xy_m[m, 1]],
            color=LOOP_COLOR,
            lw=1.2,
            label=f"accepted loops ({len(valid)})" if k == 0 else None,
        )
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Trajectory from above")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def error_figure(evaluation: Evaluation) -> Figure:
    """ATE per pose over the distance travelled, with the RMSE as a line."""
    distance = evaluation.distance_along_gt_m()
    errors = evaluation.ate.errors_m
    stats = evaluation.ate.stats
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    ax.plot(distance, errors, color=EST_COLOR, lw=1.2, label="position error")
    ax.axhline(stats["rmse"], color=LOOP_COLOR, lw=1, ls="--", label=f"RMSE {stats['rmse']:.3f} m")
    ax.fill_between(distance, 0, errors, color=EST_COLOR, alpha=0.15)
    ax.set(xlabel="distance travelled (m)", ylabel="ATE (m)", title="Error over distance")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig


def height_image(
    xyz_m: np.ndarray, max_pixels: int = MAP_MAX_PIXELS, min_cell_m: float = 0.05
) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float, float], float]:
    """Highest z and point count per x-y cell: (height, count, extent, cell size in m).

    Cells without points are NaN in the height image.
    """
    xy = xyz_m[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    cell_m = max(min_cell_m, float((hi - lo).max()) / max_pixels)
    shape = np.maximum(np.ceil((hi - lo) / cell_m).astype(int), 1)
    ij = np.minimum(((xy - lo) / cell_m).astype(int), shape - 1)
    flat = ij[:, 1] * shape[0] + ij[:, 0]
    count = np.bincount(flat, minlength=shape[0] * shape[1]).astype(float)
    height = np.full(shape[0] * shape[1], -np.inf)
    np.maximum.at(height, flat, xyz_m[:, 2])
    height[count == 0] = np.nan
    extent = (lo[0], lo[0] + shape[0] * cell_m, lo[1], lo[1] + shape[1] * cell_m)
    return height.reshape(shape[1], shape[0]), count.reshape(shape[1], shape[0]), extent, cell_m


MAP_MARGIN_M = 20.0  # map shown beyond the trajectory: the rows beside it, not the far returns


def map_crop(xyz_m: np.ndarray, est_xy_m: np.ndarray | None = None) -> np.ndarray:
    """The map points worth showing: around the trajectory (MAP_MARGIN_M beyond it), and within
    the 1-99 % range of the points on each axis. A 16-beam sensor's scattered far returns reach
    150 m, which made a 60 m orchard a speck in a 300 m frame."""
    lo, hi = np.percentile(xyz_m[:, :2], [1, 99], axis=0)
    if est_xy_m is not None and len(est_xy_m):
        lo = np.maximum(lo, est_xy_m.min(axis=0) - MAP_MARGIN_M)
        hi = np.minimum(hi, est_xy_m.max(axis=0) + MAP_MARGIN_M)
    inside = np.all((xyz_m[:, :2] >= lo) & (xyz_m[:, :2] <= hi), axis=1)
    return xyz_m[inside] if inside.any() else xyz_m


def map_figure(xyz_m: np.ndarray, est_xy_m: np.ndarray | None = None) -> Figure:
    """The map from above as a height image, colours clipped to the 2-98 % height range,
    cropped to where the map is (map_crop)."""
    total = len(xyz_m)
    xyz_m = map_crop(xyz_m, est_xy_m)
    height, _, extent, cell_m = height_image(xyz_m)
    finite = height[np.isfinite(height)]
    vmin, vmax = np.percentile(finite, [2, 98]) if len(finite) else (0.0, 1.0)
    wide = (extent[1] - extent[0]) > 1.4 * (extent[3] - extent[2])
    fig, ax = plt.subplots(
        figsize=_top_view_size(extent[1] - extent[0], extent[3] - extent[2], 0.8), dpi=110
    )
    ax.set_facecolor("#111111")
    im = ax.imshow(
        height,
        origin="lower",
        extent=extent,
        cmap="viridis",
        vmin=vmin,
        vmax=max(vmax, vmin + 1e-3),
    )
    if est_xy_m is not None:
        ax.plot(
            est_xy_m[:, 0], est_xy_m[:, 1], color="white", lw=0.8, alpha=0.8, label="trajectory"
        )
        ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(
        im,
        ax=ax,
        orientation="horizontal" if wide else "vertical",
        fraction=0.05,
        pad=0.12 if wide else 0.03,
        label="highest point (m)",
    )
    ax.set(
        xlabel="x (m)",
        ylabel="y (m)",
        title=f"Map from above ({len(xyz_m):,} of {total:,} points, {cell_m:.2f} m cells)",
    )
    fig.tight_layout()
    return fig


def _top_view_size(width_m: float, height_m: float, extra_in: float = 1.0) -> tuple[float, float]:
    """Figure size for a view from above that follows the area's shape, so that a long orchard
    row is not drawn as a thin strip in a square figure."""
    aspect = max(width_m, 1e-3) / max(height_m, 1e-3)
    width_in = 8.0
    return width_in, float(np.clip(width_in / aspect + extra_in, 3.2, 8.0))


def timing_figure(timing: dict[str, np.ndarray]) -> Figure:
    """Mean time per stage (bars, when the run logs stages) and total time per scan (line)."""
    stages = [k for k in timing if k.endswith("_ms") and k != "total_ms"]
    total = timing.get("total_ms")
    if total is None and stages:
        total = np.nansum([timing[k] for k in stages], axis=0)
    if stages:
        fig, (ax_bar, ax_line) = plt.subplots(
            1, 2, figsize=(10, 3.6), dpi=110, gridspec_kw={"width_ratios": [1, 1.4]}
        )
        means = [float(np.nanmean(timing[k])) for k in stages]
        ax_bar.barh([k[:-3] for k in stages], means, color=EST_COLOR)
        ax_bar.invert_yaxis()
        ax_bar.set(xlabel="mean time per scan (ms)", title="Per-stage timing")
        ax_bar.grid(alpha=0.3, axis="x")
    else:
        fig, ax_line = plt.subplots(figsize=(7, 3.6), dpi=110)
    if total is not None:
        scans = timing.get("scan", np.arange(len(total)))
        ax_line.plot(scans, total, color=EST_COLOR, lw=0.8)
        mean = float(np.nanmean(total))
        ax_line.axhline(mean, color=LOOP_COLOR, ls="--", lw=1, label=f"mean {mean:.1f} ms")
        ax_line.legend(loc="upper right", fontsize=8)
    ax_line.set(xlabel="scan", ylabel="total (ms)", title="Time per scan")
    ax_line.grid(alpha=0.3)
    fig.tight_layout()
    return fig


# Several methods in one figure (the comparison report). Red and grey stay for loops and truth.
METHOD_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def method_color(index: int) -> str:
    return METHOD_COLORS[index % len(METHOD_COLORS)]


def methods_trajectory_figure(
    tracks: list[tuple[str, np.ndarray]], gt_xy_m: np.ndarray | None
) -> Figure:
    """Every method's trajectory (label, (N, 2) x-y) from above in one view, over the truth."""
    xy = np.concatenate([t for _, t in tracks] + ([gt_xy_m] if gt_xy_m is not None else []))
    fig, ax = plt.subplots(figsize=_top_view_size(np.ptp(xy[:, 0]), np.ptp(xy[:, 1])), dpi=110)
    if gt_xy_m is not None:
        ax.plot(gt_xy_m[:, 0], gt_xy_m[:, 1], color=GT_COLOR, lw=2.2, ls="--", label="ground truth")
    for k, (label, track) in enumerate(tracks):
        ax.plot(track[:, 0], track[:, 1], color=method_color(k), lw=1.2, label=label)
    ax.plot(*xy[0], "o", color="green", ms=6, label="start")
    title = "Trajectories from above" + (", aligned to ground truth" if gt_xy_m is not None else "")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def methods_error_figure(curves: list[tuple[str, np.ndarray, np.ndarray]]) -> Figure:
    """Every method's ATE per pose (label, distance along the truth, error) in one plot."""
    fig, ax = plt.subplots(figsize=(9, 4), dpi=110)
    for k, (label, distance_m, errors_m) in enumerate(curves):
        rmse = float(np.sqrt(np.mean(errors_m**2)))
        ax.plot(distance_m, errors_m, color=method_color(k), lw=1.2,
                label=f"{label} (RMSE {rmse:.3f} m)")  # fmt: skip
    ax.set(xlabel="distance travelled (m)", ylabel="ATE (m)", title="Error over distance")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig


def methods_loops_figure(
    panels: list[tuple[str, np.ndarray, list[tuple[int, int]] | None, int]],
    gt_xy_m: np.ndarray | None,
) -> Figure:
    """One panel per method (label, x-y, accepted (query, match) or None for a method without
    loop closure, candidates tried): its trajectory with the accepted loop edges in red, all
    panels at the same scale."""
    xy = np.concatenate([p[1] for p in panels] + ([gt_xy_m] if gt_xy_m is not None else []))
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.05 * max(float((hi - lo).max()), 1.0)
    lo, hi = lo - pad, hi + pad
    aspect = (hi[1] - lo[1]) / (hi[0] - lo[0])  # height over width
    # as many columns as keep a panel at least 1.6 in high (a long orchard row: one column)
    cols = max([c for c in range(1, min(len(panels), 3) + 1) if 12.0 / c * aspect >= 1.6] or [1])
    rows = -(-len(panels) // cols)
    panel_w = 12.0 / cols
    panel_h = float(np.clip(panel_w * aspect + 0.8, 2.4, 6.0))
    fig, axes = plt.subplots(rows, cols, figsize=(12.0, panel_h * rows), dpi=100, squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(panels):
            ax.axis("off")
            continue
        label, track, loops, tried = panels[k]
        if gt_xy_m is not None:
            ax.plot(gt_xy_m[:, 0], gt_xy_m[:, 1], color=GT_COLOR, lw=1.0, ls="--", alpha=0.6)
        ax.plot(track[:, 0], track[:, 1], color=method_color(k), lw=1.1)
        valid = [(q, m) for q, m in loops or [] if 0 <= q < len(track) and 0 <= m < len(track)]
        for q, m in valid:  # dots at both ends: a loop between close poses stays visible
            ax.plot(*np.stack([track[q], track[m]]).T, "o-", color=LOOP_COLOR, lw=1.5, ms=3)
        if loops is None:
            title = f"{label}\n(no loop list)"
        else:
            title = f"{label}\n{len(valid)} of {tried} loop candidates accepted"
        ax.set_title(title, fontsize=9)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle("Accepted loops (red) on each trajectory", fontsize=11)
    fig.tight_layout()
    return fig
