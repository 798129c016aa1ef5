"""Scale in the evaluation: the Sim(3) scale and the length error per 100 m of a trajectory that
is known to be too short, checked against evo on the same files."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from legofn.cli import main
from legofn.eval import evaluate, load_trajectory
from legofn.eval.evaluate import length_sample_index
from legofn.io import write_poses_kitti

SHRINK = 0.995  # the estimate is the ground truth 0.5 % smaller


def _yaw(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def figure_eight(n: int = 800) -> np.ndarray:
    """(n, 4, 4) poses along a 30 x 12 m figure eight over bumpy ground (about 165 m)."""
    a = np.linspace(0, 2 * np.pi, n)
    x, y = 30.0 * np.sin(a), 12.0 * np.sin(2 * a)
    z = 0.15 * np.sin(7 * a)
    heading = np.arctan2(np.gradient(y), np.gradient(x))
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = np.c_[x, y, z]
    T[:, :3, :3] = np.stack([_yaw(h) for h in heading])
    return T


def shrunk_estimate(T_gt: np.ndarray, shrink: float, noise_m: float = 0.0) -> np.ndarray:
    """The ground truth scaled by `shrink`, in another world frame (as an odometry starts in
    its own), with optional position noise."""
    T_world = np.eye(4)
    T_world[:3, :3] = _yaw(0.7) @ np.array([[1, 0, 0], [0, np.cos(0.02), -np.sin(0.02)],
                                             [0, np.sin(0.02), np.cos(0.02)]])  # fmt: skip
    T_world[:3, 3] = [5.0, -3.0, 0.4]
    T = T_gt.copy()
    T[:, :3, 3] *= shrink
    T = T_world @ T
    T[:, :3, 3] += np.random.default_rng(1).normal(0, noise_m, (len(T), 3)) if noise_m else 0.0
    return T


def _write_pair(tmp_path: Path, shrink: float, noise_m: float = 0.0) -> tuple[Path, Path]:
    T_gt = figure_eight()
    gt, est = tmp_path / "gt.txt", tmp_path / "est.txt"
    write_poses_kitti(gt, T_gt)
    write_poses_kitti(est, shrunk_estimate(T_gt, shrink, noise_m))
    return gt, est


def _evo_scale_and_lengths(gt: Path, est: Path, sample: np.ndarray | None = None):
    """evo's Sim(3) scale (as `evo_ape kitti gt est -as`), its APE, and its path lengths of the
    estimate and the ground truth through every pose and through the poses `sample`."""
    from evo.core import metrics
    from evo.tools import file_interface

    ref = file_interface.read_kitti_poses_file(str(gt))
    traj = file_interface.read_kitti_poses_file(str(est))
    dense = (traj.path_length, ref.path_length)
    sampled = None
    if sample is not None:
        ref_s, traj_s = copy.deepcopy(ref), copy.deepcopy(traj)
        ref_s.reduce_to_ids(sample)
        traj_s.reduce_to_ids(sample)
        sampled = (traj_s.path_length, ref_s.path_length)
    _, _, scale = traj.align(ref, correct_scale=True)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, traj))
    return scale, ape.get_all_statistics(), dense, sampled


def _per_100m(lengths: tuple[float, float]) -> float:
    est_m, gt_m = lengths
    return 100.0 * (est_m - gt_m) / gt_m


def test_scale_of_a_shrunk_trajectory_matches_evo(tmp_path):
    gt, est = _write_pair(tmp_path, SHRINK)
    s = evaluate(load_trajectory(gt), load_trajectory(est), align="se3").summary
    # the estimate must be enlarged by 1 / 0.995 to fit, and it is 0.5 m per 100 m short
    assert s["sim3_scale"] == pytest.approx(1 / SHRINK, abs=1e-6)
    assert s["length_error_m_per_100m"] == pytest.approx(-0.5, abs=1e-6)
    assert s["sim3_ate_rmse_m"] < 1e-6  # nothing but the scale is wrong
    assert s["ate"]["rmse"] > 0.03 and s["scale"] == 1.0  # SE(3) cannot take the scale out
    sample = length_sample_index(load_trajectory(gt).positions_m, s["length_step_m"])
    evo_scale, _, dense, sampled = _evo_scale_and_lengths(gt, est, sample)
    assert s["sim3_scale"] == pytest.approx(evo_scale, abs=1e-9)
    assert (s["length_est_m"], s["length_gt_m"]) == pytest.approx(sampled, abs=1e-6)
    assert _per_100m(dense) == pytest.approx(-0.5, abs=1e-6)
    # one pose a metre of a 165 m figure eight: the chords lose little of the path
    assert 0.999 * dense[1] < s["length_gt_m"] <= dense[1]
    assert 140 < len(sample) < 170


def test_scale_of_a_noisy_short_trajectory_matches_evo(tmp_path):
    gt, est = _write_pair(tmp_path, 0.993, noise_m=0.03)
    s = evaluate(load_trajectory(gt), load_trajectory(est), align="se3").summary
    sample = length_sample_index(load_trajectory(gt).positions_m, s["length_step_m"])
    evo_scale, evo_ape, dense, sampled = _evo_scale_and_lengths(gt, est, sample)
    assert s["sim3_scale"] == pytest.approx(evo_scale, abs=1e-9)
    assert s["sim3_scale"] == pytest.approx(1 / 0.993, abs=2e-4)  # noise barely moves it
    assert s["sim3_ate_rmse_m"] == pytest.approx(evo_ape["rmse"], abs=1e-6)
    assert s["sim3_ate_rmse_m"] < s["ate"]["rmse"]
    assert s["length_error_m_per_100m"] == pytest.approx(_per_100m(sampled), abs=1e-6)
    # the estimate is 0.7 % short; through every pose (20 cm apart) 3 cm of noise makes it
    # look several % long, through one pose a metre it stays short
    assert _per_100m(dense) > 2.0
    assert s["length_error_m_per_100m"] == pytest.approx(-0.7, abs=0.15)


def test_sim3_alignment_reports_the_same_scale(tmp_path):
    gt, est = _write_pair(tmp_path, SHRINK)
    se3 = evaluate(load_trajectory(gt), load_trajectory(est), align="se3").summary
    sim3 = evaluate(load_trajectory(gt), load_trajectory(est), align="sim3").summary
    assert sim3["scale"] == pytest.approx(sim3["sim3_scale"], abs=1e-12)
    assert sim3["sim3_scale"] == pytest.approx(se3["sim3_scale"], abs=1e-12)
    assert sim3["ate"]["rmse"] == pytest.approx(se3["sim3_ate_rmse_m"], abs=1e-9)


def test_eval_command_prints_scale_and_length_error(tmp_path, capsys):
    gt, est = _write_pair(tmp_path, SHRINK)
    assert main(["eval", "--gt", str(gt), "--est", str(est), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sim3_scale"] == pytest.approx(1 / SHRINK, abs=1e-6)
    assert out["length_error_m_per_100m"] == pytest.approx(-0.5, abs=1e-6)
    assert main(["eval", "--gt", str(gt), "--est", str(est)]) == 0
    text = capsys.readouterr().out
    assert f"Sim(3) scale {1 / SHRINK:.5f}" in text
    assert "length error -0.500 m per 100 m" in text


def test_length_error_uses_matched_poses_only(tmp_path):
    """A ground truth longer than the run (stamped, matched by time) does not count as the
    estimate being short."""
    from legofn.eval import Trajectory

    T_gt = figure_eight()
    stamps = np.arange(len(T_gt)) * 0.1
    gt = Trajectory.from_matrices(T_gt, stamps)
    half = len(T_gt) // 2
    est = Trajectory.from_matrices(shrunk_estimate(T_gt, 1.0)[:half], stamps[:half])
    s = evaluate(gt, est).summary
    assert s["poses_matched"] == half
    assert s["length_error_m_per_100m"] == pytest.approx(0.0, abs=1e-9)
    assert s["sim3_scale"] == pytest.approx(1.0, abs=1e-9)
    assert s["path_length_m"] < 0.6 * s["gt_path_length_m"]
