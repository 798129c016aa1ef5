"""`legofn run` end to end: the run folder, interruption, bad input, the Python API."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from legofn.cli import main
from legofn.io import read_pcd, read_poses

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
KITTI_RAW = DATA / "kitti-raw-sfnd-seq"


@pytest.fixture(scope="module")
def sim_folder(tmp_path_factory):
    """A short simulated orchard drive with ground truth, written as a KITTI folder."""
    from legofn.sim import simulate, write_kitti

    out = tmp_path_factory.mktemp("sim") / "demo"
    write_kitti(simulate(scenario="demo", sensor="rs16", seed=3, frames=60), out)
    return out


def test_run_writes_the_whole_run_folder(sim_folder, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", str(sim_folder), "--sensor", "rs16", "--loop", "icp", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "ATE RMSE" in printed and "report:" in printed
    poses = read_poses(out / "poses_kitti.txt").poses
    tum = read_poses(out / "poses_tum.txt")
    assert len(poses) == len(tum.poses) == 60
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-9)  # first scan's LiDAR frame
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == 60 and summary["method"] == "icp"
    # 60 scans, 6 m of driving: odometry and mapping alone keep the error to centimetres.
    assert summary["ate"]["rmse"] < 0.15
    # the scale error beside the ATE: the Sim(3) scale and the signed length error per 100 m
    assert abs(summary["sim3_scale"] - 1.0) < 0.05 and "Sim(3) scale" in printed
    assert summary["length_error_m_per_100m"] == summary["evaluation"]["length_error_m_per_100m"]
    assert summary["cpu_time_s"] > 0 and summary["peak_rss_mb"] > 0
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["loop"]["method"] == "icp" and config["sensor"] == "rs16"
    assert (out / "loops.csv").read_text().splitlines()[0] == (
        "query,match,method,fitness,inliers,accepted,reason,time_ms"
    )
    timing = (out / "timing.csv").read_text().splitlines()
    assert len(timing) == 61 and timing[0].startswith("scan,") and "total_ms" in timing[0]
    header = timing[0].split(",")
    assert "loop_registration_ms" in header and header[-1] == "loop_candidates"
    assert all(int(row.split(",")[-1]) >= 0 for row in timing[1:])
    cloud = read_pcd(out / "map.pcd")
    assert len(cloud["x"]) > 1000
    # The map is in the poses' frame: its points lie around the driven path.
    path_xy = poses[:, :2, 3]
    assert np.median(np.abs(cloud["z"])) < 5.0
    assert np.abs(np.median(cloud["x"]) - np.median(path_xy[:, 0])) < 20.0
    assert (out / "report.html").is_file()


def test_interrupted_run_keeps_what_was_done(sim_folder, tmp_path, monkeypatch):
    from legofn import pipeline as pipeline_module

    original = pipeline_module.Pipeline.process
    calls = {"n": 0}

    def process(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 12:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(pipeline_module.Pipeline, "process", process)
    out = tmp_path / "run"
    code = main(["run", str(sim_folder), "--sensor", "rs16", "--out", str(out), "--quiet"])
    assert code == 130
    assert len(read_poses(out / "poses_kitti.txt").poses) == 11
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["frames"] == 11
    assert (out / "map.pcd").is_file() and (out / "loops.csv").is_file()


def test_run_on_real_kitti_scans(tmp_path):
    out = tmp_path / "kitti"
    argv = ["run", str(KITTI_RAW), "--max-frames", "6", "--out", str(out), "--quiet"]
    assert main([*argv, "--no-report"]) == 0
    poses = read_poses(out / "poses_kitti.txt").poses
    assert len(poses) == 6
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    # A car at 3-5 m/s with a 10 Hz sensor: every step is decimetres, none is a jump.
    assert np.all(steps > 0.15) and np.all(steps < 0.8)
    assert json.loads((out / "summary.json").read_text())["frames"] == 6


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--start", "999"], "--start 999"),
        (["--config", "MISSING.yaml"], "MISSING.yaml"),
        (["--gt", "MISSING.txt"], "MISSING.txt"),
        (["--sensor", "nosuchsensor"], "unknown sensor"),
    ],
)
def test_bad_run_arguments_give_one_line(sim_folder, tmp_path, capsys, extra, message):
    code = main(["run", str(sim_folder), "--out", str(tmp_path / "r"), "--quiet", *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0]


def test_unknown_config_key_is_named(sim_folder, tmp_path, capsys):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("loop:\n  nonsense_key: 3\n")
    code = main(["run", str(sim_folder), "--config", str(cfg), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and "nonsense_key" in err


def test_missing_data_path(capsys):
    assert main(["run", "/no/such/folder"]) == 2
    assert "/no/such/folder" in capsys.readouterr().err


def test_python_api_process_trajectory_map():
    import legofn
    from legofn.datasets import open_dataset

    ds = open_dataset(KITTI_RAW)
    pipe = legofn.Pipeline(sensor="hdl64")
    for i in range(3):
        T = pipe.process(ds[i].points, ds[i].timestamp)
        assert T.shape == (4, 4)
    assert pipe.trajectory().shape == (3, 4, 4)
    assert pipe.map().shape[1] == 3 and len(pipe.map()) > 1000


def test_real_orchard_capture_standing_still(tmp_path):
    """The MTLS orchard platform stands still during its 20 VLP-16 frames (SOURCE.md)."""
    out = tmp_path / "orchard"
    argv = ["run", str(DATA / "orchard-vlp16-mtls"), "--out", str(out), "--quiet", "--no-report"]
    assert main(argv) == 0
    poses = read_poses(out / "poses_kitti.txt").poses
    assert len(poses) == 20
    assert np.linalg.norm(poses[:, :3, 3], axis=1).max() < 0.05


def test_labels_score_dynamic_removal(sim_folder, tmp_path):
    out = tmp_path / "labelled"
    argv = ["run", str(sim_folder), "--sensor", "rs16", "--out", str(out), "--quiet"]
    assert main([*argv, "--no-report", "--labels", str(sim_folder / "labels")]) == 0
    scores = json.loads((out / "summary.json").read_text())["dynamic_removal"]
    assert scores["dynamic_points"] > 0  # people walk through the demo orchard
    assert 0.0 <= scores["recall"] <= 1.0
    # Removing static structure would corrupt the map: it must stay a tiny share.
    assert scores["static_removed_share"] < 0.01


def test_labels_folder_must_exist(sim_folder, tmp_path, capsys):
    argv = ["run", str(sim_folder), "--sensor", "rs16", "--out", str(tmp_path / "r"), "--quiet"]
    assert main([*argv, "--no-report", "--labels", str(tmp_path / "nolabels")]) == 2
    assert "nolabels" in capsys.readouterr().err


def test_scan_with_too_few_points_warns_and_keeps_its_pose_line(tmp_path, capsys):
    from legofn.sim import simulate, write_kitti

    data = tmp_path / "few"
    write_kitti(simulate(scenario="demo", sensor="rs16", seed=0, frames=8), data)
    np.zeros((5, 4), np.float32).tofile(data / "velodyne" / "000003.bin")
    (data / "point_times" / "000003.bin").unlink(missing_ok=True)
    argv = ["run", str(data), "--sensor", "rs16", "--out", str(tmp_path / "r"), "--quiet"]
    assert main([*argv, "--no-report"]) == 0
    assert "scan 3" in capsys.readouterr().err
    assert len(read_poses(tmp_path / "r" / "poses_kitti.txt").poses) == 8
