"""Map sharpness (legofn.eval.sharpness): the measure itself on a known plane, and the pipeline's
map of the 50 moving KITTI raw frames, which have no ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.eval.sharpness import map_sharpness, plane_distances
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


def test_plane_distances_on_a_known_plane():
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(-5, 5, 0.2), np.arange(-5, 5, 0.2)), -1).reshape(-1, 2)
    plane = np.column_stack([grid, np.zeros(len(grid))])  # z = 0
    queries = np.column_stack([rng.uniform(-3, 3, (50, 2)), rng.uniform(-0.3, 0.3, 50)])
    far = np.array([[0.0, 0.0, 5.0]])  # no map point within 1 m
    d = plane_distances(np.vstack([queries, far]), cKDTree(plane))
    np.testing.assert_allclose(d[:-1], np.abs(queries[:, 2]), atol=1e-9)
    assert np.isnan(d[-1])


def test_a_displaced_scan_is_less_sharp():
    rng = np.random.default_rng(1)
    # Three walls of a room sampled at 5 cm, the scan is the room seen from its centre.
    u, v = rng.uniform(-4, 4, (2, 6000))
    walls = np.vstack(
        [
            np.column_stack([u, v, np.full(6000, -1.5)]),  # floor
            np.column_stack([np.full(6000, 4.0), u, v * 0.4]),
            np.column_stack([u, np.full(6000, 4.0), v * 0.4]),
        ]
    )
    scan = walls[::3] + rng.normal(0, 0.005, (len(walls[::3]), 3))
    sharp = map_sharpness([scan], [np.eye(4)], walls)
    T = np.eye(4)
    T[:3, 3] = [0.05, 0.05, 0.05]
    blurred = map_sharpness([scan], [T], walls)
    assert sharp.median_m < 0.01 and sharp.inlier_share > 0.99
    assert blurred.median_m > 0.04 and blurred.inlier_share < sharp.inlier_share


def test_bad_inputs_are_input_errors():
    with pytest.raises(InputError, match="map"):
        map_sharpness([np.zeros((5, 3))], [np.eye(4)], np.zeros((3, 3)))
    with pytest.raises(InputError, match="2 scans for 1 poses"):
        map_sharpness([np.zeros((5, 3))] * 2, [np.eye(4)], np.zeros((20, 3)))


@pytest.fixture(scope="module")
def kitti_raw_run():
    import legofn
    from legofn.datasets import open_dataset

    ds = open_dataset(DATA / "kitti-raw-sfnd-seq")
    scans = [ds[i].points for i in range(len(ds))]
    pipeline = legofn.Pipeline({"loop": {"method": "none"}}, sensor="hdl64")
    for i, points in enumerate(scans):
        pipeline.process(points, 0.1 * i)
    return scans, pipeline


def perturbed(poses: np.ndarray, dx_m: float, dyaw_deg: float) -> np.ndarray:
    D = np.eye(4)
    D[:3, :3] = Rotation.from_euler("z", dyaw_deg, degrees=True).as_matrix()
    D[:3, 3] = [dx_m, 0.0, 0.0]
    return poses @ D


def test_kitti_raw_map_is_sharp(kitti_raw_run):
    """The scans that are not keyframes (so not in map.pcd, i.e. pipeline.map()), placed by
    their estimated poses, lie on the map's surfaces; moving them by 5 cm along the direction
    of travel or turning them by 0.3 deg makes the map worse, so the poses are consistent with
    the map to better than that. (A town street: walls, cars, trees, kerbs; the 0.2 m voxel map
    and scans that are not motion-compensated leave ~1.4 cm median point-to-plane distance even
    when sharp.)"""
    scans, pipeline = kitti_raw_run
    keyframes = set(pipeline.keyframe_scans())
    assert 8 <= len(keyframes) <= 25  # ~1 keyframe per metre over ~17 m
    others = [i for i in range(len(scans)) if i not in keyframes][::2]
    poses = pipeline.trajectory()[others]
    clouds = [scans[i] for i in others]
    world_map = pipeline.map()

    def share(p: np.ndarray) -> float:
        return map_sharpness(clouds, p, world_map, max_points_per_scan=2000).inlier_share

    estimated = map_sharpness(clouds, poses, world_map, max_points_per_scan=2000)
    # Measured: median 1.4 cm, 86 % of the points within 5 cm of their map plane.
    assert estimated.median_m < 0.02 and estimated.inlier_share > 0.8
    # Measured: 5 cm off along x: 82 %, 0.3 deg of yaw: 76 % (both signs alike).
    for dx_m, dyaw_deg in [(0.05, 0.0), (-0.05, 0.0), (0.0, 0.3), (0.0, -0.3)]:
        assert share(perturbed(poses, dx_m, dyaw_deg)) < estimated.inlier_share - 0.02
