"""Realism check against real VLP-16 orchard scans (MTLS dataset, see docs/simulator.md).

The MTLS platform carries its VLP-16 with the spin axis horizontal, along the driving
direction, so that the scan plane cuts across the tree rows. The check casts one sweep of the
simulated orchard from the same kind of pose and compares points per scan, per-ring returns,
the range histogram and the range image. `python -m legofn.sim.realcheck OUT.png` redraws the
figure and prints the numbers.
"""

from __future__ import annotations

import sys
import warnings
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
    return {
        "ring": ring,
        "azimuth_deg": a[:, 8] / 100.0,
        "range_m": a[:, 9],
        "intensity": a[:, 6],
    }


def simulate_mtls_like(
    seed: int = 0,
    height_m: float = 1.7,
    offset_m: float = 0.6,
    realism: Realism | None = None,
    sweep_times_s: tuple[float, ...] = (0.0,),
) -> list[dict[str, np.ndarray]]:
    """VLP-16 sweeps in the scene1 orchard from one standing pose, spin axis along the aisle,
    height_m above the ground, offset_m from the aisle centre towards one tree row: one sweep
    per time in sweep_times_s (the crowns sway between them; each sweep draws its own noise)."""
    r = Realism() if realism is None else realism
    scene, _, _ = scenarios.build("scene1", np.random.default_rng([seed, 0]), r, 1.0)
    b = scenarios.SCENARIOS["scene1"]().blocks[0]
    xy = b.aisle(2, True)[len(b.aisle(2, True)) // 3] + np.array([0.0, -offset_m])
    z = float(scene.ground.height(xy[0], xy[1])) + height_m
    # Sensor axes in the world: x to the left (across the rows), y up, z along the aisle.
    rot = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    rays = raycast.SensorRays.from_preset(load_preset("vlp16"))
    cols = rays.shape[1]
    world_seed = realism_mod.world_seed(seed)
    out = []
    for k, t in enumerate(sweep_times_s):
        rng = np.random.default_rng([seed, 1, k])
        rays_k, hits, rng_m, inten = realism_mod.measure_sweep(
            [scene.cylinders, scene.boxes, scene.swayed_crowns(t, r.wind_sway_m)],
            scene.ground,
            rays,
            np.tile([xy[0], xy[1], z], (cols, 1)),
            np.tile(rot, (cols, 1, 1)),
            r,
            rng,
            world_seed,
        )
        ok = np.isfinite(rng_m)
        ring, col = np.nonzero(ok)
        # VeloView azimuth: clockwise from the sensor's +y axis, degrees.
        az = (90.0 - np.rad2deg(rays_k.azimuth_rad[col])) % 360.0
        out.append(
            {
                "ring": ring,
                "azimuth_deg": az,
                "range_m": rng_m[ok],
                "intensity": inten[ok],
                "label": hits.label[ok],
            }
        )
    return out


PIXELS = 1800  # 0.2 deg azimuth bins, about the VLP-16's firing step (0.2 deg at 10 Hz)
GROUND_DEG = 30.0  # |angle from nadir| of the aisle floor seen from 1.7 m (tree walls beyond 45)
CANOPY_DEG = (60.0, 120.0)  # the two tree walls, left and right


def image(scan: dict[str, np.ndarray], key: str = "range_m") -> np.ndarray:
    """(16, PIXELS) image of one sweep (NaN = no return), columns by VeloView azimuth."""
    img = np.full((16, PIXELS), np.nan)
    c = np.minimum((scan["azimuth_deg"] / 360.0 * PIXELS).astype(int), PIXELS - 1)
    img[scan["ring"], c] = scan[key]
    return img


def _sectors() -> dict[str, np.ndarray]:
    nadir = np.abs((np.arange(PIXELS) + 0.5) * 360.0 / PIXELS - 180.0)  # 0 = straight down
    wall = (nadir > CANOPY_DEG[0]) & (nadir < CANOPY_DEG[1])
    return {"ground": nadir < GROUND_DEG, "canopy": wall}


def _robust_std(x: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(x - np.median(x)))) if len(x) else float("nan")


def surface_stats(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Statistics of two sweeps taken from the same standing pose, per sector (aisle floor,
    tree walls): how much a pixel's range changes between the sweeps (robust std of the
    difference / sqrt 2, and the share changing by more than 0.1 m), how rough the floor is
    along a ring (robust std of the range minus its running median over 9 pixels), how often
    neighbouring pixels of a wall jump by more than 0.3 m, how many wall pixels lie between
    their neighbours across such a gap (mixed pixels), the share of floor pixels with a return,
    and the median intensity of the floor over that of the walls."""
    ra, rb = image(a), image(b)
    ia = image(a, "intensity")
    sec = _sectors()
    out: dict[str, float] = {}
    for name, s in sec.items():
        d = (rb[:, s] - ra[:, s]).ravel()
        d = d[np.isfinite(d)]
        out[f"{name}_temporal_std_m"] = _robust_std(d) / np.sqrt(2)
        out[f"{name}_changed_share"] = float(np.mean(np.abs(d) > 0.1))
    g = ra[:, sec["ground"]]
    pad = np.pad(g, ((0, 0), (4, 4)), constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(pad, 9, axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows (no return)
        hp = g - np.nanmedian(win, axis=-1)
    out["ground_roughness_m"] = _robust_std(hp[np.isfinite(hp)])
    out["ground_return_share"] = float(np.mean(np.isfinite(g)))
    w = ra[:, sec["canopy"]]
    left, mid, right = w[:, :-2], w[:, 1:-1], w[:, 2:]
    pair = np.isfinite(left) & np.isfinite(mid)
    out["canopy_jump_share"] = float(np.mean(np.abs(mid - left)[pair] > 0.3))
    trio = pair & np.isfinite(right)
    lo, hi = np.fmin(left, right), np.fmax(left, right)
    between = trio & (hi - lo > 0.6) & (mid > lo + 0.15) & (mid < hi - 0.15)
    out["canopy_between_share"] = float(between.sum() / max(trio.sum(), 1))
    gi, ci = ia[:, sec["ground"]], ia[:, sec["canopy"]]
    out["intensity_ground_over_canopy"] = float(np.nanmedian(gi) / np.nanmedian(ci))
    return out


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


def range_image(scan: dict[str, np.ndarray], cols: int = 900) -> np.ndarray:  # for the figure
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
    real10 = load_real(DATA / "velodyne_data_20frames_sample (Frame 0010).csv")
    # Real frames 0 and 10 are 1 s apart from a standing platform: so are the simulated ones.
    sim, sim10 = simulate_mtls_like(sweep_times_s=(0.0, 1.0))
    for name, s in (("real", real), ("sim", sim)):
        print(name, {k: round(v, 3) if isinstance(v, float) else v for k, v in stats(s).items()})
    for name, (a, b) in (("real", (real, real10)), ("sim", (sim, sim10))):
        print(name, {k: round(v, 4) for k, v in surface_stats(a, b).items()})
    if argv:
        figure(real, sim, Path(argv[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
