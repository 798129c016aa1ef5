"""Sensor and world effects that make scan matching hard; each can be switched off."""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn.sim.raycast import Hits, SensorRays
from legofn.sim.scene import GROUND


@dataclasses.dataclass
class Realism:
    """Effects applied to the ideal ray casting. `Realism.off()` gives a rigid, noiseless world."""

    porous_foliage: bool = True  # beams enter crowns, stop at random leaves or pass through
    wind_sway_m: float = 0.05  # crown displacement amplitude between scans
    leaf_flutter_m: float = 0.02  # extra range jitter (std) of leaf returns
    mixed_pixel_prob: float = 0.5  # chance that a depth edge yields a point between the surfaces
    mixed_pixel_edge_m: float = 0.3  # range jump that counts as a depth edge
    range_noise_m: float = 0.012  # range std at short range and normal incidence
    range_noise_per_m: float = 0.0002  # extra std per metre of range
    incidence_noise_m: float = 0.01  # extra std times (1/cos(incidence) - 1), capped at 5
    dropout_prob: float = 0.01  # random missing returns
    grazing_dropout_prob: float = 0.3  # extra dropout at grazing incidence, times (1 - cos)^4
    far_dropout_prob: float = 0.4  # extra dropout of dark targets near the maximum range
    grass_height_m: float = 0.12  # beams stop inside a grass layer, re-drawn every scan
    motion_distortion: bool = True  # points measured along the sweep from the moving sensor
    ground_bumps_m: float = 0.08  # std of ground bumps (wavelength ~15 m)
    ground_roughness_m: float = 0.02  # std of short-wavelength ground roughness
    vibration_rad: float = 0.004  # std of roll/pitch shaking of the platform (true motion)
    intensity_noise: float = 0.05  # relative std of intensity

    @staticmethod
    def off() -> Realism:
        return Realism(
            porous_foliage=False,
            wind_sway_m=0.0,
            leaf_flutter_m=0.0,
            mixed_pixel_prob=0.0,
            range_noise_m=0.0,
            range_noise_per_m=0.0,
            incidence_noise_m=0.0,
            dropout_prob=0.0,
            grazing_dropout_prob=0.0,
            far_dropout_prob=0.0,
            grass_height_m=0.0,
            motion_distortion=False,
            ground_bumps_m=0.0,
            ground_roughness_m=0.0,
            vibration_rad=0.0,
            intensity_noise=0.0,
        )

    def replace(self, **overrides) -> Realism:
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"unknown realism parameter(s) {unknown}; known: {sorted(names)}")
        return dataclasses.replace(self, **overrides)


def apply(
    h: Hits, sensor: SensorRays, r: Realism, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Measured range (rows, cols; inf = no return) and intensity in [0, 1] from ideal hits."""
    rows, cols = sensor.shape
    rng_m = h.range_m.copy()
    cos = np.clip(h.cos_incidence, 0.02, 1.0)
    if r.grass_height_m > 0:
        # A beam crosses a grass layer of height h along h / cos(incidence) (capped) and stops
        # at a random blade; blade heights change between scans.
        g = h.label == GROUND
        layer = np.minimum(r.grass_height_m * rng.uniform(0.3, 1.3, g.sum()) / cos[g], 1.0)
        rng_m[g] -= rng.uniform(0, 1, g.sum()) * layer
    if r.mixed_pixel_prob > 0:
        # At a depth edge the beam footprint covers both surfaces; the echo lands in between.
        nxt = np.roll(rng_m, -1, axis=1)
        both = np.isfinite(rng_m) & np.isfinite(nxt)
        jump = np.abs(np.where(both, nxt, 0) - np.where(both, rng_m, 0))
        edge = both & (jump > r.mixed_pixel_edge_m)
        edge &= rng.random((rows, cols)) < r.mixed_pixel_prob
        er, ec = np.nonzero(edge)
        ec2 = (ec + 1) % cols
        far_is_next = rng_m[er, ec2] > rng_m[er, ec]
        fc = np.where(far_is_next, ec2, ec)
        near = np.minimum(rng_m[er, ec], rng_m[er, ec2])
        far = np.maximum(rng_m[er, ec], rng_m[er, ec2])
        rng_m[er, fc] = near + rng.uniform(0.05, 0.95, len(er)) * (far - near)
    sigma = (
        r.range_noise_m
        + r.range_noise_per_m * np.where(np.isfinite(rng_m), rng_m, 0)
        + r.incidence_noise_m * np.minimum(1 / cos - 1, 5)
        + r.leaf_flutter_m * h.foliage
    )
    rng_m = rng_m + sigma * rng.standard_normal((rows, cols))
    drop = r.dropout_prob + r.grazing_dropout_prob * (1 - cos) ** 4
    frac = np.where(np.isfinite(rng_m), rng_m / sensor.max_range_m, 0)
    drop = drop + r.far_dropout_prob * (1 - h.reflectivity) * frac**2
    rng_m[rng.random((rows, cols)) < drop] = np.inf
    rng_m[(rng_m < sensor.min_range_m) | (rng_m > sensor.max_range_m)] = np.inf
    fade = 1.0 / (1.0 + (np.where(np.isfinite(rng_m), rng_m, 0) / 80.0) ** 2)
    inten = h.reflectivity * (0.4 + 0.6 * cos) * fade
    inten *= 1 + r.intensity_noise * rng.standard_normal((rows, cols))
    return rng_m, np.clip(inten, 0, 1)
