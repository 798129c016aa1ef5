"""Ray casting of one sweep against the ground and the scene's primitives, by the C++ caster
(`legofn::sim::castSweep`, cpp/src/sim/raycast.cpp). tests/unit/sim_oracle.py keeps a plain numpy
caster as the oracle that the tests check it against.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn._core import sim_cast_sweep as _core_cast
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
        t = p.scan_period_s * np.arange(p.columns) / p.columns
        return SensorRays(
            el, az, _directions(el, az), t, p.min_range_m, p.max_range_m, p.scan_period_s
        )

    def turned(self, phase_rad: float) -> SensorRays:
        """The same sweep with every firing phase_rad further round: a real head's spin is not
        locked to its firing clock, so each sweep fires at azimuths a fraction of a step off the
        last one's (the real VLP-16 recording: 0.07 deg between frames 0 and 10)."""
        az = self.azimuth_rad + phase_rad
        return dataclasses.replace(self, azimuth_rad=az, dirs=_directions(self.elevation_rad, az))

    @property
    def shape(self) -> tuple[int, int]:
        return self.dirs.shape[:2]


def _directions(el: np.ndarray, az: np.ndarray) -> np.ndarray:
    """(rows, cols, 3) unit beam directions in the sensor frame."""
    ce = np.cos(el)[:, None]
    return np.stack(
        [
            ce * np.cos(az)[None],
            ce * np.sin(az)[None],
            np.broadcast_to(np.sin(el)[:, None], (len(el), len(az))),
        ],
        -1,
    )


@dataclasses.dataclass
class Hits:
    """Per ray (rows, cols): range (inf = no return), label, reflectivity, cosine of the
    incidence angle, whether it came from porous foliage, the world point hit (rows, cols, 3;
    NaN for no return) and the ray's world direction (rows, cols, 3)."""

    range_m: np.ndarray
    label: np.ndarray
    reflectivity: np.ndarray
    cos_incidence: np.ndarray
    foliage: np.ndarray
    point_world: np.ndarray | None = None
    dir_world: np.ndarray | None = None


def cast(
    prims: list[Prims],
    ground: Ground,
    sensor: SensorRays,
    origins: np.ndarray,
    rotations: np.ndarray,
    leaf_seed: int,
    porous: bool = True,
) -> Hits:
    """Casts every beam of one sweep; origins (cols, 3) and rotations (cols, 3, 3) are the
    sensor pose at each column's firing time (equal for all columns without motion distortion).
    The crowns' leaves are a hash of (leaf_seed, primitive, leaf cell): keep the seed for a
    scene, and its foliage stays put from sweep to sweep."""
    rows, cols = sensor.shape
    rng_m, set_, idx, cos_inc, foliage = _core_cast(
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
        int(leaf_seed) % 2**63,
    )
    label = np.full(rows * cols, GROUND, dtype=np.uint32)
    refl = np.full(rows * cols, 0.25)
    for k, p in enumerate(prims):
        sel = set_ == k
        label[sel] = p.label[idx[sel]]
        refl[sel] = p.reflectivity[idx[sel]]
    shape = (rows, cols)
    rng_m = rng_m.reshape(shape)
    dirs = np.einsum("cij,rcj->rci", rotations, sensor.dirs)
    r = np.where(np.isfinite(rng_m), rng_m, np.nan)
    return Hits(
        rng_m,
        label.reshape(shape),
        refl.reshape(shape),
        cos_inc.reshape(shape),
        foliage.reshape(shape).astype(bool),
        origins[None] + r[..., None] * dirs,
        dirs,
    )
