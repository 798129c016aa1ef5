"""legofn.Pipeline: configuration, and SLAM end to end on a small ray-cast scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from legofn.config import default_config, merge_config
from legofn.errors import InputError
from legofn.pipeline import Pipeline
from legofn.sensors import load_preset

ROOT = Path(__file__).resolve().parents[2]


# --- a ray-cast scene: ground, the walls of a 60 m x 40 m yard, and rows of trunks -----------

TRUNKS = np.array([(x, y) for x in np.arange(-24.0, 25.0, 4.0) for y in (-9.0, -5.0, 5.0, 9.0)])
TRUNK_RADIUS_M = 0.25
MOUNT_HEIGHT_M = 1.0


def _ray_hits(origin: np.ndarray, dirs: np.ndarray, boxes=()) -> np.ndarray:
    """Range along each unit ray (inf: no hit) from a world-frame origin; boxes: extra
    axis-aligned (lo, hi) boxes in the world frame."""
    best = np.full(len(dirs), np.inf)
    safe = np.where(np.abs(dirs) > 1e-12, dirs, 1e-12)
    for lo, hi in boxes:  # slab test
        ta, tb = (np.asarray(lo) - origin) / safe, (np.asarray(hi) - origin) / safe
        t0 = np.minimum(ta, tb).max(1)
        t1 = np.maximum(ta, tb).min(1)
        best = np.fmin(best, np.where((t0 <= t1) & (t0 > 0), t0, np.inf))
    ground = -(origin[2] + MOUNT_HEIGHT_M) / np.where(dirs[:, 2] < -1e-9, dirs[:, 2], np.nan)
    best = np.fmin(best, np.where(ground > 0, ground, np.inf))
    for axis, bound in ((0, 30.0), (0, -30.0), (1, 20.0), (1, -20.0)):
        d = dirs[:, axis]
        t = (bound - origin[axis]) / np.where(np.abs(d) > 1e-9, d, np.nan)
        z = origin[2] + t * dirs[:, 2]
        best = np.fmin(best, np.where((t > 0) & (z < 4.0), t, np.inf))
    dxy = dirs[:, :2]
    a = (dxy**2).sum(1)
    for c in TRUNKS:
        oc = origin[:2] - c
        b = 2 * dxy @ oc
        disc = b**2 - 4 * a * (oc @ oc - TRUNK_RADIUS_M**2)
        t = (-b - np.sqrt(np.where(disc > 0, disc, np.nan))) / (2 * a)
        z = origin[2] + t * dirs[:, 2]
        best = np.fmin(best, np.where((t > 0) & (z < 3.0), t, np.inf))
    return best


def _scan(T_world_lidar: np.ndarray, sensor, rng, boxes=()) -> np.ndarray:
    el = sensor.vertical_angles_rad[:, None]
    az = np.linspace(-np.pi, np.pi, sensor.columns, endpoint=False)[None, :]
    dirs = np.stack(
        [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el) * np.ones_like(az)], -1
    ).reshape(-1, 3)
    r = _ray_hits(T_world_lidar[:3, 3], dirs @ T_world_lidar[:3, :3].T, boxes)
    ok = np.isfinite(r) & (r < 80.0)
    r = r[ok] + rng.normal(0.0, 0.01, ok.sum())
    return dirs[ok] * r[:, None]


def _pose(x: float, y: float, yaw: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:2, 3] = (x, y)
    return T


def _drive(pipeline: Pipeline, poses: list[np.ndarray], period_s: float = 0.1):
    rng = np.random.default_rng(0)
    sensor = pipeline.sensor
    T0_inv = np.linalg.inv(poses[0])
    for i, T in enumerate(poses):
        pipeline.process(_scan(T, sensor, rng), i * period_s)
    return np.array([T0_inv @ T for T in poses])  # ground truth in the first scan's frame


def _straight(n: int, step_m: float = 0.15) -> list[np.ndarray]:
    return [
        _pose(-12.0 + step_m * i, 0.3 * np.sin(0.05 * i), 0.02 * np.sin(0.05 * i)) for i in range(n)
    ]


# --- configuration ---------------------------------------------------------------------------


def test_default_yaml_documents_the_defaults():
    documented = yaml.safe_load((ROOT / "config" / "default.yaml").read_text())
    assert documented == default_config()


def test_overrides_apply_and_resolve():
    p = Pipeline({"loop": {"method": "icp", "fitness_gate_m2": 0.2}}, sensor="vlp16")
    cfg = p.resolved_config()
    assert cfg["loop"]["method"] == "icp"
    assert cfg["loop"]["fitness_gate_m2"] == 0.2
    assert cfg["sensor"] == "vlp16"
    assert cfg["mapping"] == default_config()["mapping"]


def test_yaml_path_and_merge(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("mapping:\n  keyframes:\n    distance_m: 2\n")
    assert Pipeline(path).resolved_config()["mapping"]["keyframes"]["distance_m"] == 2.0
    merged = merge_config(default_config(), {"pose_graph": {"robust_loss": "huber"}})
    assert merged["pose_graph"]["robust_loss"] == "huber"


@pytest.mark.parametrize(
    "config, words",
    [
        ({"mapping": {"no_such_key": 1}}, "mapping.no_such_key"),
        ({"loop": {"search_radius_m": "far"}}, "loop.search_radius_m"),
        ({"loop": 3}, "must be a mapping"),
        ({"loop": {"method": "teleport"}}, "teleport"),
        ({"pose_graph": {"robust_loss": "magic"}}, "magic"),
        ({"loop": {"candidates": "psychic"}}, "psychic"),
        ({"dynamic_removal": {"enabled": "yes"}}, "dynamic_removal.enabled"),
    ],
)
def test_bad_config_is_an_input_error(config, words):
    with pytest.raises(InputError, match=words):
        Pipeline(config)


@pytest.mark.parametrize(
    "flags, loop_candidates, dynamic",
    [
        ([], "distance", True),
        (["--loop-candidates", "both", "--no-dynamic-removal"], "both", False),
    ],
)
def test_run_flags_reach_the_config(flags, loop_candidates, dynamic):
    from legofn.cli import build_parser
    from legofn.commands.run import build_config

    args = build_parser().parse_args(["run", "data", *flags])
    cfg = Pipeline(build_config(args), sensor="vlp16").resolved_config()
    assert cfg["loop"]["candidates"] == loop_candidates
    assert cfg["dynamic_removal"]["enabled"] is dynamic


def test_bad_points_are_input_errors():
    p = Pipeline()
    with pytest.raises(InputError, match="shape"):
        p.process(np.zeros((10, 2)), 0.0)
    with pytest.raises(InputError, match="ring"):
        p.process(np.zeros((10, 3)), 0.0, ring=np.zeros(3))


# --- end to end ------------------------------------------------------------------------------


def test_straight_drive_is_tracked_and_mapped():
    p = Pipeline({"loop": {"method": "none"}}, sensor="vlp16")
    gt = _drive(p, _straight(60))
    traj = p.trajectory()
    assert traj.shape == (60, 4, 4)
    err = np.linalg.norm(traj[:, :3, 3] - gt[:, :3, 3], axis=1)
    assert err.max() < 0.1, err.max()  # 9 m driven
    frame = p.last_frame()
    assert set(frame["times_ms"]) >= {"features", "odometry", "mapping", "loop", "total"}
    assert frame["times_ms"]["total"] > 0
    assert p.stats()["keyframes"] >= 5  # about one per metre
    cloud = p.map()
    assert cloud.shape[1] == 3 and len(cloud) > 1000
    # The map is in the world frame: ground points lie at -mount height there.
    assert np.abs(np.median(cloud[cloud[:, 2] < -0.5, 2]) + MOUNT_HEIGHT_M) < 0.05


def test_scan_with_too_few_points_is_extrapolated():
    p = Pipeline({"loop": {"method": "none"}}, sensor="vlp16")
    rng = np.random.default_rng(1)
    poses = _straight(12)
    for i, T in enumerate(poses[:10]):
        p.process(_scan(T, p.sensor, rng), 0.1 * i)
    T_before = p.trajectory()[-1]
    T = p.process(np.zeros((5, 3)), 1.0)
    assert p.last_frame()["skipped"]
    step = np.linalg.norm(T[:3, 3] - T_before[:3, 3])
    assert 0.05 < step < 0.3  # the last motion, extrapolated
    p.process(_scan(poses[11], p.sensor, rng), 1.1)  # and tracking resumes
    assert not p.last_frame()["skipped"]
    gt_step = np.linalg.norm(poses[11][:3, 3] - poses[9][:3, 3])
    assert abs(np.linalg.norm(p.trajectory()[-1][:3, 3] - T_before[:3, 3]) - gt_step) < 0.05


def test_loop_is_detected_registered_and_closed():
    """Out along the row and back: the return passes the start more than time_gap_s later."""
    out = [_pose(-12.0 + 0.3 * i, 0.0, 0.0) for i in range(50)]
    turn = [_pose(3.0, 0.0, np.pi * k / 10) for k in range(1, 11)]
    back = [_pose(3.0 - 0.3 * i, 0.0, np.pi) for i in range(1, 52)]
    config = {"loop": {"method": "icp", "time_gap_s": 5.0}}
    p = Pipeline(config, sensor="vlp16")
    gt = _drive(p, out + turn + back)
    events = p.loop_events()
    assert events, "no loop candidate"
    assert all(e["match"] < e["query"] for e in events)
    accepted = [e for e in events if e["accepted"]]
    assert accepted, [e["reason"] for e in events]
    for e in accepted:  # a true revisit: the two scans were taken near each other
        assert np.linalg.norm(gt[e["query"], :3, 3] - gt[e["match"], :3, 3]) < 7.0
    err = np.linalg.norm(p.trajectory()[:, :3, 3] - gt[:, :3, 3], axis=1)
    assert err.max() < 0.2, err.max()
    assert load_preset("vlp16").rows == 16


# --- dynamic-object removal ------------------------------------------------------------------

PERSON_HALF_M = np.array([0.25, 0.25])
PERSON_Z_M = (-MOUNT_HEIGHT_M, 0.75)
STATIC_BOX_XY = np.array([-7.0, -2.5])


def _person_xy(i: int) -> np.ndarray:
    return np.array([-3.0, 4.5 - 0.12 * i])  # crossing ahead of the robot at 1.2 m/s


def _box(xy: np.ndarray):
    lo = (*(xy - PERSON_HALF_M), PERSON_Z_M[0])
    hi = (*(xy + PERSON_HALF_M), PERSON_Z_M[1])
    return lo, hi


def _points_near(points: np.ndarray, xy: np.ndarray, margin_m: float, min_z_m: float) -> np.ndarray:
    """Mask of points (absolute frame) within margin_m of the box at xy and above min_z_m."""
    d = np.abs(points[:, :2] - xy) - PERSON_HALF_M
    return (d.max(1) <= margin_m) & (points[:, 2] > min_z_m)


def test_dynamic_removal_removes_a_moving_box_and_keeps_a_static_one():
    n = 36
    poses = _straight(n)
    boxes_at = lambda i: [_box(_person_xy(i)), _box(STATIC_BOX_XY)]  # noqa: E731
    rng = np.random.default_rng(0)
    scans = [_scan(T, load_preset("vlp16"), rng, boxes_at(i)) for i, T in enumerate(poses)]
    runs = {}
    for enabled in (True, False):
        p = Pipeline(
            {"loop": {"method": "none"}, "dynamic_removal": {"enabled": enabled}}, sensor="vlp16"
        )
        for i, scan in enumerate(scans):
            p.process(scan, 0.1 * i)
        runs[enabled] = p
    p = runs[True]
    removed = p.removed_dynamic_points()
    assert removed and p.stats()["dynamic_points_removed"] == sum(len(r) for _, r in removed)
    assert runs[False].stats()["dynamic_points_removed"] == 0
    for i, pts in removed:  # in the scan's LiDAR frame: back to the absolute frame by the truth
        world = pts @ poses[i][:3, :3].T + poses[i][:3, 3]
        # The person's cluster, including the few ground pixels at its feet it absorbed.
        assert _points_near(world, _person_xy(i), 0.6, -np.inf).mean() > 0.97, i
        above = world[:, 2] > PERSON_Z_M[0] + 0.1
        assert _points_near(world[above], _person_xy(i), 0.3, -np.inf).mean() > 0.95, i
        assert not _points_near(world, STATIC_BOX_XY, 0.6, -np.inf).any(), i
    # Removed from the map: the person's trail (all but its first keyframe, which had nothing
    # to compare with), while the static box stays.
    T0 = poses[0]
    maps = {k: r.map() @ T0[:3, :3].T + T0[:3, 3] for k, r in runs.items()}
    first_kf = p.keyframe_scans()[1] - 1  # the person's position before the second keyframe

    def trail(cloud: np.ndarray) -> int:
        along = (cloud[:, 1] < _person_xy(first_kf)[1] - 0.3) & (cloud[:, 1] > _person_xy(n)[1])
        band = (np.abs(cloud[:, 0] - _person_xy(0)[0]) < 0.5) & (cloud[:, 2] > PERSON_Z_M[0] + 0.2)
        return int((along & band).sum())

    assert trail(maps[False]) > 50
    assert trail(maps[True]) < 0.2 * trail(maps[False]), (trail(maps[True]), trail(maps[False]))
    above_ground = PERSON_Z_M[0] + 0.2
    static = [int(_points_near(m, STATIC_BOX_XY, 0.2, above_ground).sum()) for m in maps.values()]
    assert static[0] >= 0.9 * static[1] > 0, static
