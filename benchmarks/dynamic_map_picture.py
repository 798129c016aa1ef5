"""The README's picture of a map with and without dynamic-object removal.

Simulates the demo orchard (rs16, its walking people and a vehicle), runs LeGO-LOAM-FN twice
on the same scans (loop closure off; without removal, then with it) and draws both maps from
above side by side, height in grey, the ghost points in red: map points inside the boxes the
movers swept during the keyframe scans (legofn.eval.dynamic.ghost_mask, the points the
dynamic-removal benchmark counts as ghost_points).

    .venv/bin/python benchmarks/dynamic_map_picture.py --out docs/img/dynamic_removal.png
"""

from __future__ import annotations

import argparse
import sys
import time

import matplotlib

matplotlib.use("Agg")  # written on headless machines too

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from legofn.eval.dynamic import ghost_mask  # noqa: E402
from legofn.pipeline import Pipeline  # noqa: E402
from legofn.report.plots import map_crop  # noqa: E402
from legofn.sim import simulate  # noqa: E402


def run(seq, removal: bool) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The finished run's map, trajectory and keyframe scans."""
    p = Pipeline(
        {"loop": {"method": "none"}, "dynamic_removal": {"enabled": removal}}, sensor="rs16"
    )
    for i, scan in enumerate(seq.scans):
        p.process(scan[:, :3], seq.times[i], time=seq.point_times[i])
    # The final pass judges every keyframe again: without it, movers only later scans saw
    # through stay in the map.
    p.finish()
    return p.map(), p.trajectory(), p.keyframe_scans()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--out", default="docs/img/dynamic_removal.png")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    seq = simulate("demo", sensor="rs16", seed=args.seed, frames=args.frames)
    panels = []
    for removal in (False, True):
        cloud, traj, kf = run(seq, removal)
        # Boxes at the keyframe scans only, as the benchmark counts: the map is built from
        # those, and a box at another scan can hold static points the mover only passed by.
        panels.append((removal, cloud, traj[:, :2, 3], ghost_mask(cloud, seq.boxes, kf)))
    # One crop and one height scale for both panels, so that they differ only by the removal.
    both = np.concatenate([c for _, c, _, _ in panels])
    shown = map_crop(both, np.concatenate([t for _, _, t, _ in panels]))
    lo, hi = shown.min(axis=0), shown.max(axis=0)
    zmin, zmax = np.percentile(shown[:, 2], [2, 98])
    fig, axes = plt.subplots(1, 2, figsize=(12.7, 5.5), dpi=110, sharex=True, sharey=True)
    counts = []
    for ax, (removal, cloud, xy, ghost) in zip(axes, panels, strict=True):
        inside = np.all((cloud[:, :2] >= lo[:2]) & (cloud[:, :2] <= hi[:2]), axis=1)
        static = cloud[inside & ~ghost]
        # Low points drawn first, so the crowns stay on top as in a view from above.
        static = static[np.argsort(static[:, 2])]
        ax.scatter(
            static[:, 0],
            static[:, 1],
            c=static[:, 2],
            cmap="Greys_r",
            vmin=zmin - 0.5 * (zmax - zmin),
            vmax=zmax,
            s=0.3,
            linewidths=0,
            rasterized=True,
        )
        g = cloud[ghost]
        ax.scatter(g[:, 0], g[:, 1], color="#e8000b", s=5, linewidths=0, label="ghost points")
        ax.plot(xy[:, 0], xy[:, 1], color="#1f77b4", lw=1.0, label="trajectory")
        counts.append(int(ghost.sum()))
        name = "with removal" if removal else "without removal"
        ax.set_title(f"{name}: {counts[-1]} ghost points of {len(cloud):,}")
        ax.set_facecolor("#0e0e0e")
        ax.set_aspect("equal")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    axes[1].legend(loc="upper right", fontsize=8, markerscale=2)
    fig.suptitle(
        f"Simulated demo orchard, rs16, seed {args.seed}, {len(seq.scans)} scans, loop closure off:"
        " map from above (grey: height), red: map points inside the movers' boxes"
    )
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"ghost points: without removal {counts[0]}, with removal {counts[1]}")
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
