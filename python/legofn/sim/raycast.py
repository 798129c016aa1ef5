"""Vectorised ray casting of one sweep against the ground and the scene's primitives.

Culling: each primitive's horizontal circle and z extent give an azimuth span and an elevation
span as seen from the sensor; only the rays of the range-image window inside both spans are
tested (padded by the sensor's tilt, its yaw change and its travel during the sweep). The ray
casting is exact for each candidate pair; the nearest hit per ray wins.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn.sensors import SensorPreset
from legofn.sim.ground import Ground
from legofn.sim.scene import GROUND, Prims


@dataclasses.dataclass
class SensorRays:
    """Beam geometry of a spinning LiDAR: row = beam (ascending elevation), column = firing."""

    elevation_rad: np.ndarray  # (rows,)
    azimuth_rad: np.ndarray  # (cols,), decreasing: the head spins clockwise seen from above
    dirs: np.ndarray  # (rows, cols, 3) unit vectors in the sensor frame
    column_time_s: np.ndarray  # (cols,) time of each firing since the sweep start
    min_range_m: float
    max_range_m: float
    period_s: float

    @staticmethod
    def from_preset(p: SensorPreset) -> SensorRays:
        el = p.vertical_angles_rad
        # The sweep starts behind the sensor (azimuth pi) and turns clockwise, as Velodynes do.
        az = np.pi - 2 * np.pi * (np.arange(p.columns) + 0.5) / p.columns
        ce = np.cos(el)[:, None]
        dirs = np.stack(
            [
                ce * np.cos(az)[None],
                ce * np.sin(az)[None],
                np.broadcast_to(np.sin(el)[:, None], (len(el), len(az))),
            ],
            -1,
        )
        t = p.scan_period_s * np.arange(p.columns) / p.columns
        return SensorRays(el, az, dirs, t, p.min_range_m, p.max_range_m, p.scan_period_s)

    @property
    def shape(self) -> tuple[int, int]:
        return self.dirs.shape[:2]


@dataclasses.dataclass
class Hits:
    """Per ray (rows, cols): range (inf = no return), label, reflectivity, cosine of the
    incidence angle, whether it came from porous foliage, and the ground-only range."""

    range_m: np.ndarray
    label: np.ndarray
    reflectivity: np.ndarray
    cos_incidence: np.ndarray
    foliage: np.ndarray


def cast(
    prims: list[Prims],
    ground: Ground,
    sensor: SensorRays,
    origins: np.ndarray,
    rotations: np.ndarray,
    rng: np.random.Generator,
    porous: bool = True,
) -> Hits:
    """Casts every beam of one sweep; origins (cols, 3) and rotations (cols, 3, 3) are the
    sensor pose at each column's firing time (equal for all columns without motion distortion).
    The C++ caster (legofn._core); tests/unit/sim_oracle.py holds the numpy reference it is
    checked against."""
    return _cast_cpp(prims, ground, sensor, origins, rotations, rng, porous)


def _cast_cpp(prims, ground, sensor, origins, rotations, rng, porous) -> Hits:
    from legofn._core import sim_cast_sweep

    rows, cols = sensor.shape
    rng_m, set_, idx, cos_inc, foliage = sim_cast_sweep(
        [(p.kind, p.center, p.size, p.yaw_rad, p.density_per_m) for p in prims],
        ground.heights_m,
        float(ground.origin_xy_m[0]),
        float(ground.origin_xy_m[1]),
        ground.cell_m,
        sensor.elevation_rad,
        sensor.azimuth_rad,
        np.ascontiguousarray(origins, dtype=float),
        np.ascontiguousarray(rotations, dtype=float).reshape(-1, 9),
        sensor.min_range_m,
        sensor.max_range_m,
        porous,
        int(rng.integers(0, 2**63)),
    )
    label = np.full(rows * cols, GROUND, dtype=np.uint32)
    refl = np.full(rows * cols, 0.25)
    for k, p in enumerate(prims):
        sel = set_ == k
        label[sel] = p.label[idx[sel]]
        refl[sel] = p.reflectivity[idx[sel]]
    shape = (rows, cols)
    return Hits(
        rng_m.reshape(shape),
        label.reshape(shape),
        refl.reshape(shape),
        cos_inc.reshape(shape),
        foliage.reshape(shape).astype(bool),
    )
