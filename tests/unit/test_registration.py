"""legofn.registration on real scan pairs with ground truth (KITTI 00, Argoverse 2)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from legofn.registration import RegistrationInputError, align
from scipy.spatial.transform import Rotation

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
KITTI = DATA / "kitti00-scancontext"
AV2 = DATA / "av2-lidar-pair"


def _kitti_scan(frame: int) -> np.ndarray:
    return np.fromfile(KITTI / f"{frame:06d}.bin", dtype=np.float32).reshape(-1, 4)[:, :3]


def _kitti_lidar_pose(frame: int) -> np.ndarray:
    """LiDAR pose = inv(Tr) P Tr: KITTI's ground truth is in the left camera frame."""
    row = np.loadtxt(DATA / "kitti-odometry-gt-poses" / "00.txt", skiprows=frame, max_rows=1)
    P = np.vstack([row.reshape(3, 4), [0, 0, 0, 1]])
    calib = {}
    for line in (KITTI / "calib.txt").read_text().splitlines():
        key, _, values = line.partition(":")
        calib[key.strip()] = values.split()
    Tr = np.vstack([np.array(calib["Tr"], dtype=float).reshape(3, 4), [0, 0, 0, 1]])
    return np.linalg.inv(Tr) @ P @ Tr


def _av2_pair() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(source = later sweep, target = earlier sweep, T_target_source) in the ego frames."""
    from legofn.datasets import open_dataset

    ds = open_dataset(AV2)  # its ground truth is T_ego0_ego from city_SE3_egovehicle.feather
    return ds[1].points, ds[0].points, ds.gt_poses[1]


def _pairs() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    pairs = {}
    for a, b in ((94, 95), (198, 199)):
        T = np.linalg.inv(_kitti_lidar_pose(a)) @ _kitti_lidar_pose(b)
        pairs[f"kitti{a}-{b}"] = (_kitti_scan(b), _kitti_scan(a), T)
    pairs["av2"] = _av2_pair()
    return pairs


PAIR_NAMES = ["av2", "kitti198-199", "kitti94-95"]  # sorted
# Every test here registers real scans: skip the module, with its reason, without the data.
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"needs {DATA} (shared data absent)")


@functools.cache
def pairs() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    return _pairs()


def _perturbed(T: np.ndarray, seed: int) -> np.ndarray:
    """T times a 0.3 m, 3 degree error about a random axis."""
    rng = np.random.default_rng(seed)
    axis, direction = rng.normal(size=3), rng.normal(size=3)
    E = np.eye(4)
    E[:3, :3] = Rotation.from_rotvec(np.radians(3.0) * axis / np.linalg.norm(axis)).as_matrix()
    E[:3, 3] = 0.3 * direction / np.linalg.norm(direction)
    return T @ E


def _errors(T: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    D = np.linalg.inv(T_true) @ T
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(D[:3, :3]).as_rotvec()))
    return float(np.linalg.norm(D[:3, 3])), float(angle)


@pytest.mark.parametrize("pair", PAIR_NAMES)
@pytest.mark.parametrize("method", ["gicp", "faster_gicp", "ndt", "fn"])
def test_real_pair_within_2cm_and_0_1deg(pair: str, method: str) -> None:
    source, target, T_true = pairs()[pair]
    init = _perturbed(T_true, seed=PAIR_NAMES.index(pair))
    r = align(source, target, method=method, init=init, num_threads=2)
    t_err, r_err = _errors(r.T_target_source, T_true)
    assert r.converged
    assert t_err <= 0.02, f"{method} {pair}: {t_err * 100:.2f} cm"
    assert r_err <= 0.1, f"{method} {pair}: {r_err:.3f} deg"
    assert r.num_inliers > 5000 and 0 < r.fitness < 0.1


def test_inverse_pair_gives_inverse_transform() -> None:
    source, target, T_true = pairs()["kitti198-199"]
    T_inv = np.linalg.inv(T_true)
    r = align(target, source, method="gicp", init=_perturbed(T_inv, seed=3))
    t_err, r_err = _errors(r.T_target_source, T_inv)
    assert t_err <= 0.02 and r_err <= 0.1


def test_result_shapes_and_determinism() -> None:
    source, target, T_true = pairs()["kitti94-95"]
    a = align(source, target, method="faster_gicp", init=T_true, num_threads=1)
    b = align(source, target, method="faster_gicp", init=T_true, num_threads=2)
    assert a.T_target_source.shape == (4, 4) and a.information.shape == (6, 6)
    np.testing.assert_array_equal(a.T_target_source, b.T_target_source)
    assert np.all(np.linalg.eigvalsh(a.information) > 0)


@pytest.mark.parametrize(
    ("source", "kwargs", "message"),
    [
        (np.zeros((0, 3)), {}, "at least 10"),
        (np.zeros((100, 2)), {}, "N x 3"),
        (np.full((100, 3), np.nan), {}, "NaN"),
        (np.random.default_rng(0).normal(size=(100, 3)), {"method": "sgicp"}, "unknown method"),
        (np.random.default_rng(0).normal(size=(100, 3)), {"sigmaa": 1.0}, "unknown option"),
        (np.random.default_rng(0).normal(size=(100, 3)), {"init": np.eye(3)}, "4 x 4"),
        (np.random.default_rng(0).normal(size=(100, 3)), {"sigma": -1.0}, "sigma"),
    ],
)
def test_bad_input_raises_clear_value_error(source, kwargs, message) -> None:
    target = np.random.default_rng(1).normal(size=(100, 3))
    with pytest.raises(RegistrationInputError, match=message) as info:
        align(source, target, **kwargs)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("pair", ["kitti94-95", "av2"])
def test_fn_polish_ends_at_gicps_optimum_and_the_papers_fn_stays_available(pair: str) -> None:
    """fn polishes NDT's result with GICP on every source point (an engineering choice, see
    docs/benchmarks.md): it ends where gicp ends, to within both runs' 1e-4 convergence steps
    (1 mm, 0.005 degrees allow for that). gicp_polish=False is the paper's fn: NDT's result."""
    source, target, T_true = pairs()[pair]
    init = _perturbed(T_true, seed=7)
    gicp = align(source, target, method="gicp", init=init)
    fn = align(source, target, method="fn", init=init)
    t_gap, r_gap = _errors(fn.T_target_source, gicp.T_target_source)
    assert fn.converged and t_gap <= 1e-3 and r_gap <= 0.005, f"{t_gap * 100:.3f} cm {r_gap:.4f}"
    paper = align(source, target, method="fn", init=init, gicp_polish=False)
    t_err, r_err = _errors(paper.T_target_source, T_true)
    assert paper.converged and t_err <= 0.02 and r_err <= 0.1
    # NDT's optimum is not GICP's: without the polish the result differs measurably.
    assert _errors(paper.T_target_source, gicp.T_target_source)[0] > 1e-3
