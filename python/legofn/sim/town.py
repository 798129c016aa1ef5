"""Town-like scene around a recorded trajectory (e.g. KITTI ground truth): buildings, parked
cars, poles and street trees beside the road, cars and pedestrians moving."""

from __future__ import annotations

import numpy as np

from legofn.sim.ground import Ground
from legofn.sim.orchard import tree_prims
from legofn.sim.scene import BOX, CYLINDER, STRUCTURE, Actor, Prims, Scene


def path_clearance(points: np.ndarray, path_xy: np.ndarray) -> np.ndarray:
    """Horizontal distance of each point to the nearest path sample."""
    out = np.empty(len(points))
    for i in range(0, len(points), 512):
        d = np.linalg.norm(points[i : i + 512, None] - path_xy[None], axis=2)
        out[i : i + 512] = d.min(1)
    return out


def _footprint(c: np.ndarray, yaw: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Corners, edge midpoints and centre of oriented rectangles, shape (n, 9, 2)."""
    u = np.array(
        [[-1, -1], [1, -1], [1, 1], [-1, 1], [0, -1], [1, 0], [0, 1], [-1, 0], [0, 0]], float
    )
    local = u[None] * half[:, None, :2]
    cy, sy = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    return c[:, None, :2] + np.stack(
        [cy * local[..., 0] - sy * local[..., 1], sy * local[..., 0] + cy * local[..., 1]], -1
    )


def _along(path_xy: np.ndarray, every_m: float, rng: np.random.Generator):
    """Stations along the path: positions, headings and left normals."""
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path_xy, axis=0), axis=1))])
    q = np.arange(every_m / 2, s[-1], every_m) + rng.uniform(-0.3, 0.3) * every_m
    q = q[(q > 0) & (q < s[-1])]
    p = np.stack([np.interp(q, s, path_xy[:, 0]), np.interp(q, s, path_xy[:, 1])], 1)
    d = np.stack([np.interp(q + 1, s, path_xy[:, 0]), np.interp(q + 1, s, path_xy[:, 1])], 1) - p
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return p, yaw, np.stack([-np.sin(yaw), np.cos(yaw)], 1)


def _place(rng, path_xy, every_m, lateral, half, clear_m, prob=1.0):
    """Oriented boxes beside the path on both sides, dropped where they come near the path."""
    p, yaw, n = _along(path_xy, every_m, rng)
    p = np.concatenate([p, p])
    yaw = np.concatenate([yaw, yaw])
    side = np.concatenate([np.ones(len(n)), -np.ones(len(n))])
    n = np.concatenate([n, n])
    k = len(p)
    lat = rng.uniform(*lateral, k)
    h = np.column_stack(
        [rng.uniform(*half[0], k), rng.uniform(*half[1], k), rng.uniform(*half[2], k)]
    )
    c = p + (side * (lat + h[:, 1]))[:, None] * n
    keep = rng.random(k) < prob
    fp = _footprint(c, yaw, h)
    keep &= path_clearance(fp.reshape(-1, 2), path_xy).reshape(k, 9).min(1) > clear_m
    return c[keep], yaw[keep], h[keep]


def town_scene(rng: np.random.Generator, path_xy: np.ndarray, ground: Ground) -> Scene:
    path = path_xy
    b_c, b_yaw, b_h = _place(rng, path, 16.0, (8.0, 13.0), ((4, 10), (3, 7), (2.5, 8)), 6.0)
    car_c, car_yaw, car_h = _place(
        rng, path, 7.0, (3.0, 3.5), ((2.1, 2.3), (0.85, 0.95), (0.7, 0.8)), 2.0, 0.35
    )
    z_b = ground.height(b_c[:, 0], b_c[:, 1])
    z_c = ground.height(car_c[:, 0], car_c[:, 1])
    boxes = Prims.make(
        BOX,
        np.column_stack([b_c, z_b + b_h[:, 2] - 0.5]),
        b_h + [0, 0, 0.5],
        b_yaw,
        STRUCTURE,
        rng.uniform(0.15, 0.6, len(b_c)),
    )
    cars = Prims.make(
        BOX,
        np.column_stack([car_c, z_c + car_h[:, 2] + 0.15]),
        car_h,
        car_yaw,
        STRUCTURE,
        rng.uniform(0.05, 0.8, len(car_c)),
    )
    pole_c, _, _ = _place(rng, path, 30.0, (5.0, 5.5), ((0.1, 0.1), (0.1, 0.1), (3, 3)), 3.0)
    poles = Prims.make(
        CYLINDER,
        np.column_stack([pole_c, ground.height(pole_c[:, 0], pole_c[:, 1]) - 0.2]),
        np.tile([0.12, 0.12, 6.5], (len(pole_c), 1)),
        0,
        STRUCTURE,
        0.5,
    )
    tree_c, tree_yaw, _ = _place(
        rng, path, 11.0, (6.0, 7.0), ((0.5, 0.5), (0.5, 0.5), (1, 1)), 4.0, 0.5
    )
    trunks, crowns = tree_prims(rng, tree_c, ground.height(tree_c[:, 0], tree_c[:, 1]), tree_yaw)
    crowns.center[:, 2] += 1.5  # street trees are taller than orchard trees
    trunks.size[:, 2] += 1.5
    actors = []
    p, yaw, n = _along(path, 60.0, rng)
    for i in rng.permutation(len(p))[:6]:
        d = np.array([np.cos(yaw[i]), np.sin(yaw[i])])
        if i % 2:
            a, b = p[i] - 1.8 * n[i] - 15 * d, p[i] - 1.8 * n[i] + 15 * d
            if path_clearance(np.linspace(a, b, 16), path).min() < 1.4:
                continue  # the road bends: the straight lane would cross it
            actors.append(
                Actor(
                    f"car{i}",
                    a,
                    b,
                    rng.uniform(4, 8),
                    rng.random(),
                    np.array([4.4, 1.8, 1.5]),
                    False,
                    0.5,
                )
            )
        else:
            a, b = p[i] + 5.0 * n[i] - 8 * d, p[i] + 5.0 * n[i] + 8 * d
            actors.append(
                Actor(
                    f"person{i}",
                    a,
                    b,
                    rng.uniform(0.9, 1.5),
                    rng.random(),
                    np.array([0.5, 0.5, 1.75]),
                    True,
                    0.3,
                )
            )
    return Scene(
        ground,
        Prims.concat([trunks, poles]),
        Prims.concat([boxes, cars]),
        crowns,
        actors,
        rng.uniform(0, 2 * np.pi, len(crowns)),
        "town",
    )
