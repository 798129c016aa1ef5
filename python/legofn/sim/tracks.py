"""Scenes around a recorded trajectory file: an orchard fitted to the track, or a town."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.sim import scenarios
from legofn.sim.geometry import quat_to_matrix
from legofn.sim.ground import Ground
from legofn.sim.orchard import Block
from legofn.sim.realism import Realism
from legofn.sim.scene import Scene
from legofn.sim.town import town_scene
from legofn.sim.trajectory import Trajectory, drive_on_ground, headings_from_motion, read_track


def draped_ground(
    xy: np.ndarray, z: np.ndarray, pad_m: float = 60.0, cell_m: float = 2.0
) -> Ground:
    """Ground heights that follow a trajectory: each cell takes the height of the nearest
    track sample, then Jacobi smoothing so that slopes are gentle between distant tracks."""
    lo, hi = xy.min(0) - pad_m, xy.max(0) + pad_m
    nx, ny = (np.ceil((hi - lo) / cell_m) + 2).astype(int)
    gx, gy = np.meshgrid(
        lo[0] + cell_m * np.arange(nx), lo[1] + cell_m * np.arange(ny), indexing="ij"
    )
    cells = np.column_stack([gx.ravel(), gy.ravel()])
    step = max(len(xy) // 1500, 1)
    sx, sz = xy[::step], z[::step]
    h = np.empty(len(cells))
    for i in range(0, len(cells), 2048):
        d = np.linalg.norm(cells[i : i + 2048, None] - sx[None], axis=2)
        h[i : i + 2048] = sz[np.argmin(d, 1)]
    h = h.reshape(nx, ny)
    for _ in range(30):
        p = np.pad(h, 1, mode="edge")
        h = 0.2 * (p[1:-1, 1:-1] + p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:])
    return Ground(h, lo.astype(float), cell_m)


def _fit_block(xy: np.ndarray) -> Block:
    """Tree rows along the track's main direction, laterally placed between its passes."""
    c = xy.mean(0)
    w, v = np.linalg.eigh(np.cov((xy - c).T))
    axis = v[:, np.argmax(w)]
    yaw = float(np.arctan2(axis[1], axis[0]))
    along = (xy - c) @ axis
    lat = (xy - c) @ np.array([-axis[1], axis[0]])
    best = None
    for spacing in np.arange(3.5, 6.01, 0.25):
        for phase in np.linspace(0, spacing, 24, endpoint=False):
            d = np.abs((lat - phase + spacing / 2) % spacing - spacing / 2)
            cost = np.mean(d < 1.0) + 0.002 * spacing
            if best is None or cost < best[0]:
                best = (cost, spacing, phase)
    _, spacing, phase = best
    k0 = np.floor((lat.min() - phase) / spacing)
    k1 = np.ceil((lat.max() - phase) / spacing)
    a0, a1 = along.min() + 6.0, along.max() - 6.0
    if a1 - a0 < 5:
        raise InputError(None, "trajectory too short to fit orchard rows along it")
    origin = c + a0 * axis + (phase + k0 * spacing) * np.array([-axis[1], axis[0]])
    return Block(
        int(k1 - k0) + 1,
        float(a1 - a0),
        float(spacing),
        origin_xy=tuple(origin),
        yaw_rad=yaw,
        bend_m=0.0,
    )


def build(
    scenario: str,
    path: str | Path,
    rng: np.random.Generator,
    realism: Realism,
    mount_height_m: float,
    relief=None,
) -> tuple[Scene, Trajectory, dict]:
    tr = read_track(path)
    if len(tr.times_s) < 2:
        raise InputError(path, "trajectory has fewer than two poses")
    info = {"trajectory_format": tr.format, "trajectory_poses": len(tr.times_s)}
    if tr.quats is None:
        # Positions only (GNSS): a ground vehicle heading where it drives, on draped terrain.
        xy, yaw = headings_from_motion(tr.times_s, tr.positions[:, :2])
        base = draped_ground(xy, tr.positions[:, 2])
        t = np.arange(tr.times_s[0], tr.times_s[-1], 0.01)
        xy100 = np.column_stack(
            [np.interp(t, tr.times_s, xy[:, 0]), np.interp(t, tr.times_s, xy[:, 1])]
        )
        yaw100 = np.interp(t, tr.times_s, yaw)
        drive = xy
    else:
        r = quat_to_matrix(tr.quats)
        contact = tr.positions - mount_height_m * r[:, :, 2]
        base = draped_ground(contact[:, :2], contact[:, 2])
        drive = tr.positions[:, :2]
    if scenario == "town":
        flat = dataclasses.replace(realism, ground_bumps_m=0.3 * realism.ground_bumps_m)
        ground = Ground.generate(
            rng,
            tuple(np.concatenate([drive.min(0) - 55, drive.max(0) + 55])),
            (0, 0),
            flat.ground_bumps_m,
            15.0,
            flat.ground_roughness_m,
            cell_m=1.0,
            base=base,
        )
        scene = town_scene(rng, _thin(drive, 1.0), ground)
    else:
        plan = scenarios.Plan([_fit_block(drive)], drive, 1.0, slope=(0.0, 0.0))
        scene = scenarios.orchard_scene(rng, plan, realism, _thin(drive, 0.5), base=base)
    if tr.quats is None:
        traj = drive_on_ground(t, xy100, yaw100, scene.ground, mount_height_m, relief)
    else:
        traj = Trajectory(tr.times_s, tr.positions, tr.quats)
    return scene, traj, info


def _thin(xy: np.ndarray, step_m: float) -> np.ndarray:
    """Samples at least step_m apart (keeps long recordings cheap to test clearances against)."""
    keep = [0]
    for i in range(1, len(xy)):
        if np.linalg.norm(xy[i] - xy[keep[-1]]) >= step_m:
            keep.append(i)
    return xy[keep]
