"""Sensor and world effects that make scan matching hard; each can be switched off. The
floor's relief and grass are the C++ model (cpp/src/sim/floor.cpp); tests/unit/sim_oracle.py
keeps the numpy one as the oracle that the tests check it against."""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn._core import sim_cell_uniform, sim_floor_echo, sim_floor_height
from legofn.sim.raycast import Hits, SensorRays, cast
from legofn.sim.scene import GROUND


@dataclasses.dataclass
class Realism:
    """Effects applied to the ideal ray casting. `Realism.ideal_sensor()` keeps the world and
    makes the sensor perfect (`--ideal`); `Realism.off()` gives a rigid, flat, noiseless world
    (for tests of the caster: on its mirror-flat floor point-to-point ICP locks to the rings
    that travel with the sensor, a world no field robot meets)."""

    porous_foliage: bool = True  # beams enter crowns, stop at random leaves or pass through
    wind_sway_m: float = 0.0  # crown displacement amplitude between scans (a windy day: 0.05)
    leaf_flutter_m: float = 0.0  # extra range jitter (std) of leaf returns (a windy day: 0.02)
    mixed_pixel_prob: float = 0.5  # chance that a depth edge yields a point between the surfaces
    mixed_pixel_edge_m: float = 0.3  # range jump that counts as a depth edge
    range_noise_m: float = 0.008  # range std at short range and normal incidence
    range_noise_per_m: float = 0.0002  # extra std per metre of range
    incidence_noise_m: float = 0.01  # extra std times (1/cos(incidence) - 1), capped at 5
    dropout_prob: float = 0.01  # random missing returns
    weak_echo_dropout: bool = True  # echoes too weak to detect are lost (see apply)
    grass_height_m: float = 0.12  # height of the grass clumps where beams stop (world-fixed)
    grass_cover: float = 0.06  # share of the floor under grass clumps
    floor_relief_m: float = 0.012  # std of the floor's cm-scale relief (0.1-1 m wavelengths)
    motion_distortion: bool = True  # points measured along the sweep from the moving sensor
    firing_phase_jitter: bool = True  # each sweep fires up to half a step off the last's
    ground_bumps_m: float = 0.08  # std of ground bumps (wavelength ~15 m)
    ground_roughness_m: float = 0.02  # std of short-wavelength ground roughness
    ride_relief: bool = True  # the wheels ride the floor's relief (true motion, while driving)
    intensity_noise: float = 0.05  # relative std of intensity

    @staticmethod
    def ideal_sensor() -> Realism:
        """The same orchard (porous canopy, floor relief, grass, bumps, the ride over them)
        seen by a perfect sensor: exact ranges, every echo returned, no mixed pixels, the whole
        sweep taken at once."""
        return Realism(**_PERFECT_SENSOR)

    @staticmethod
    def off() -> Realism:
        """A perfect sensor in a rigid world of solid crowns over a smooth, bare floor."""
        return Realism(**_PERFECT_SENSOR, **_RIGID_WORLD)

    def replace(self, **overrides) -> Realism:
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"unknown realism parameter(s) {unknown}; known: {sorted(names)}")
        return dataclasses.replace(self, **overrides)


_PERFECT_SENSOR = dict(
    mixed_pixel_prob=0.0,
    range_noise_m=0.0,
    range_noise_per_m=0.0,
    incidence_noise_m=0.0,
    dropout_prob=0.0,
    weak_echo_dropout=False,
    motion_distortion=False,
    firing_phase_jitter=False,
    intensity_noise=0.0,
)
_RIGID_WORLD = dict(
    porous_foliage=False,
    wind_sway_m=0.0,
    leaf_flutter_m=0.0,
    grass_height_m=0.0,
    floor_relief_m=0.0,
    ground_bumps_m=0.0,
    ground_roughness_m=0.0,
    ride_relief=False,
)


def _cell_uniform(p: np.ndarray, cell_m: float, seed: int) -> np.ndarray:
    """A uniform number in [0, 1) per world cell of cell_m: splitmix64 of the cell index of
    the points p (n, 2 or 3)."""
    return sim_cell_uniform(np.asarray(p, dtype=float), cell_m, seed % 2**63)


_RELIEF_WAVES = 16  # plane waves that sum to the floor's relief


def _floor_model(r: Realism, seed: int) -> tuple:
    """The C++ floor model's arguments (legofn::sim::FloorModel): the relief's waves are drawn
    here, from the world seed (wavelengths 0.1-1 m, random directions and phases)."""
    if r.floor_relief_m > 0:
        w = np.random.default_rng([seed, 11])
        k = _RELIEF_WAVES
        wl, ang, ph = w.uniform(0.1, 1.0, k), w.uniform(0, np.pi, k), w.uniform(0, 2 * np.pi, k)
    else:
        wl = ang = ph = np.zeros(0)
    return wl, ang, ph, r.floor_relief_m, r.grass_height_m, r.grass_cover, seed % 2**63


def floor_height(r: Realism, x: np.ndarray, y: np.ndarray, seed: int) -> np.ndarray:
    """Height above the smooth ground where a beam meets the floor at world (x, y): the soil's
    relief at 0.1-1 m wavelengths plus, on the clumps that grass covers, the height where the
    beam meets the blades. Fixed in the world, like the floor of a real orchard: from a
    standing platform, real VLP-16 floor returns repeat to 7-8 mm (the sensor's noise)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    h = sim_floor_height(x.ravel(), y.ravel(), *_floor_model(r, seed))
    return h.reshape(x.shape)


def _floor_echo(h: Hits, r: Realism, rng_m: np.ndarray, cos: np.ndarray, seed: int) -> np.ndarray:
    """Ranges of floor beams stopped by the relief and the grass clumps (floor_height) before
    the smooth ground. The beam's last stretch, where it is within the tallest clump's height
    above the ground, is sampled: the echo comes from the first sample (seen from the sensor)
    where the floor stands as high as the beam. Near grazing incidence that stretch is metres
    long and crosses many clumps, so far floor rings scatter along the beam, as real ones on
    grass do; at steep incidence the echo is the clump or soil straight under the beam.
    (legofn::sim::floorEcho, cpp/src/sim/floor.cpp.)"""
    out = rng_m.copy()
    g = (h.label == GROUND) & np.isfinite(rng_m)
    out[g] = sim_floor_echo(
        h.point_world[g], h.dir_world[g], cos[g], rng_m[g], *_floor_model(r, seed)
    )
    return out


def apply(
    h: Hits, sensor: SensorRays, r: Realism, rng: np.random.Generator, world_seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Measured range (rows, cols; inf = no return) and intensity in [0, 1] from the ideal hits
    of raycast.cast (with their world points). Noise and dropouts are drawn from rng (new every
    sweep); the floor's relief and grass and which depth edges give mixed pixels from
    world_seed (fixed for a scene, see floor_height)."""
    rows, cols = sensor.shape
    rng_m = h.range_m.copy()
    cos = np.clip(h.cos_incidence, 0.02, 1.0)
    if r.grass_height_m > 0 or r.floor_relief_m > 0:
        rng_m = _floor_echo(h, r, rng_m, cos, world_seed)
    if r.mixed_pixel_prob > 0:
        # At a depth edge the beam footprint covers both surfaces; the echo lands in between,
        # where the share of the footprint on each puts it. That share is set by where the edge
        # is, so it is drawn from the near surface's point in the world (2 cm cells), not anew
        # every sweep: a standing sensor sees the same mixed pixels sweep after sweep.
        nxt = np.roll(rng_m, -1, axis=1)
        both = np.isfinite(rng_m) & np.isfinite(nxt)
        jump = np.abs(np.where(both, nxt, 0) - np.where(both, rng_m, 0))
        er, ec = np.nonzero(both & (jump > r.mixed_pixel_edge_m))
        ec2 = (ec + 1) % cols
        far_is_next = rng_m[er, ec2] > rng_m[er, ec]
        fc, nc = np.where(far_is_next, ec2, ec), np.where(far_is_next, ec, ec2)
        u = _cell_uniform(h.point_world[er, nc], 0.02, world_seed)
        share = _cell_uniform(h.point_world[er, nc], 0.02, world_seed + 2)
        keep = u < r.mixed_pixel_prob
        er, fc, ec, ec2, share = er[keep], fc[keep], ec[keep], ec2[keep], share[keep]
        near = np.minimum(rng_m[er, ec], rng_m[er, ec2])
        far = np.maximum(rng_m[er, ec], rng_m[er, ec2])
        rng_m[er, fc] = near + (0.05 + 0.9 * share) * (far - near)
    sigma = (
        r.range_noise_m
        + r.range_noise_per_m * np.where(np.isfinite(rng_m), rng_m, 0)
        + r.incidence_noise_m * np.minimum(1 / cos - 1, 5)
        + r.leaf_flutter_m * h.foliage
    )
    rng_m = rng_m + sigma * rng.standard_normal((rows, cols))
    drop = np.full((rows, cols), r.dropout_prob)
    if r.weak_echo_dropout:
        # Lidar equation for a Lambertian surface: echo power ~ reflectivity cos(incidence) /
        # r^2. Half the echoes are lost at the power of a 10 % target seen head-on at the
        # sensor's maximum range, and the loss is steep around it. So a beam 1 deg below the
        # horizon of a sensor 1 m up, meeting the floor 57 m away at 1 deg of grazing, returns
        # nothing, while the floor at 11-19 m (3-5 deg) does: without this the far, grazing
        # floor rings drew sharp arcs that pull point-to-point ICP to their own motion.
        with np.errstate(divide="ignore", invalid="ignore"):
            q = (h.reflectivity * cos / 0.1) * (sensor.max_range_m / rng_m) ** 2
        drop = drop + (1 - drop) / (1 + np.where(np.isfinite(q), q, np.inf) ** 3)
    rng_m[rng.random((rows, cols)) < drop] = np.inf
    rng_m[(rng_m < sensor.min_range_m) | (rng_m > sensor.max_range_m)] = np.inf
    fade = 1.0 / (1.0 + (np.where(np.isfinite(rng_m), rng_m, 0) / 80.0) ** 2)
    inten = h.reflectivity * (0.4 + 0.6 * cos) * fade
    inten *= 1 + r.intensity_noise * rng.standard_normal((rows, cols))
    return rng_m, np.clip(inten, 0, 1)


def sweep_rays(rays: SensorRays, r: Realism, rng: np.random.Generator) -> SensorRays:
    """The beams of one sweep: with firing_phase_jitter, turned by a uniform fraction of one
    column step (drawn from the sweep's rng)."""
    if not r.firing_phase_jitter:
        return rays
    step = 2 * np.pi / rays.shape[1]
    return rays.turned(float(rng.uniform(-0.5, 0.5)) * step)


def wheel_relief(r: Realism, seed: int):
    """The soil's relief (floor_height without the grass, which the wheels press down) as a
    function of world (x, y), for the wheels to ride; None when they ride a smooth floor."""
    if not r.ride_relief or r.floor_relief_m <= 0:
        return None
    soil = dataclasses.replace(r, grass_height_m=0.0, grass_cover=0.0)
    return lambda x, y: floor_height(soil, x, y, seed)


def world_seed(seed: int) -> int:
    """The scene's one seed for what is fixed in the world (leaves, floor, mixed pixels); the
    sweeps draw their noise from streams of their own."""
    return int(np.random.default_rng([seed, 3]).integers(0, 2**63))


def measure_sweep(
    prims, ground, rays: SensorRays, origins, rotations, r: Realism, rng, world_seed: int
) -> tuple[SensorRays, Hits, np.ndarray, np.ndarray]:
    """One sweep as the sensor reports it: its beams (sweep_rays), what they hit in the fixed
    world (raycast.cast), and the measured ranges and intensities (apply)."""
    rays_k = sweep_rays(rays, r, rng)
    hits = cast(prims, ground, rays_k, origins, rotations, world_seed, r.porous_foliage)
    rng_m, inten = apply(hits, rays_k, r, rng, world_seed)
    return rays_k, hits, rng_m, inten
