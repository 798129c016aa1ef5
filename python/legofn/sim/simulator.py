"""simulate(): sweeps of a spinning LiDAR driven through a scene, with exact ground truth."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.sensors import load_preset
from legofn.sim import raycast, scenarios
from legofn.sim import realism as realism_mod
from legofn.sim.geometry import invert_poses, make_poses, matrix_to_quat, rot_z
from legofn.sim.realism import Realism
from legofn.sim.scene import LABEL_NAMES, Prims, Scene
from legofn.sim.trajectory import Trajectory


@dataclasses.dataclass
class Sequence:
    """A simulated sequence. Poses and boxes are in the first scan's sensor frame ("ref")."""

    scans: list[np.ndarray]  # (N, 4) float32 x y z intensity, sensor frame at each point's time
    times: np.ndarray  # (M,) sweep start times, s
    point_times: list[np.ndarray]  # (N,) float32 time of each point since its sweep start, s
    labels: list[np.ndarray]  # (N,) uint32, see legofn.sim.scene.LABEL_NAMES
    poses: np.ndarray  # (M, 4, 4) T_ref_lidar at each sweep start
    gnss: np.ndarray  # (M, 8) TUM rows t x y z qx qy qz qw: noisy positions, identity rotation
    revisits: np.ndarray  # (K, 2) scan index pairs (i, j), i < j, of true revisits
    boxes: list[list[dict]]  # moving objects per scan
    meta: dict
    scene: Scene
    trajectory: Trajectory  # in the scene's world frame
    T_world_ref: np.ndarray  # (4, 4) pose of the first scan in the scene's world frame

    def pose_at(self, t_s) -> np.ndarray:
        """T_ref_lidar at any time(s), e.g. sweep start + point time for de-skewing."""
        return invert_poses(self.T_world_ref) @ self.trajectory.matrix(t_s)


def find_revisits(
    positions: np.ndarray, times: np.ndarray, radius_m: float = 3.0, min_gap_s: float = 30.0
) -> np.ndarray:
    """For every scan j, the nearest earlier scan i within radius_m horizontally and at least
    min_gap_s earlier (and with the path having left that place in between)."""
    out = []
    xy = positions[:, :2]
    for j in range(len(xy)):
        earlier = np.flatnonzero(times <= times[j] - min_gap_s)
        if len(earlier) == 0:
            continue
        d = np.linalg.norm(xy[earlier] - xy[j], axis=1)
        k = int(np.argmin(d))
        if d[k] >= radius_m:
            continue
        i = int(earlier[k])
        # A standing vehicle does not revisit: it must have been farther away in between.
        if np.linalg.norm(xy[i:j] - xy[j], axis=1).max() > 2 * radius_m:
            out.append((i, j))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def _scan_indices(traj: Trajectory, period_s: float, frames: int | None, stride: int) -> np.ndarray:
    n = int(np.floor((traj.duration_s - period_s) / period_s)) + 1
    if stride < 1:
        raise InputError(None, f"--stride must be >= 1 (got {stride})")
    if frames is not None and frames < 1:
        raise InputError(None, f"--frames must be >= 1 (got {frames})")
    idx = np.arange(0, max(n, 0), stride)
    return idx if frames is None else idx[:frames]


def simulate(
    scenario: str = "demo",
    sensor: str = "rs16",
    seed: int = 0,
    frames: int | None = None,
    stride: int = 1,
    trajectory: str | Path | None = None,
    realism: Realism | str = "default",
    **realism_overrides,
) -> Sequence:
    """Simulates a sequence. `realism` is a Realism, "default", "ideal" (Realism.ideal_sensor)
    or "off" (Realism.off); keyword overrides set
    single effects (e.g. motion_distortion=False). Scan k depends only on (seed, k), so cut-down
    runs (frames, stride) reproduce the same scans as the full run."""
    if isinstance(realism, str):
        presets = {"default": Realism, "ideal": Realism.ideal_sensor, "off": Realism.off}
        if realism not in presets:
            raise InputError(None, f"unknown realism '{realism}' (default, ideal, off)")
        realism = presets[realism]()
    try:
        realism = realism.replace(**realism_overrides)
    except TypeError as e:
        raise InputError(None, str(e)) from None
    preset = load_preset(sensor)
    rays = raycast.SensorRays.from_preset(preset)
    rng = np.random.default_rng([seed, 0])
    world_seed = realism_mod.world_seed(seed)
    relief = realism_mod.wheel_relief(realism, world_seed)
    if trajectory is not None:
        from legofn.sim import tracks

        scene, traj, info = tracks.build(
            scenario, trajectory, rng, realism, preset.mount_height_m, relief
        )
    elif scenario in ("orchard", "town"):
        raise InputError(
            None, f"scenario '{scenario}' is built around a recorded path: give --trajectory"
        )
    elif scenario in scenarios.SCENARIOS:
        scene, traj, info = scenarios.build(scenario, rng, realism, preset.mount_height_m, relief)
    else:
        known = ", ".join([*scenarios.SCENARIOS, "orchard/town with --trajectory"])
        raise InputError(None, f"unknown scenario '{scenario}' (known: {known})")
    period = preset.scan_period_s
    idx = _scan_indices(traj, period, frames, stride)
    if len(idx) == 0:
        raise InputError(None, "the trajectory is shorter than one sweep")
    times = traj.times_s[0] + idx * period
    T_world = traj.matrix(times)
    T_ref_world = invert_poses(T_world[0])
    scans, ptimes, labels, boxes = [], [], [], []
    for n, (k, t0) in enumerate(zip(idx, times, strict=True)):
        r_k = np.random.default_rng([seed, 1, int(k)])
        col_t = t0 + rays.column_time_s if realism.motion_distortion else np.full(rays.shape[1], t0)
        rot, pos = traj.pose(col_t)
        cyl_a, box_a, bx = scene.actor_prims(t0 + 0.5 * period)
        prims = [
            Prims.concat([scene.cylinders, cyl_a]),
            Prims.concat([scene.boxes, box_a]),
            scene.swayed_crowns(t0, realism.wind_sway_m),
        ]
        # The foliage and the floor are fixed in the world: one leaf and floor seed per scene.
        rays_k, hits, rng_m, inten = realism_mod.measure_sweep(
            prims, scene.ground, rays, pos, rot, realism, r_k, world_seed
        )
        # Points in firing order (column by column), in the sensor frame at their firing time.
        ok = np.isfinite(rng_m).T
        xyz = (rays_k.dirs.transpose(1, 0, 2) * np.where(ok, rng_m.T, 0)[..., None])[ok]
        scans.append(np.column_stack([xyz, inten.T[ok]]).astype(np.float32))
        ptimes.append(np.broadcast_to(rays.column_time_s[:, None], ok.shape)[ok].astype(np.float32))
        labels.append(hits.label.T[ok].astype(np.uint32))
        boxes.append(_boxes_in_frames(bx, T_ref_world, invert_poses(T_world[n])))
    poses = T_ref_world @ T_world
    noise = np.random.default_rng([seed, 2]).normal(0, 1, (len(times), 3)) * np.array(
        [0.02, 0.02, 0.04]
    )
    gnss = np.column_stack(
        [times, poses[:, :3, 3] + noise, np.tile([0.0, 0.0, 0.0, 1.0], (len(times), 1))]
    )
    revisits = find_revisits(poses[:, :3, 3], times)
    meta = {
        "scenario": scenario,
        "sensor": preset.name,
        "seed": seed,
        "frames": frames,
        "stride": stride,
        "trajectory_file": None if trajectory is None else str(trajectory),
        "scans": len(times),
        "scan_period_s": period,
        "duration_s": float(times[-1] - times[0] + period),
        "path_length_m": float(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1).sum()),
        "realism": dataclasses.asdict(realism),
        "labels": {str(k): v for k, v in LABEL_NAMES.items()},
        "gnss_noise_std_m": [0.02, 0.02, 0.04],
        "revisit_radius_m": 3.0,
        "revisit_min_gap_s": 30.0,
        "scene": {"kind": scene.kind, **info},
        "coordinate_frames": "poses, boxes: first scan frame; points: frame at firing time",
    }
    return Sequence(
        scans, times, ptimes, labels, poses, gnss, revisits, boxes, meta, scene, traj, T_world[0]
    )


def _boxes_in_frames(
    boxes: list[dict], T_ref_world: np.ndarray, T_lidar_world: np.ndarray
) -> list[dict]:
    out = []
    for b in boxes:
        T_world_box = make_poses(rot_z(b["yaw_world"]), np.array(b["center_world"]))
        T_ref_box = T_ref_world @ T_world_box
        T_lidar_box = T_lidar_world @ T_world_box
        out.append(
            {
                "id": b["id"],
                "class": b["class"],
                "size": b["size"],
                "center": T_ref_box[:3, 3].tolist(),
                "yaw": float(np.arctan2(T_ref_box[1, 0], T_ref_box[0, 0])),
                "T_ref_box": T_ref_box.tolist(),
                "center_lidar": T_lidar_box[:3, 3].tolist(),
                "quat_ref_box": matrix_to_quat(T_ref_box[:3, :3]).tolist(),
            }
        )
    return out
