"""Named scenarios modelled on the paper's test scenes: scene layout plus the driven path."""

from __future__ import annotations

import dataclasses

import numpy as np

from legofn.sim.ground import Ground
from legofn.sim.orchard import Block, aisle_actors, structures_around, tree_prims
from legofn.sim.paths import add_weave, join, smooth, time_path
from legofn.sim.realism import Realism
from legofn.sim.scene import BOX, CYLINDER, STRUCTURE, Prims, Scene
from legofn.sim.trajectory import Trajectory, drive_on_ground


@dataclasses.dataclass
class Plan:
    """What a scenario drives: orchard blocks and a planar path with its driving style."""

    blocks: list[Block]
    path_xy: np.ndarray
    speed_mps: float
    slope: tuple[float, float] = (0.01, 0.004)
    bump_scale: float = 1.0  # multiplies Realism.ground_bumps_m (scene2 is flat and smooth)
    weave_m: float = 0.0
    stops: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    people: int = 2
    structures: int = 4


def _demo() -> Plan:
    b = Block(4, 15.0)
    path = join(
        [
            b.aisle(2, True, x_from=2.0),
            b.headland_turn(2, 3, True),
            b.aisle(3, False),
            b.headland_turn(3, 2, False),
            b.aisle(2, True, x_to=12.0),
        ]
    )
    return Plan([b], path, 1.45)


def _scene1(row_m: float = 50.0, x_to: float = 15.0) -> Plan:
    """Out in aisle 2, back in aisle 4 (one row skipped in each headland turn, slow), and into
    aisle 2 again: one loop at the end."""
    b = Block(6, row_m)
    path = join(
        [
            b.aisle(2, True, x_from=1.0),
            b.headland_turn(2, 4, True, 4.0),
            b.aisle(4, False),
            b.headland_turn(4, 2, False, 4.0),
            b.aisle(2, True, x_to=x_to),
        ]
    )
    return Plan([b], path, 0.82)


def _scene2() -> Plan:
    b = Block(8, 50.0)
    aisles = [1, 2, 3, 4, 5, 6]
    s = b.serpentine(aisles)
    back = b.to_world(
        np.array([[-2.0, 5.5 * 4.5], [-6.0, 5.5 * 4.5], [-6.0, 0.5 * 4.5], [-2.0, 0.5 * 4.5]])
    )
    path = join([s, back, b.aisle(1, True, x_to=15.0)])
    return Plan([b], path, 0.95, slope=(0.0, 0.0), bump_scale=0.25)


def _scene3(
    row_m: float = 36.0,
    x_to: float = 14.0,
    first_stop_s: float = 20.0,
    stop_every_s: float = 45.0,
    stop_durations_s=(3.0, 5.0, 2.0, 4.0, 3.0),
) -> Plan:
    """The same two-aisle lap twice and into aisle 2 again, weaving, with stops: many loops."""
    b = Block(5, row_m)
    lap = [
        b.aisle(2, True),
        b.headland_turn(2, 3, True),
        b.aisle(3, False),
        b.headland_turn(3, 2, False),
    ]
    path = join([*lap, *lap, b.aisle(2, True, x_to=x_to)])
    starts = first_stop_s + stop_every_s * np.arange(len(stop_durations_s))
    stops = [(float(s), float(d)) for s, d in zip(starts, stop_durations_s, strict=True)]
    return Plan([b], path, 1.3, weave_m=0.15, stops=stops, people=3)


def _farm() -> Plan:
    a = Block(8, 80.0, origin_xy=(0.0, 0.0))
    b = Block(8, 80.0, origin_xy=(150.0, 0.0))
    c = Block(6, 70.0, origin_xy=(150.0, 60.0), bend_m=1.0)
    road_s, road_n = -12.0, 100.0
    ya = lambda k: (k - 0.5) * 4.5  # noqa: E731
    path = join(
        [
            a.aisle(2, True, x_from=2.0),
            a.headland_turn(2, 3, True),
            a.aisle(3, False),
            np.array([[-8.0, ya(3)], [-8.0, road_s], [142.0, road_s], [142.0, ya(2)]]),
            b.serpentine([2, 3, 4, 5]),
            np.array([[142.0, ya(5)], [142.0, 60 + ya(1)]]),
            c.serpentine([1, 2, 3]),
            np.array([[224.0, 60 + ya(3)], [230.0, road_n], [-10.0, road_n], [-10.0, ya(2)]]),
            a.aisle(2, True, x_to=30.0),
        ]
    )
    return Plan([a, b, c], path, 1.5, people=2, structures=8)


SCENARIOS = {"demo": _demo, "scene1": _scene1, "scene2": _scene2, "scene3": _scene3, "farm": _farm}


# Cut-down scenes for CI: each keeps its full scene's block layout, driving style
# (speed, weave, stops, headland turns) and loops, with shorter rows so that a run of every
# few sweeps is a couple of hundred scans.


def _scene1_short() -> Plan:
    """scene1 with 20 m rows."""
    return _scene1(20.0, 12.0)


def _scene3_short() -> Plan:
    """scene3 with 14 m rows and three stops."""
    return _scene3(14.0, 8.0, 15.0, 30.0, (3.0, 4.0, 2.0))


def _farm_short() -> Plan:
    """The farm's character on two 14 m blocks: a north block reached from the south one by the
    west headland road, and back down the same road into the first aisle (loops in the road and
    in the aisle). The farm's open 150 m field crossing is left out."""
    a = Block(4, 14.0, origin_xy=(0.0, 0.0))
    b = Block(4, 14.0, origin_xy=(0.0, 24.0), bend_m=1.0)
    ya = lambda k: (k - 0.5) * 4.5  # noqa: E731
    road_x = -6.0
    path = join(
        [
            a.aisle(2, True, x_from=2.0),
            a.headland_turn(2, 3, True),
            a.aisle(3, False),
            np.array([[road_x, ya(3)], [road_x, 24.0 + ya(1)]]),
            b.serpentine([1, 2]),
            np.array([[road_x, 24.0 + ya(2)], [road_x, ya(2)]]),
            a.aisle(2, True, x_to=10.0),
        ]
    )
    return Plan([a, b], path, 1.5, people=2, structures=6)


SCENARIOS.update(
    {"scene1-short": _scene1_short, "scene3-short": _scene3_short, "farm-short": _farm_short}
)


def orchard_scene(
    rng: np.random.Generator,
    plan: Plan,
    realism: Realism,
    drive_xy: np.ndarray,
    base: Ground | None = None,
) -> Scene:
    """The orchard of `plan` with everything kept at least 1 m away from the driven path."""
    corners = np.concatenate([b.corners() for b in plan.blocks] + [drive_xy])
    lo, hi = corners.min(0) - 45, corners.max(0) + 45
    ground = Ground.generate(
        rng,
        (lo[0], lo[1], hi[0], hi[1]),
        plan.slope,
        realism.ground_bumps_m * plan.bump_scale,
        15.0,
        realism.ground_roughness_m,
        base=base,
    )
    sparse = drive_xy[:: max(len(drive_xy) // 4000, 1)]

    def clear(xy: np.ndarray, dist: float) -> np.ndarray:
        keep = np.ones(len(xy), dtype=bool)
        for i in range(0, len(xy), 256):
            d = np.linalg.norm(xy[i : i + 256, None] - sparse[None], axis=2).min(1)
            keep[i : i + 256] = d > dist
        return keep

    trunks, crowns, posts = [], [], []
    for b in plan.blocks:
        xy = b.trees(rng)
        xy = xy[clear(xy, 1.2)]
        yaw = np.full(len(xy), b.yaw_rad)
        t, c = tree_prims(rng, xy, ground.height(xy[:, 0], xy[:, 1]), yaw, clones=b.clones)
        trunks.append(t)
        crowns.append(c)
        pe = b.end_posts()
        pe = pe[clear(pe, 0.8)]
        posts.append(
            Prims.make(
                CYLINDER,
                np.column_stack([pe, ground.height(pe[:, 0], pe[:, 1]) - 0.2]),
                np.column_stack(
                    [np.full(len(pe), 0.06), np.full(len(pe), 0.06), np.full(len(pe), 2.8)]
                ),
                0,
                STRUCTURE,
                0.4,
            )
        )
    boxes, cyls = structures_around(
        rng, np.concatenate([b.corners() for b in plan.blocks]), ground, plan.structures, sparse
    )
    actors = []
    for i, b in enumerate(plan.blocks):
        actors += aisle_actors(rng, b, sparse, plan.people if i == 0 else 1, vehicle=i == 0)
    empty_box = Prims.make(BOX, np.zeros((0, 3)), np.zeros((0, 3)))
    crowns_all = Prims.concat(crowns)
    return Scene(
        ground,
        Prims.concat(trunks + posts + cyls),
        Prims.concat([empty_box, *boxes]),
        crowns_all,
        actors,
        rng.uniform(0, 2 * np.pi, len(crowns_all)),
        "orchard",
    )


def build(
    name: str, rng: np.random.Generator, realism: Realism, mount_height_m: float, relief=None
) -> tuple[Scene, Trajectory, dict]:
    """The scene and the drive; `relief` is what the wheels ride (realism.wheel_relief)."""
    plan = SCENARIOS[name]()
    xy = smooth(plan.path_xy, 1.0)
    xy = add_weave(xy, rng, plan.weave_m, 6.0)
    scene = orchard_scene(rng, plan, realism, xy)
    t, p, yaw = time_path(xy, plan.speed_mps, stops=plan.stops)
    traj = drive_on_ground(t, p, yaw, scene.ground, mount_height_m, relief)
    info = {
        "blocks": [dataclasses.asdict(b) for b in plan.blocks],
        "speed_mps": plan.speed_mps,
        "weave_m": plan.weave_m,
        "stops": plan.stops,
    }
    return scene, traj, info
