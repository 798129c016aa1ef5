"""`legofn ros` without ROS: the live run loop (legofn.ros.live) with a stand-in pipeline, the
one-line message when ROS 1 is missing, and the rviz view and launch file naming the node's
topics. None of these needs a ROS master; the ROS 1 node itself is tested in test_ros_node.py."""

from __future__ import annotations

import subprocess
import sys
import time
import types

import numpy as np
import pytest
import yaml
from legofn.runner import RunOptions
from ros_helpers import LAYOUTS, ROOT, STAMP0_S, fake_cloud


def small_scan(n: int = 200, seed: int = 0):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-10, 10, (n, 3))
    return xyz, np.linspace(0.0, 0.099, n)


# -- the live run loop, no ROS ------------------------------------------------------------------


class StandInPipeline:
    """Records what the run loop passes; the pose of scan k is a k m step along x."""

    sensor = types.SimpleNamespace(name="stand-in")

    def __init__(self, delay_s: float = 0.0, loop_at: int | None = None):
        self.delay_s = delay_s
        self.loop_at = loop_at  # this scan closes a loop with scan 0
        self.calls: list[dict] = []

    def process(self, points, timestamp, intensity=None, ring=None, time=None):
        if self.delay_s:
            _sleep(self.delay_s)
        self.calls.append(dict(points=points, stamp=timestamp, ring=ring, time=time))
        return self.trajectory()[-1]

    def last_frame(self):
        closed = len(self.calls) - 1 == self.loop_at
        return {
            "is_keyframe": True,
            "loop_closed": closed,
            "times_ms": {"total": 1.0},
            "loop_candidates": int(closed),
        }

    def trajectory(self):
        poses = np.tile(np.eye(4), (len(self.calls), 1, 1))
        poses[:, 0, 3] = np.arange(len(self.calls))
        return poses

    def map(self):
        return np.zeros((0, 3))

    def loop_events(self):
        if self.loop_at is None or len(self.calls) <= self.loop_at:
            return []
        event = dict(query=self.loop_at, match=0, method="fn", fitness=0.1, inliers=100)
        return [dict(event, accepted=True, reason="ok", time_ms=1.0)]


_sleep = time.sleep


class Recorder:
    def __init__(self):
        self.poses, self.paths, self.maps, self.segments = [], [], [], []

    def odometry(self, scan, T):
        self.poses.append((scan.stamp_s, scan.frame_id, np.array(T)))

    def path(self, stamps, poses):
        self.paths.append(len(poses))

    def map(self, points):
        self.maps.append(len(points))

    def loops(self, segments):
        self.segments.append(np.array(segments))

    def wanted(self, name):
        return True


def live_run(tmp_path, pipeline, queue_size=10, report=False):
    from legofn.ros.live import LiveRun

    warnings: list[str] = []
    outputs = Recorder()
    run = LiveRun(
        lambda frames: (pipeline, {"sensor": "stand-in"}, "test"),
        RunOptions(out_dir=tmp_path / "run", progress=False),
        outputs,
        topic="/points_raw",
        log=lambda m: None,
        warn=warnings.append,
        queue_size=queue_size,
        report=report,
    )
    run.start()
    return run, outputs, warnings


def submit(run, cloud, stamp_s, frame_id="lidar"):
    from legofn.ros.live import Scan

    run.submit(Scan(cloud, stamp_s, frame_id, time.perf_counter()))


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_live_reads_ring_and_point_time_of_each_driver_layout(tmp_path, layout):
    pipeline = StandInPipeline()
    run, outputs, warnings = live_run(tmp_path, pipeline)
    xyz, t = small_scan()
    xyz[5] = np.nan  # organized clouds carry NaN points: dropped, the cloud is used
    ring = np.arange(len(xyz)) % 16
    submit(run, fake_cloud(layout, xyz, t, STAMP0_S, ring=ring), STAMP0_S, frame_id="os_sensor")
    run.close()
    assert not warnings
    (call,) = pipeline.calls
    keep = np.arange(len(xyz)) != 5
    np.testing.assert_allclose(call["points"], xyz[keep], atol=1e-5)
    np.testing.assert_array_equal(call["ring"], ring[keep])
    np.testing.assert_allclose(call["time"], t[keep] - t[keep].min(), atol=2e-6)  # seconds
    assert call["stamp"] == STAMP0_S
    assert [(s, f) for s, f, _ in outputs.poses] == [(STAMP0_S, "os_sensor")]


def test_live_auto_sensor_starts_the_pipeline_from_the_first_usable_scans(tmp_path):
    from legofn.ros.live import LiveRun

    pipeline, seen = StandInPipeline(), []

    def make_pipeline(frames):
        seen.append([f.timestamp for f in frames])
        return pipeline, {"sensor": "stand-in"}, "detected"

    run = LiveRun(
        make_pipeline,
        RunOptions(out_dir=tmp_path / "run", progress=False),
        Recorder(),
        topic="/points",
        log=lambda m: None,
        auto_frames=3,
        report=False,
    )
    run.start()
    xyz, t = small_scan()
    empty = fake_cloud("ouster", xyz[:0], t[:0], 0.0)
    for i, cloud in enumerate([fake_cloud("ouster", xyz, t, 0.0), empty] + 3 * [None]):
        submit(run, cloud or fake_cloud("ouster", xyz, t, 0.0), STAMP0_S + 0.1 * i)
    summary = run.close()
    assert seen == [pytest.approx(STAMP0_S + np.array([0.0, 0.2, 0.3]))]  # the empty one skipped
    assert [c["stamp"] for c in pipeline.calls] == pytest.approx(
        STAMP0_S + np.array([0, 2, 3, 4]) * 0.1
    )
    assert summary["frames"] == 4 and summary["bad_messages"] == {"empty cloud": 1}


def test_live_skips_bad_messages_and_keeps_running(tmp_path):
    pipeline = StandInPipeline()
    run, outputs, warnings = live_run(tmp_path, pipeline)
    xyz, t = small_scan()
    good = fake_cloud("velodyne", xyz, t, 0.0)
    no_x = fake_cloud("velodyne", xyz, t, 0.0, names=["a", "b", "c", "i", "ring", "time"])
    empty = fake_cloud("velodyne", xyz[:0], t[:0], 0.0)
    nan = fake_cloud("velodyne", np.full_like(xyz, np.nan), t, 0.0)
    sequence = [
        (good, 0.0),
        (no_x, 0.1),
        (no_x, 0.2),  # the same problem again: counted, not logged again
        (empty, 0.3),
        (nan, 0.4),
        (good, 0.5),
        (good, 0.45),  # backwards
        (good, 0.5),  # repeated
        (good, 0.6),
    ]
    for cloud, dt in sequence:
        submit(run, cloud, STAMP0_S + dt)
    summary = run.close()
    assert [c["stamp"] - STAMP0_S for c in pipeline.calls] == pytest.approx([0.0, 0.5, 0.6])
    assert summary["frames"] == 3 and summary["scans_received"] == len(sequence)
    assert summary["bad_messages"] == {
        "no x/y/z field": 2,
        "empty cloud": 1,
        "NaN cloud": 1,
        "stamp not increasing": 2,
    }
    assert len(warnings) == 4, warnings  # once per reason
    assert any("no x/y/z field (fields: a, b, c" in w for w in warnings)
    assert len((tmp_path / "run" / "poses_kitti.txt").read_text().splitlines()) == 3


def test_live_drops_the_oldest_scans_when_behind_and_counts_them(tmp_path):
    pipeline = StandInPipeline(delay_s=0.05)
    run, outputs, warnings = live_run(tmp_path, pipeline, queue_size=3)
    xyz, t = small_scan(50)
    cloud = fake_cloud("velodyne", xyz, t, 0.0)
    for i in range(30):  # 30 scans at once, 50 ms of work each
        submit(run, cloud, STAMP0_S + 0.1 * i)
    summary = run.close()
    assert summary["scans_dropped"] > 0
    assert summary["frames"] + summary["scans_dropped"] == 30
    assert summary["frames"] <= 3 + 2  # at most the queue, the one in work and a straggler
    assert pipeline.calls[-1]["stamp"] == pytest.approx(STAMP0_S + 2.9)  # the newest is kept
    assert any("dropped 1 scan" in w for w in warnings)


def test_live_save_mid_run_writes_a_complete_folder_and_goes_on(tmp_path):
    pipeline = StandInPipeline(loop_at=2)
    run, outputs, _ = live_run(tmp_path, pipeline)
    xyz, t = small_scan()
    cloud = fake_cloud("robosense", xyz, t, STAMP0_S)
    for i in range(3):
        submit(run, cloud, STAMP0_S + 0.1 * i)
    ok, message = run.save()
    assert ok and "saved 3 scans" in message, message
    out = tmp_path / "run"
    for name in ("config.yaml", "poses_kitti.txt", "poses_tum.txt", "timing.csv", "loops.csv"):
        assert (out / name).is_file(), name
    assert len((out / "poses_kitti.txt").read_text().splitlines()) == 3
    for i in range(3, 5):
        submit(run, cloud, STAMP0_S + 0.1 * i)
    summary = run.close()
    assert summary["frames"] == 5
    kitti = np.loadtxt(out / "poses_kitti.txt").reshape(-1, 3, 4)
    np.testing.assert_allclose(kitti[:, 0, 3], np.arange(5))  # snapshot + appended lines
    header = (out / "timing.csv").read_text().splitlines()[0].split(",")
    assert "latency_ms" in header and len((out / "timing.csv").read_text().splitlines()) == 6
    # Paths at the first scan, the loop closure (3 poses), the save (3), and at most 1 Hz between
    # (the publisher sends the latest of each kind in its turn).
    assert outputs.paths == sorted(outputs.paths) and outputs.paths[-1] >= 3
    # The accepted loop as a line from scan 2's position to scan 0's.
    np.testing.assert_allclose(outputs.segments[-1], [[[2, 0, 0], [0, 0, 0]]])


def test_save_before_any_scan_fails_with_a_reason(tmp_path):
    run, _, _ = live_run(tmp_path, StandInPipeline())
    ok, message = run.save()
    assert not ok and "no scan" in message
    assert run.close() is None
    assert not (tmp_path / "run").exists()


def test_legofn_ros_without_ros_says_how_to_install(tmp_path):
    code = (
        "import sys, legofn.ros as r; from pathlib import Path; "
        "r.SYSTEM_DIST_PACKAGES = Path('/nonexistent'); sys.modules['rospy'] = None; "
        "from legofn.cli import main; sys.exit(main(['ros', '--sensor', 'rs16']))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "bash scripts/setup.sh ros" in lines[0], p.stderr


def test_rviz_view_and_launch_file_name_the_node_topics():
    from legofn.ros import ros1

    rviz = yaml.safe_load((ROOT / "ros" / "legofn.rviz").read_text())
    manager = rviz["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == ros1.MAP_FRAME
    topics = {d.get("Topic") or d.get("Marker Topic") for d in manager["Displays"]}
    assert {ros1.MAP_TOPIC, ros1.PATH_TOPIC, ros1.LOOPS_TOPIC, ros1.ODOMETRY_TOPIC} <= topics
    launch = (ROOT / "ros" / "legofn.launch").read_text()
    for arg in ("sensor", "points_topic", "config", "out"):
        assert f'<arg name="{arg}"' in launch
