"""Realism check against real VLP-16 orchard scans (MTLS dataset, see docs/simulator.md).

The MTLS platform carries its VLP-16 with the spin axis horizontal, along the driving
direction, so that the scan plane cuts across the tree rows. The check casts one sweep of the
simulated orchard from the same kind of pose and compares points per scan, per-ring returns,
the range histogram and the range image. `python -m legofn.sim.realcheck OUT.png` redraws the
figure and prints the numbers.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from legofn.sensors import load_preset
from legofn.sim import raycast, scenarios
from legofn.sim import realism as realism_mod
from legofn.sim.realism import Realism

DATA = Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "orchard-vlp16-mtls"


def load_real(path: Path) -> dict[str, np.ndarray]:
    """VeloView CSV export: ring (laser_id remapped to ascending elevation), azimuth, range."""
    a = np.genfromtxt(path, delimiter=",", skip_header=1)
    elev = a[:, 12]
    order = np.sort(np.unique(elev))
    ring = np.searchsorted(order, elev)
    return {"ring": ring, "azimuth_deg": a[:, 8] / 100.0, "range_m": a[:, 9]}


def simulate_mtls_like(
    seed: int = 0, height_m: float = 1.7, offset_m: float = 0.6
) -> dict[str, np.ndarray]:
    """One VLP-16 sweep in the scene1 orchard with the spin axis along the aisle, height_m
    above the ground, offset_m from the aisle centre towards one tree row."""
    rng = np.random.default_rng([seed, 0])
    r = Realism()
    scene, _, info = scenarios.build("scene1", rng, r, 1.0)
    b = scenarios.SCENARIOS["scene1"]().blocks[0]
    xy = b.aisle(2, True)[len(b.aisle(2, True)) // 3] + np.array([0.0, -offset_m])
    z = float(scene.ground.height(xy[0], xy[1])) + height_m
    # Sensor axes in the world: x to the left (across the rows), y up, z along the aisle.
    rot = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    rays = raycast.SensorRays.from_preset(load_preset("vlp16"))
    cols = rays.shape[1]
    hits = raycast.cast(
        [scene.cylinders, scene.boxes, scene.crowns],
        scene.ground,
        rays,
        np.tile([xy[0], xy[1], z], (cols, 1)),
        np.tile(rot, (cols, 1, 1)),
        np.random.default_rng([seed, 1]),
        r.porous_foliage,
    )
    rng_m, _ = realism_mod.apply(hits, rays, r, np.random.default_rng([seed, 2]))
    ok = np.isfinite(rng_m)
    ring, col = np.nonzero(ok)
    # VeloView azimuth: clockwise from the sensor's +y axis, degrees.
    az = (90.0 - np.rad2deg(rays.azimuth_rad[col])) % 360.0
    return {"ring": ring, "azimuth_deg": az, "range_m": rng_m[ok], "label": hits.label[ok]}


def stats(scan: dict[str, np.ndarray]) -> dict[str, float]:
    r = scan["range_m"]
    per_ring = np.bincount(scan["ring"], minlength=16)
    return {
        "points": int(len(r)),
        "range_p10_m": float(np.percentile(r, 10)),
        "range_median_m": float(np.median(r)),
        "range_p90_m": float(np.percentile(r, 90)),
        "frac_beyond_5m": float(np.mean(r > 5)),
        "ring_points_min": int(per_ring.min()),
        "ring_points_max": int(per_ring.max()),
    }


def range_image(scan: dict[str, np.ndarray], cols: int = 900) -> np.ndarray:
    img = np.full((16, cols), np.nan)
    c = np.minimum((scan["azimuth_deg"] / 360.0 * cols).astype(int), cols - 1)
    img[scan["ring"], c] = scan["range_m"]
    return img


def figure(real: dict, sim: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(12, 6.5), gridspec_kw={"height_ratios": [1, 1.1]})
    for a, s, name in (
        (ax[0, 0], real, "real VLP-16 (MTLS, frame 0)"),
        (ax[0, 1], sim, "simulated VLP-16"),
    ):
        im = a.imshow(
            range_image(s),
            aspect="auto",
            cmap="viridis",
            vmin=0,
            vmax=6,
            extent=(0, 360, -0.5, 15.5),
            origin="lower",
        )
        a.set(
            title=f"{name}: {len(s['range_m'])} points",
            xlabel="azimuth (deg, VeloView)",
            ylabel="ring (low to high)",
        )
    fig.colorbar(im, ax=ax[0, :], label="range (m)", shrink=0.9)
    bins = np.linspace(0, 12, 61)
    for s, name in ((real, "real"), (sim, "sim")):
        ax[1, 0].hist(s["range_m"], bins=bins, histtype="step", density=True, label=name, lw=1.5)
        ax[1, 1].plot(np.bincount(s["ring"], minlength=16), "o-", label=name)
    ax[1, 0].set(xlabel="range (m)", ylabel="density", title="range histogram")
    ax[1, 1].set(xlabel="ring", ylabel="returns per sweep", title="returns per ring (of 1800)")
    for a in ax[1]:
        a.legend()
    fig.savefig(out, dpi=90, bbox_inches="tight")


def main(argv: list[str]) -> int:
    real = load_real(DATA / "velodyne_data_20frames_sample (Frame 0000).csv")
    sim = simulate_mtls_like()
    for name, s in (("real", real), ("sim", sim)):
        print(name, {k: round(v, 3) if isinstance(v, float) else v for k, v in stats(s).items()})
    if argv:
        figure(real, sim, Path(argv[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
