"""Simulator: exact ray casting, ground truth consistent with the points, determinism, loops."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.sensors import load_preset
from legofn.sim import raycast, scenarios, simulate, write_kitti
from legofn.sim.geometry import invert_poses, make_poses, quat_to_matrix, rot_z, transform_points
from legofn.sim.ground import Ground
from legofn.sim.realism import Realism
from legofn.sim.scene import (
    BOX,
    CANOPY,
    CYLINDER,
    DYNAMIC,
    ELLIPSOID,
    GROUND,
    STRUCTURE,
    TRUNK,
    Prims,
)
from legofn.sim.simulator import find_revisits
from legofn.sim.trajectory import gnss_to_tum, read_track, write_tum
from sim_oracle import cast_numpy

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


def _flat_ground() -> Ground:
    return Ground(np.zeros((41, 41)), np.array([-10.0, -10.0]), 0.5)


def _cast(prims: list[Prims], preset: str = "vlp16") -> tuple[raycast.Hits, raycast.SensorRays]:
    rays = raycast.SensorRays.from_preset(load_preset(preset))
    cols = rays.shape[1]
    origins = np.tile([0.0, 0.0, 1.0], (cols, 1))
    rot = np.tile(np.eye(3), (cols, 1, 1))
    return raycast.cast(prims, _flat_ground(), rays, origins, rot, 0), rays


def test_ray_hits_known_cylinder_and_box_at_exact_range():
    cyl = Prims.make(CYLINDER, [[5.0, 0.3, -1.0]], [[0.5, 0.5, 4.0]], 0, TRUNK)
    box = Prims.make(BOX, [[0.0, 6.0, 1.0]], [[1.0, 0.5, 2.0]], 0.0, STRUCTURE)
    hits, rays = _cast([cyl, box])
    row = int(np.argmin(np.abs(rays.elevation_rad)))
    el = rays.elevation_rad[row]
    # Cylinder: the column looking closest to +x.
    c = int(np.argmin(np.abs(rays.azimuth_rad)))
    a = rays.azimuth_rad[c]
    along, perp = 5.0 * np.cos(a) + 0.3 * np.sin(a), -5.0 * np.sin(a) + 0.3 * np.cos(a)
    expected = (along - np.sqrt(0.25 - perp**2)) / np.cos(el)
    assert hits.range_m[row, c] == pytest.approx(expected, abs=1e-9)
    assert hits.label[row, c] == TRUNK
    # Box face at y = 5.5 seen straight to the left.
    c = int(np.argmin(np.abs(rays.azimuth_rad - np.pi / 2)))
    expected = 5.5 / (np.sin(rays.azimuth_rad[c]) * np.cos(el))
    assert hits.range_m[row, c] == pytest.approx(expected, abs=1e-9)
    assert hits.label[row, c] == STRUCTURE
    # Lowest beam behind the sensor meets the flat ground 1 m below.
    assert hits.range_m[0, 0] == pytest.approx(1.0 / np.sin(-rays.elevation_rad[0]), abs=1e-6)
    assert hits.label[0, 0] == GROUND


def test_porous_crown_returns_from_inside_and_lets_beams_through():
    crown = Prims.make(ELLIPSOID, [[4.0, 0.0, 1.0]], [[1.0, 1.0, 1.0]], 0, CANOPY, 0.4, 1.0)
    solid, rays = _cast([dataclass_copy(crown, density=0.0)])
    porous, _ = _cast([crown])
    inside = (solid.label == CANOPY) & np.isfinite(solid.range_m)
    assert inside.sum() > 50
    deeper = porous.range_m[inside] - solid.range_m[inside]
    assert np.all(deeper[np.isfinite(deeper)] >= -1e-9)
    assert np.mean(deeper[np.isfinite(deeper)]) > 0.2  # returns come from inside the crown
    assert np.mean(porous.label[inside] != CANOPY) > 0.05  # some beams pass through


def test_cpp_ray_caster_agrees_with_the_numpy_oracle_on_a_scene():
    seq = simulate("demo", seed=0, frames=1, stride=150, realism="off")
    sc = seq.scene
    rays = raycast.SensorRays.from_preset(load_preset("rs16"))
    rot, pos = seq.trajectory.pose(seq.times[0] + rays.column_time_s)
    prims = [sc.cylinders, sc.boxes, sc.crowns]
    hits = [
        raycast.cast(prims, sc.ground, rays, pos, rot, 0, False),
        cast_numpy(prims, sc.ground, rays, pos, rot, np.random.default_rng(0), False),
    ]
    fin = [np.isfinite(h.range_m) for h in hits]
    assert np.mean(fin[0] == fin[1]) > 0.999 and fin[0].sum() > 10000
    both = fin[0] & fin[1]
    assert np.quantile(np.abs(hits[0].range_m[both] - hits[1].range_m[both]), 0.999) < 1e-6
    assert np.mean(hits[0].label[both] == hits[1].label[both]) > 0.999


def dataclass_copy(p: Prims, density: float) -> Prims:
    return Prims(
        p.kind, p.center, p.size, p.yaw_rad, p.label, p.reflectivity, np.full(len(p), density)
    )


def _surface_distance(seq, pts_world: np.ndarray, label: int) -> np.ndarray:
    """Distance of world points to the nearest surface of the primitives carrying label."""
    sc = seq.scene
    if label == GROUND:
        return np.abs(pts_world[:, 2] - sc.ground.height(pts_world[:, 0], pts_world[:, 1]))
    best = np.full(len(pts_world), np.inf)
    for p in (sc.cylinders, sc.boxes, sc.crowns):
        for i in np.flatnonzero(p.label == label):
            rel = pts_world - p.center[i]
            if p.kind == CYLINDER:
                d = np.abs(np.hypot(rel[:, 0], rel[:, 1]) - p.size[i, 0])
                d[(rel[:, 2] < -1e-4) | (rel[:, 2] > p.size[i, 2] + 1e-4)] = np.inf
            else:
                loc = rel @ rot_z(p.yaw_rad[i])  # rows: R^T rel
                if p.kind == BOX:
                    gap = np.abs(loc) - p.size[i]
                    d = np.where(np.all(gap <= 1e-4, 1), np.abs(gap).min(1), np.inf)
                else:
                    d = np.abs(np.linalg.norm(loc / p.size[i], axis=1) - 1) * p.size[i].min()
            best = np.minimum(best, d)
    return best


@pytest.mark.parametrize("distortion", [False, True])
def test_points_transformed_by_true_pose_lie_on_scene_surfaces(distortion):
    seq = simulate(
        "demo",
        seed=3,
        frames=2,
        stride=120,
        realism="off",
        motion_distortion=distortion,
        wind_sway_m=0.0,
    )
    assert seq.meta["realism"]["motion_distortion"] is distortion
    for k, (scan, lab, pt) in enumerate(zip(seq.scans, seq.labels, seq.point_times, strict=True)):
        if distortion:
            T = seq.T_world_ref @ seq.pose_at(seq.times[k] + pt.astype(float))
        else:
            T = seq.T_world_ref @ seq.poses[k]
        world = transform_points(T, scan[:, :3].astype(float))
        for label in (GROUND, TRUNK, CANOPY, STRUCTURE):
            sel = lab == label
            assert sel.sum() > 20, label
            d = _surface_distance(seq, world[sel], label)
            # float32 storage of points 40 m away limits agreement to a few micrometres
            assert np.quantile(d, 0.999) < 2e-3, (label, float(np.max(d)))


def test_dynamic_points_lie_inside_their_boxes():
    seq = simulate("demo", seed=1, frames=4, stride=60, realism="off")
    n_dyn = 0
    for k, (scan, lab) in enumerate(zip(seq.scans, seq.labels, strict=True)):
        pts = transform_points(seq.poses[k], scan[lab == DYNAMIC, :3].astype(float))
        if len(pts) == 0:
            continue
        inside = np.zeros(len(pts), dtype=bool)
        for b in seq.boxes[k]:
            loc = transform_points(invert_poses(np.array(b["T_ref_box"])), pts)
            inside |= np.all(np.abs(loc) <= np.array(b["size"]) / 2 + 1e-3, 1)
        assert inside.all()
        n_dyn += len(pts)
    assert n_dyn > 50


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    outs = []
    for i, seed in enumerate([7, 7, 8]):
        seq = simulate("demo", seed=seed, frames=2, stride=100)
        outs.append(write_kitti(seq, tmp_path / f"run{i}"))
    files = sorted(p.relative_to(outs[0]) for p in outs[0].rglob("*") if p.is_file())
    assert {"poses.txt", "times.txt", "gnss.txt", "revisits.csv", "boxes.json", "meta.json"} <= {
        str(f) for f in files
    }
    assert (outs[0] / "velodyne" / "000001.bin").stat().st_size > 16 * 10000
    for f in files:
        assert (outs[0] / f).read_bytes() == (outs[1] / f).read_bytes(), f
    assert (outs[0] / "velodyne/000000.bin").read_bytes() != (
        outs[2] / "velodyne/000000.bin"
    ).read_bytes()


def test_cut_down_run_reproduces_scans_of_the_full_run():
    a = simulate("demo", seed=2, frames=3, stride=20)
    b = simulate("demo", seed=2, frames=2, stride=40)
    assert np.array_equal(a.scans[2], b.scans[1])
    assert np.allclose(a.poses[2], b.poses[1])


@pytest.mark.parametrize("name", list(scenarios.SCENARIOS))
def test_scenarios_with_loops_return_to_places_they_visited(name):
    rng = np.random.default_rng(0)
    _, traj, _ = scenarios.build(name, rng, Realism(), 1.0)
    t = np.arange(traj.times_s[0], traj.times_s[-1], 0.5)
    _, pos = traj.pose(t)
    pairs = find_revisits(pos, t)
    assert len(pairs) > 0
    gap_m = [np.linalg.norm(np.diff(pos[i : j + 1], axis=0), axis=1).sum() for i, j in pairs]
    away_m = [np.linalg.norm(pos[i:j, :2] - pos[j, :2], axis=1).max() for i, j in pairs]
    assert max(gap_m) > 40
    for i, j in pairs:
        assert np.linalg.norm(pos[i, :2] - pos[j, :2]) < 3.0
    if name == "farm":  # the two visits lie hundreds of metres of travel apart
        assert max(gap_m) > 500 and max(away_m) > 100


def test_kitti_camera_poses_become_lidar_frame_and_tum_round_trips(tmp_path):
    tr = read_track(DATA / "kitti-odometry-gt-poses" / "00.txt")
    assert np.allclose(tr.positions[0], 0) and np.allclose(tr.quats[0], [0, 0, 0, 1])
    step = tr.positions[20] - tr.positions[0]  # KITTI 00 starts by driving straight ahead
    assert step[0] > 5 * max(abs(step[1]), abs(step[2]))
    poses = make_poses(rot_z(np.linspace(0, 2, 30)), np.random.default_rng(0).normal(size=(30, 3)))
    write_tum(tmp_path / "t.txt", np.arange(30) * 0.1, poses)
    back = read_track(tmp_path / "t.txt")
    rel = invert_poses(poses[0]) @ poses
    assert np.allclose(back.positions, rel[:, :3, 3], atol=1e-6)


def test_gnss_track_drives_a_fitted_orchard():
    seq = simulate(
        "orchard",
        sensor="vlp16",
        seed=0,
        frames=2,
        stride=4000,
        trajectory=DATA / "orchard-vlp16-mtls" / "GNSS_Track_data_sample.txt",
    )
    assert seq.meta["scene"]["trajectory_format"] == "mtls-gnss"
    lab = np.concatenate(seq.labels)
    assert (lab == TRUNK).sum() > 100 and (lab == CANOPY).sum() > 1000
    assert len(seq.scans[0]) > 10000


def test_gnss_log_converts_to_tum(tmp_path):
    src = DATA / "orchard-vlp16-mtls" / "GNSS_Track_data_sample.txt"
    gnss_to_tum(src, tmp_path / "track.tum")
    raw, tum = read_track(src), read_track(tmp_path / "track.tum")
    assert tum.format == "tum" and len(tum.times_s) == len(raw.times_s)
    # Headings come from the motion: the forward axis points along the travelled direction.
    fwd = quat_to_matrix(tum.quats)[:, :2, 0]
    step = np.diff(tum.positions[:, :2], axis=0)
    moving = np.linalg.norm(step, axis=1) > 0.1
    cos = np.sum(fwd[1:][moving] * step[moving], 1) / np.linalg.norm(step[moving], axis=1)
    assert np.median(cos) > 0.95
    # Re-based on the first (rotated) pose: distances from the start are kept (2 s smoothing).
    d_tum = np.linalg.norm(tum.positions[:, :2], axis=1)
    d_raw = np.linalg.norm(raw.positions[:, :2], axis=1)
    assert np.abs(d_tum - d_raw).max() < 1.5


def test_town_scene_along_a_tum_trajectory(tmp_path):
    t = np.arange(0, 30, 0.1)
    yaw = np.where(t < 15, 0.0, (t - 15) * 0.1)
    xy = np.cumsum(np.stack([np.cos(yaw), np.sin(yaw)], 1) * 0.8, 0)
    poses = make_poses(rot_z(yaw), np.column_stack([xy, np.full(len(t), 1.7)]))
    write_tum(tmp_path / "drive.txt", t, poses)
    seq = simulate("town", sensor="hdl32", frames=2, stride=100, trajectory=tmp_path / "drive.txt")
    assert seq.scene.kind == "town" and len(seq.scene.boxes) > 10
    lab = np.concatenate(seq.labels)
    assert (lab == STRUCTURE).sum() > 2000 and (lab == GROUND).sum() > 2000
    assert np.allclose(seq.poses[1, :2, 3], xy[100] - xy[0], atol=1e-6)


def test_bad_inputs_raise_input_errors(tmp_path):
    with pytest.raises(InputError):
        simulate("nowhere", frames=1)
    with pytest.raises(InputError):
        simulate("demo", sensor="no-such-lidar", frames=1)
    with pytest.raises(InputError):
        simulate("demo", frames=1, not_an_effect=1.0)
    (tmp_path / "bad.txt").write_text("1 2 3\n")
    with pytest.raises(InputError):
        simulate("town", frames=1, trajectory=tmp_path / "bad.txt")


def test_cli_writes_folder_and_reports_errors_in_one_line(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "legofn",
        "simulate",
        "--scenario",
        "demo",
        "--frames",
        "1",
        "--out",
        str(tmp_path / "o"),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o" / "velodyne" / "000000.bin").exists()
    assert len(np.loadtxt(tmp_path / "o" / "poses.txt", ndmin=2)) == 1
    r = subprocess.run(
        cmd[:-2] + ["--sensor", "nope", "--out", str(tmp_path / "p")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
