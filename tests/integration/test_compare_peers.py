"""Peers for `legofn compare`: run folder written like `legofn run`'s, clear skip messages."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from legofn import peers
from legofn.io import read_poses

SCANS = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "kitti-raw-sfnd-seq"


def _straight_line_peer(frames):
    """A stand-in peer: drives 1 m forward per scan."""
    stamps = [f.timestamp for f in frames]
    poses = np.tile(np.eye(4), (len(stamps), 1, 1))
    poses[:, 0, 3] = np.arange(len(stamps))
    return peers.PeerResult(poses, np.asarray(stamps), np.full(len(stamps), 5.0))


def test_peer_run_folder_has_what_compare_reads(tmp_path, monkeypatch):
    monkeypatch.setitem(peers.PEERS, "line", ("numpy", _straight_line_peer))
    summary = peers.run_peer_on_dataset("line", str(SCANS), tmp_path, start=1, max_frames=3)
    traj = read_poses(tmp_path / "poses_tum.txt")
    assert len(traj.poses) == 3 and np.all(np.diff(traj.timestamps) > 0)
    assert len(read_poses(tmp_path / "poses_kitti.txt").poses) == 3
    assert summary["frames"] == 3 and summary["path_length_m"] == pytest.approx(2.0)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    for key in ("wall_time_s", "cpu_time_s", "cpu_percent", "peak_rss_mb", "scans_per_s"):
        assert summary[key] > 0, key
    timing = (tmp_path / "timing.csv").read_text().splitlines()
    assert timing[0] == "scan,total_ms" and timing[1].startswith("1,") and len(timing) == 4


def test_missing_peer_is_one_clear_line(tmp_path, monkeypatch):
    monkeypatch.setitem(peers.PEERS, "kiss-nothing", ("kiss_nothing_here", _straight_line_peer))
    reason = peers.missing_reason("kiss-nothing")
    assert reason == f"kiss-nothing is not installed ({peers.INSTALL_HINT})"
    with pytest.raises(peers.PeerUnavailable, match="not installed"):
        peers.run_peer_on_dataset("kiss-nothing", str(SCANS), tmp_path)
    with pytest.raises(peers.InputError, match="unknown peer 'loam'"):
        peers.missing_reason("loam")


def test_peer_command_line(tmp_path):
    """kiss-icp on three real scans when installed; otherwise the skip message, exit 3."""
    out = tmp_path / "kiss"
    cmd = [sys.executable, "-m", "legofn.peers", "kiss-icp", str(SCANS), "--out", str(out),
           "--max-frames", "3"]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if peers.missing_reason("kiss-icp") is None:
        assert r.returncode == 0, r.stderr[-2000:]
        poses = read_poses(out / "poses_kitti.txt").poses
        assert len(poses) == 3 and np.allclose(poses[0], np.eye(4))
        # KITTI raw drives at a few m/s, 10 scans/s: tens of centimetres per scan
        assert 0.05 < np.linalg.norm(poses[2, :3, 3]) < 5.0
    else:
        assert r.returncode == 3 and r.stderr.strip().count("\n") == 0
        assert "kiss-icp is not installed" in r.stderr


def test_kiss_icp_poses_are_moved_to_the_sweep_start():
    """KISS-ICP de-skews to the sweep end; at constant velocity the sweep start is one motion
    back, which is where the previous sweep ended. Without de-skewing nothing moves."""
    rng = np.random.default_rng(0)
    step = np.eye(4)
    step[:3, :3] = np.array(
        [[np.cos(0.1), -np.sin(0.1), 0], [np.sin(0.1), np.cos(0.1), 0], [0, 0, 1]]
    )
    step[:3, 3] = rng.normal(size=3)
    T_prev_end = np.eye(4)
    T_prev_end[:3, 3] = rng.normal(size=3)
    T_end = T_prev_end @ step
    assert np.allclose(peers._sweep_start_pose(T_end, step, deskewed=True), T_prev_end)
    assert np.allclose(peers._sweep_start_pose(T_end, step, deskewed=False), T_end)
