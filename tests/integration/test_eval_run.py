"""evaluate_run on a run folder: what `legofn run --gt` stores in summary.json."""

import numpy as np
import pytest
from legofn.eval import evaluate, evaluate_run, load_run_estimate, load_trajectory
from legofn.io import read_poses, write_poses_kitti
from test_report import make_run

# KITTI's camera axes (x right, y down, z forward) in a LiDAR frame (x forward, y left, z up)
R_LIDAR_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def test_evaluate_run_has_ate_stats_at_top_level(tmp_path):
    gt = make_run(tmp_path / "run")
    result = evaluate_run(tmp_path / "run", gt)
    for key in ("rmse", "mean", "median", "std", "min", "max", "n"):
        assert result[key] == result["ate"][key]
    assert result["n"] == result["poses_matched"] == 600
    assert 0.0 < result["std"] < result["rmse"] < 0.5  # the drifting estimate of make_run
    assert result["body_rotation_deg"] < 1.0  # same body frame
    assert result["gt_path"] == str(gt) and result["rpe"]["10m"]["pairs"] > 5


def test_ground_truth_of_another_body_frame(tmp_path):
    """KITTI ground truth is the camera's: relative motions must be compared in one frame."""
    tum_gt = make_run(tmp_path / "run")
    T_gt = read_poses(tum_gt).poses
    T_cam = T_gt.copy()
    T_cam[:, :3, :3] = T_gt[:, :3, :3] @ R_LIDAR_CAM  # same positions, camera axes
    cam_gt = tmp_path / "cam_gt.txt"
    write_poses_kitti(cam_gt, T_cam)  # no stamps: matched by index with poses_kitti.txt

    result = evaluate_run(tmp_path / "run", cam_gt)
    assert result["body_rotation_deg"] == pytest.approx(120.0, abs=1.0)  # angle of R_LIDAR_CAM
    same_body = evaluate_run(tmp_path / "run", tum_gt)
    assert result["rmse"] == pytest.approx(same_body["rmse"], abs=1e-6)
    assert result["rpe"]["10m"]["trans_m"]["rmse"] == pytest.approx(
        same_body["rpe"]["10m"]["trans_m"]["rmse"], rel=0.05
    )
    # without the body rotation the 10 m relative motions point different ways
    naive = evaluate(load_trajectory(cam_gt), load_run_estimate(tmp_path / "run", False)).summary
    assert naive["rpe"]["10m"]["trans_m"]["rmse"] > 5.0


def test_eval_command_accepts_a_run_folder(tmp_path, capsys):
    import json

    from legofn.cli import main

    gt = make_run(tmp_path / "run")
    assert main(["eval", "--gt", str(gt), "--est", str(tmp_path / "run"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ate"] == evaluate_run(tmp_path / "run", gt)["ate"]
