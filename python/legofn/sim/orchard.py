"""Orchard blocks: slightly curved tree rows with jittered, sometimes missing trees, trellis end
posts, sheds and tanks around the field, people in aisles and a vehicle on a side track."""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn.sim.paths import join, line
from legofn.sim.scene import BOX, CANOPY, CYLINDER, ELLIPSOID, STRUCTURE, TRUNK, Actor, Prims


@dataclasses.dataclass
class Block:
    """Tree rows along the block's x axis from 0 to row_length_m, row j at y = j * spacing,
    bent sideways by bend_m * sin(pi x / L); placed in the world at origin_xy, rotated by yaw."""

    n_rows: int
    row_length_m: float
    row_spacing_m: float = 4.5
    tree_spacing_m: float = 2.5
    origin_xy: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    bend_m: float = 0.6
    jitter_m: float = 0.2
    missing_prob: float = 0.05
    clones: bool = False  # every tree the same shape (with jitter 0 and no gaps: a periodic block)

    def to_world(self, xy: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        return np.asarray(self.origin_xy) + xy @ np.array([[c, s], [-s, c]])

    def bend(self, x: np.ndarray) -> np.ndarray:
        return self.bend_m * np.sin(np.pi * np.clip(x, 0, self.row_length_m) / self.row_length_m)

    def aisle(
        self, a: int, forward: bool, overshoot_m: float = 2.0, x_from=None, x_to=None
    ) -> np.ndarray:
        """Drive line of aisle a (between rows a-1 and a; 0 and n_rows are outside) in world xy."""
        x0 = -overshoot_m if x_from is None else x_from
        x1 = self.row_length_m + overshoot_m if x_to is None else x_to
        if not forward:
            x0, x1 = x1, x0
        x = line([x0, 0], [x1, 0])[:, 0]
        return self.to_world(np.stack([x, (a - 0.5) * self.row_spacing_m + self.bend(x)], 1))

    def headland_turn(self, a: int, b: int, at_end: bool, reach_m: float = 3.0) -> np.ndarray:
        """U-turn in the headland from aisle a to aisle b (smoothed into a curve later)."""
        x = self.row_length_m + 2.0 if at_end else -2.0
        xr = x + (reach_m if at_end else -reach_m)
        ya, yb = (a - 0.5) * self.row_spacing_m, (b - 0.5) * self.row_spacing_m
        return self.to_world(np.array([[x, ya], [xr, ya], [xr, yb], [x, yb]], dtype=float))

    def serpentine(self, aisles: list[int], first_forward: bool = True) -> np.ndarray:
        parts, fwd = [], first_forward
        for i, a in enumerate(aisles):
            parts.append(self.aisle(a, fwd))
            if i + 1 < len(aisles):
                parts.append(self.headland_turn(a, aisles[i + 1], at_end=fwd))
            fwd = not fwd
        return join(parts)

    def trees(self, rng: np.random.Generator) -> np.ndarray:
        """World xy of the trees that are present."""
        out = []
        n = int(self.row_length_m / self.tree_spacing_m) + 1
        for j in range(self.n_rows):
            x = np.arange(n) * self.tree_spacing_m + rng.normal(0, self.jitter_m, n)
            x = np.clip(x, 0, self.row_length_m)
            y = j * self.row_spacing_m + self.bend(x) + rng.normal(0, 0.3 * self.jitter_m, n)
            keep = rng.random(n) >= self.missing_prob
            out.append(self.to_world(np.stack([x, y], 1))[keep])
        return np.concatenate(out)

    def end_posts(self) -> np.ndarray:
        y = np.arange(self.n_rows) * self.row_spacing_m
        ends = [
            np.stack([np.full_like(y, x), y + self.bend(np.full_like(y, x))], 1)
            for x in (-0.8, self.row_length_m + 0.8)
        ]
        return self.to_world(np.concatenate(ends))

    def corners(self) -> np.ndarray:
        l, w = self.row_length_m, (self.n_rows - 1) * self.row_spacing_m
        return self.to_world(np.array([[0, 0], [l, 0], [l, w], [0, w]], dtype=float))


def tree_prims(
    rng: np.random.Generator,
    xy: np.ndarray,
    ground_h: np.ndarray,
    row_yaw: np.ndarray,
    blobs: int = 4,
    clones: bool = False,
):
    """Trunks (cylinders) and crowns (clusters of porous ellipsoids) of trees at xy; with
    `clones` every tree has the same shape (its leaves still differ: they are hashed by place)."""
    n = len(xy)
    if clones and n > 0:
        one = tree_prims(rng, np.zeros((1, 2)), np.zeros(1), np.zeros(1), blobs)
        return tuple(_tile(p, xy, ground_h, row_yaw) for p in one)
    trunk_r = rng.uniform(0.05, 0.11, n)
    crown_base = rng.uniform(0.4, 0.7, n)
    trunks = Prims.make(
        CYLINDER,
        np.column_stack([xy, ground_h - 0.2]),
        np.column_stack([trunk_r, trunk_r, crown_base + 1.0]),
        0,
        TRUNK,
        rng.uniform(0.25, 0.4, n),
    )
    k = n * blobs
    centre = np.repeat(np.column_stack([xy, ground_h + crown_base + 0.9]), blobs, 0)
    yaw = np.repeat(row_yaw, blobs) + rng.normal(0, 0.2, k)
    along = rng.uniform(-0.7, 0.7, k)
    centre[:, 0] += along * np.cos(yaw) + rng.normal(0, 0.15, k)
    centre[:, 1] += along * np.sin(yaw) + rng.normal(0, 0.15, k)
    centre[:, 2] += rng.uniform(-0.3, 1.1, k)
    size = np.column_stack(
        [rng.uniform(0.8, 1.2, k), rng.uniform(0.5, 0.8, k), rng.uniform(0.7, 1.0, k)]
    )
    crowns = Prims.make(
        ELLIPSOID, centre, size, yaw, CANOPY, rng.uniform(0.35, 0.55, k), rng.uniform(2.0, 4.0, k)
    )
    return trunks, crowns


def _tile(one: Prims, xy: np.ndarray, ground_h: np.ndarray, row_yaw: np.ndarray) -> Prims:
    """The primitives of one tree at the origin copied to every tree at xy, turned by its row's
    yaw and standing on its ground height."""
    k = len(one)
    yaw = np.repeat(row_yaw, k)
    c, s = np.cos(yaw), np.sin(yaw)
    x, y, z = (np.tile(one.center[:, i], len(xy)) for i in range(3))
    centre = np.column_stack(
        [
            c * x - s * y + np.repeat(xy[:, 0], k),
            s * x + c * y + np.repeat(xy[:, 1], k),
            z + np.repeat(ground_h, k),
        ]
    )

    def tile(v):
        return np.tile(v, (len(xy),) + (1,) * (v.ndim - 1))

    return Prims(
        one.kind,
        centre,
        tile(one.size),
        tile(one.yaw_rad) + yaw,
        tile(one.label),
        tile(one.reflectivity),
        tile(one.density_per_m),
    )


def structures_around(
    rng: np.random.Generator, corners: np.ndarray, ground, count: int, clear_xy: np.ndarray
):
    """Sheds, containers (boxes) and water tanks (cylinders) 8-25 m outside the field's bounding
    box, away from the driving path clear_xy."""
    lo, hi = corners.min(0), corners.max(0)
    boxes, cyls = [], []
    tries = 0
    while len(boxes) + len(cyls) < count and tries < 200:
        tries += 1
        side = rng.integers(4)
        u = rng.uniform(0, 1)
        off = rng.uniform(8, 25)
        p = {
            0: [lo[0] - off, lo[1] + u * (hi[1] - lo[1])],
            1: [hi[0] + off, lo[1] + u * (hi[1] - lo[1])],
            2: [lo[0] + u * (hi[0] - lo[0]), lo[1] - off],
            3: [lo[0] + u * (hi[0] - lo[0]), hi[1] + off],
        }[int(side)]
        p = np.array(p)
        if len(clear_xy) and np.min(np.linalg.norm(clear_xy - p, axis=1)) < 10:
            continue
        z = float(ground.height(p[0], p[1]))
        if rng.random() < 0.25:
            r, hgt = rng.uniform(1.0, 2.0), rng.uniform(2.5, 4.0)
            cyls.append(
                Prims.make(CYLINDER, [p[0], p[1], z - 0.2], [[r, r, hgt + 0.2]], 0, STRUCTURE, 0.5)
            )
        else:
            half = [rng.uniform(2, 5), rng.uniform(1.5, 3.5), rng.uniform(1.2, 2.5)]
            boxes.append(
                Prims.make(
                    BOX,
                    [p[0], p[1], z + half[2] - 0.2],
                    [half],
                    rng.uniform(0, np.pi),
                    STRUCTURE,
                    rng.uniform(0.2, 0.6),
                )
            )
    return boxes, cyls


def aisle_actors(
    rng: np.random.Generator, block: Block, path_xy: np.ndarray, people: int, vehicle: bool
) -> list[Actor]:
    """People walking in aisles the robot does not use; a vehicle on a track beside the block."""
    actors = []
    for a in rng.permutation(block.n_rows + 1):
        if len(actors) >= people:
            break
        seg = block.aisle(int(a), True, overshoot_m=-2.0)
        if np.min(np.linalg.norm(path_xy[:, None] - seg[None, ::8], axis=2)) < 1.5:
            continue
        actors.append(
            Actor(
                f"person{len(actors)}",
                seg[0],
                seg[-1],
                rng.uniform(0.8, 1.4),
                rng.random(),
                np.array([0.5, 0.5, rng.uniform(1.6, 1.85)]),
                True,
                0.3,
            )
        )
    if vehicle:
        y = -2.0 * block.row_spacing_m
        seg = block.to_world(np.array([[-5.0, y], [block.row_length_m + 5.0, y]]))
        actors.append(
            Actor(
                "vehicle", seg[0], seg[1], 2.5, rng.random(), np.array([3.8, 1.7, 1.8]), False, 0.5
            )
        )
    return actors
