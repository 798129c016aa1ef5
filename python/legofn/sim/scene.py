"""Scene description: ground, static primitives (trunks, crowns, structures) and moving actors.

Labels (also written as SemanticKITTI-style uint32 .label files):
0 ground (soil and grass), 1 trunk, 2 canopy (leaves), 3 structure (buildings, sheds, poles,
parked cars, tanks), 4 dynamic (people and vehicles that move).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn.sim.ground import Ground

GROUND, TRUNK, CANOPY, STRUCTURE, DYNAMIC = 0, 1, 2, 3, 4
LABEL_NAMES = {
    GROUND: "ground",
    TRUNK: "trunk",
    CANOPY: "canopy",
    STRUCTURE: "structure",
    DYNAMIC: "dynamic",
}

CYLINDER, BOX, ELLIPSOID = 0, 1, 2


@dataclasses.dataclass
class Prims:
    """Primitives of one kind.

    cylinder: center = base centre (x, y, z0), size = (radius, radius, height), vertical axis;
    box: center = box centre, size = half extents along its own x y z, rotated by yaw about z;
    ellipsoid: center, size = semi-axes, rotated by yaw; density_per_m > 0 makes it porous
    (a crown: beams stop at leaves at an exponentially distributed depth).
    """

    kind: int
    center: np.ndarray  # (n, 3)
    size: np.ndarray  # (n, 3)
    yaw_rad: np.ndarray  # (n,)
    label: np.ndarray  # (n,) uint32
    reflectivity: np.ndarray  # (n,) in [0, 1]
    density_per_m: np.ndarray  # (n,)

    @staticmethod
    def make(kind: int, center, size, yaw_rad=None, label=STRUCTURE, reflectivity=0.3, density=0.0):
        center = np.asarray(center, dtype=float).reshape(-1, 3)
        n = len(center)

        def full(v):
            return np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()

        return Prims(
            kind,
            center,
            np.asarray(size, dtype=float).reshape(n, 3),
            full(0.0 if yaw_rad is None else yaw_rad),
            np.broadcast_to(np.asarray(label, dtype=np.uint32), (n,)).copy(),
            full(reflectivity),
            full(density),
        )

    def __len__(self) -> int:
        return len(self.center)

    @staticmethod
    def concat(parts: list[Prims]) -> Prims:
        kinds = {p.kind for p in parts}
        assert len(kinds) == 1
        return Prims(
            parts[0].kind,
            *(
                np.concatenate([getattr(p, f.name) for p in parts])
                for f in dataclasses.fields(Prims)
                if f.name != "kind"
            ),
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Horizontal centre (n, 2), horizontal radius, lowest and highest z (for culling)."""
        if self.kind == CYLINDER:
            return (
                self.center[:, :2],
                self.size[:, 0],
                self.center[:, 2],
                self.center[:, 2] + self.size[:, 2],
            )
        r_xy = (
            np.hypot(self.size[:, 0], self.size[:, 1])
            if self.kind == BOX
            else self.size[:, :2].max(1)
        )
        return (
            self.center[:, :2],
            r_xy,
            self.center[:, 2] - self.size[:, 2],
            self.center[:, 2] + self.size[:, 2],
        )


@dataclasses.dataclass
class Actor:
    """A person or vehicle walking back and forth between two points at constant speed."""

    name: str
    start_xy: np.ndarray
    end_xy: np.ndarray
    speed_mps: float
    phase: float  # in [0, 1): where on the back-and-forth cycle it is at t = 0
    size_m: np.ndarray  # length, width, height
    is_person: bool
    reflectivity: float

    def state(self, t_s: float) -> tuple[np.ndarray, float]:
        """Horizontal position and heading at time t."""
        seg = self.end_xy - self.start_xy
        length = float(np.linalg.norm(seg))
        u = (self.phase + t_s * self.speed_mps / (2 * length)) % 1.0
        forward = u < 0.5
        s = 2 * u if forward else 2 - 2 * u
        yaw = float(np.arctan2(seg[1], seg[0])) + (0.0 if forward else np.pi)
        return self.start_xy + s * seg, yaw


@dataclasses.dataclass
class Scene:
    ground: Ground
    cylinders: Prims
    boxes: Prims
    crowns: Prims  # porous ellipsoids, swaying in the wind
    actors: list[Actor]
    sway_phase: np.ndarray  # (n_crowns,) wind phase per crown
    kind: str = "orchard"

    def actor_prims(self, t_s: float) -> tuple[Prims, Prims, list[dict]]:
        """Actors at time t as primitives (people: cylinders, vehicles: boxes) and their boxes."""
        cyl, box, out = [], [], []
        for i, a in enumerate(self.actors):
            xy, yaw = a.state(t_s)
            z0 = float(self.ground.height(xy[0], xy[1]))
            length, width, height = a.size_m
            if a.is_person:
                cyl.append(
                    Prims.make(
                        CYLINDER,
                        [xy[0], xy[1], z0 - 0.05],
                        [[width / 2, width / 2, height + 0.05]],
                        0,
                        DYNAMIC,
                        a.reflectivity,
                    )
                )
            else:
                box.append(
                    Prims.make(
                        BOX,
                        [xy[0], xy[1], z0 + height / 2],
                        [[length / 2, width / 2, height / 2]],
                        yaw,
                        DYNAMIC,
                        a.reflectivity,
                    )
                )
            out.append(
                {
                    "id": i,
                    "class": "person" if a.is_person else "vehicle",
                    "center_world": [float(xy[0]), float(xy[1]), z0 + height / 2],
                    "size": [float(length), float(width), float(height)],
                    "yaw_world": yaw,
                }
            )
        empty_c = Prims.make(CYLINDER, np.zeros((0, 3)), np.zeros((0, 3)))
        empty_b = Prims.make(BOX, np.zeros((0, 3)), np.zeros((0, 3)))
        return (
            Prims.concat([empty_c, *cyl]),
            Prims.concat([empty_b, *box]),
            out,
        )

    def swayed_crowns(self, t_s: float, amplitude_m: float, freq_hz: float = 0.4) -> Prims:
        """Crowns displaced by wind: each sways along x and y with its own phase."""
        if amplitude_m <= 0 or len(self.crowns) == 0:
            return self.crowns
        w = 2 * np.pi * freq_hz * t_s + self.sway_phase
        c = self.crowns.center.copy()
        # Taller (higher) blobs sway more, like a cantilever.
        scale = (
            amplitude_m * np.clip(c[:, 2] - self.ground.height(c[:, 0], c[:, 1]), 0.5, 4.0) / 2.5
        )
        c[:, 0] += scale * np.sin(w)
        c[:, 1] += 0.5 * scale * np.sin(1.7 * w + 1.0)
        return dataclasses.replace(self.crowns, center=c)
