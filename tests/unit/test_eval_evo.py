"""Our ATE/RPE agree with evo on evo's own test data: KITTI 00 against the result archives evo
produced for ORB-SLAM2 and S-PTAM, and the TUM freiburg1_xyz pair against evo itself."""

import copy
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from legofn.eval import Trajectory, ate, error_stats, evaluate, load_trajectory, rpe_errors
from legofn.eval.evaluate import length_sample_index

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "evo-trajectories"
TOL_M = 1e-6


def _kitti(path: Path) -> Trajectory:
    return load_trajectory(path, "kitti")


def _evo_result(name: str) -> tuple[dict, np.ndarray]:
    with zipfile.ZipFile(DATA / f"{name}.zip") as z:
        stats = json.loads(z.read("stats.json"))
        # evo 1.x wrote a plain .npy array under the .npz name
        errors = np.load(io.BytesIO(z.read("error_array.npz")))
        return stats, np.asarray(errors)


def _assert_stats_match(ours: dict, evo: dict, n: int) -> None:
    for key in ("rmse", "mean", "median", "min", "max"):
        assert ours[key] == pytest.approx(evo[key], abs=TOL_M), key
    # evo's std divides by n, the paper's eq. 11 (ours) by n - 1
    assert ours["std"] * np.sqrt((n - 1) / n) == pytest.approx(evo["std"], abs=TOL_M)
    assert ours["sse"] == pytest.approx(evo["sse"], rel=1e-9)


@pytest.fixture(scope="module")
def kitti_gt() -> Trajectory:
    return _kitti(DATA / "KITTI_00_gt.txt")


@pytest.mark.parametrize("method", ["orb", "sptam"])
def test_ate_se3_matches_evo_kitti00(kitti_gt, method):
    est = _kitti(DATA / f"KITTI_00_{method.upper()}.txt")
    evo_stats, evo_errors = _evo_result(f"{method}_ape")
    result = ate(kitti_gt, est, align="se3")
    assert result.errors_m.shape == evo_errors.shape
    assert np.max(np.abs(result.errors_m - evo_errors)) < TOL_M
    _assert_stats_match(result.stats, evo_stats, len(evo_errors))


@pytest.mark.parametrize("method", ["orb", "sptam"])
def test_rpe_10m_matches_evo_kitti00(kitti_gt, method):
    est = _kitti(DATA / f"KITTI_00_{method.upper()}.txt")
    evo_stats, evo_errors = _evo_result(f"{method}_rpe")
    pairs, t_err, _ = rpe_errors(kitti_gt, est, delta_m=10.0)
    # the archives come from evo of early 2018, whose consecutive pairs skipped the segment starting
    # at the first pose; the rest is the same rule
    assert pairs[0, 0] == 0
    assert len(pairs) - 1 == len(evo_errors)
    assert np.max(np.abs(t_err[1:] - evo_errors)) < TOL_M
    _assert_stats_match(error_stats(t_err[1:]), evo_stats, len(evo_errors))


def test_summary_rpe_and_drift_on_kitti00(kitti_gt):
    est = _kitti(DATA / "KITTI_00_ORB.txt")
    summary = evaluate(kitti_gt, est, align="se3").summary
    # RPE is invariant to the SE(3) alignment applied first
    _, t_err, _ = rpe_errors(kitti_gt, est, delta_m=10.0)
    assert summary["rpe"]["10m"]["trans_m"]["rmse"] == pytest.approx(
        error_stats(t_err)["rmse"], abs=1e-9
    )
    assert summary["poses_matched"] == len(kitti_gt)
    # the KITTI devkit's numbers for this estimate, as the ORB-SLAM2 paper (Mur-Artal and
    # Tardos 2017, table II, stereo, sequence 00) publishes them: 0.70 % and 0.25 deg/100 m
    assert summary["drift"]["t_err_pct"] == pytest.approx(0.70, abs=0.005)
    assert summary["drift"]["r_err_deg_per_100m"] == pytest.approx(0.25, abs=0.005)


def _tum(path: Path) -> Trajectory:
    return load_trajectory(path, "tum")


def test_tum_freiburg_association_ate_rpe_match_evo():
    from evo.core import metrics, sync
    from evo.tools import file_interface

    gt_path = DATA / "freiburg1_xyz-groundtruth.txt"
    est_path = DATA / "freiburg1_xyz-rgbdslam.txt"
    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    est.align(ref, correct_scale=False)

    deltas = (0.1, 0.5)  # the sequence is 8 m long
    ours = evaluate(_tum(gt_path), _tum(est_path), align="se3", rpe_deltas_m=deltas)
    assert ours.summary["poses_matched"] == ref.num_poses
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    _assert_stats_match(ours.summary["ate"], ape.get_all_statistics(), ref.num_poses)
    for delta in deltas:
        r = metrics.RPE(metrics.PoseRelation.translation_part, delta, metrics.Unit.meters)
        r.process_data((ref, est))
        pairs, t_err, _ = rpe_errors(ours.gt, ours.est, delta)
        # evo up to about 1.31 drops the segment that starts at the first pose, later evo keeps
        # it (as we do); the segment ends evo lists must be ours either way
        skip = 0 if len(pairs) == len(r.error) else 1
        assert pairs[skip:, 1].tolist() == list(r.delta_ids)
        assert np.max(np.abs(t_err[skip:] - r.error)) < TOL_M
        _assert_stats_match(error_stats(t_err[skip:]), r.get_all_statistics(), len(r.error))


def test_sim3_alignment_matches_evo_freiburg():
    from evo.core import metrics, sync
    from evo.tools import file_interface

    gt_path = DATA / "freiburg1_xyz-groundtruth.txt"
    est_path = DATA / "freiburg1_xyz-rgbdslam.txt"
    ref = file_interface.read_tum_trajectory_file(str(gt_path))
    est = file_interface.read_tum_trajectory_file(str(est_path))
    ref, est = sync.associate_trajectories(ref, est, max_diff=0.01)
    _, _, evo_scale = est.align(ref, correct_scale=True)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    ours = evaluate(_tum(gt_path), _tum(est_path), align="sim3", rpe_deltas_m=()).summary
    assert ours["scale"] == pytest.approx(evo_scale, abs=1e-9)
    _assert_stats_match(ours["ate"], ape.get_all_statistics(), ref.num_poses)


def test_sim3_scale_and_length_error_match_evo_kitti00(kitti_gt):
    """The scale beside the SE(3) ATE is evo's `evo_ape kitti gt est -as` scale correction."""
    from evo.core import metrics
    from evo.tools import file_interface

    ref = file_interface.read_kitti_poses_file(str(DATA / "KITTI_00_gt.txt"))
    est = file_interface.read_kitti_poses_file(str(DATA / "KITTI_00_ORB.txt"))
    dense_error = 100.0 * (est.path_length - ref.path_length) / ref.path_length
    ref_s, est_s = copy.deepcopy(ref), copy.deepcopy(est)
    for path in (ref_s, est_s):  # the poses our length error runs through: one a metre
        path.reduce_to_ids(length_sample_index(kitti_gt.positions_m, 1.0))
    length_error = 100.0 * (est_s.path_length - ref_s.path_length) / ref_s.path_length
    _, _, evo_scale = est.align(ref, correct_scale=True)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    ours = evaluate(kitti_gt, _kitti(DATA / "KITTI_00_ORB.txt"), align="se3").summary
    assert ours["sim3_scale"] == pytest.approx(evo_scale, abs=1e-9)
    assert ours["sim3_ate_rmse_m"] == pytest.approx(ape.get_statistic(metrics.StatisticsType.rmse),
                                                    abs=TOL_M)  # fmt: skip
    assert ours["length_error_m_per_100m"] == pytest.approx(length_error, abs=1e-6)
    assert ours["length_error_m_per_100m"] == pytest.approx(dense_error, abs=0.01)
    assert ours["sim3_scale"] > 1.0 > 1.0 + ours["length_error_m_per_100m"] / 100  # ORB is short
