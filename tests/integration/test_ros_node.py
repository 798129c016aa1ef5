"""`legofn ros`. The live run loop (legofn.ros.live) with a stand-in pipeline, no ROS needed;
then the ROS 1 node itself against a real roscore on 127.0.0.1 (a free port), fed by `rosbag
play` with a bag of a simulated orchard, and by hand with bad messages. The ROS tests skip when
ROS 1 is not installed (bash scripts/setup.sh ros)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest
import yaml
from legofn.runner import RunOptions

# The checkout: the first folder above this file with a pyproject.toml.
ROOT = next(d for d in Path(__file__).resolve().parents if (d / "pyproject.toml").is_file())
STAMP0_S = 1_700_000_000.0
FRAMES = 60  # 6 s of a 10 Hz rs16
RS16_ANGLES_DEG = np.arange(-15.0, 16.0, 2.0)

# (name, offset, PointField datatype) and point_step of each driver's cloud: velodyne_pointcloud
# (time: s since the sweep start), rslidar_sdk (timestamp: absolute s), ouster_ros (t: ns).
LAYOUTS = {
    "velodyne": ([("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7),
                  ("ring", 16, 4), ("time", 18, 7)], 22),
    "robosense": ([("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7),
                   ("ring", 16, 4), ("timestamp", 18, 8)], 26),
    "ouster": ([("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 16, 7), ("t", 20, 6),
                ("reflectivity", 24, 4), ("ring", 26, 4), ("ambient", 28, 4),
                ("range", 32, 6)], 48),
}  # fmt: skip
_NUMPY = {4: "<u2", 6: "<u4", 7: "<f4", 8: "<f8"}


def cloud_bytes(layout: str, xyz, point_time_s, stamp_s: float, ring=None):
    """(fields, point_step, data) of a cloud in a driver's layout."""
    spec, step = LAYOUTS[layout]
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    dtype = np.dtype(
        {
            "names": [n for n, _, _ in spec],
            "formats": [_NUMPY[d] for _, _, d in spec],
            "offsets": [o for _, o, _ in spec],
            "itemsize": step,
        }
    )
    pts = np.zeros(len(xyz), dtype=dtype)
    pts["x"], pts["y"], pts["z"] = xyz.T
    pts["intensity"] = 10.0
    if ring is None:
        elevation_deg = np.degrees(np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])))
        ring = np.abs(elevation_deg[:, None] - RS16_ANGLES_DEG).argmin(axis=1)
    pts["ring"] = ring
    t = np.asarray(point_time_s, dtype=np.float64)
    if layout == "velodyne":
        pts["time"] = t
    elif layout == "robosense":
        pts["timestamp"] = stamp_s + t
    else:
        pts["t"] = np.round(t * 1e9)
    return spec, step, pts.tobytes()


def fake_cloud(layout, xyz, point_time_s, stamp_s, ring=None, names=None):
    spec, step, data = cloud_bytes(layout, xyz, point_time_s, stamp_s, ring)
    names = names or [n for n, _, _ in spec]
    fields = [
        types.SimpleNamespace(name=m, offset=o, datatype=d, count=1)
        for m, (_, o, d) in zip(names, spec, strict=True)
    ]
    n = len(data) // step
    return types.SimpleNamespace(
        fields=fields,
        is_bigendian=False,
        point_step=step,
        row_step=step * n,
        width=n,
        height=1,
        data=data,
    )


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


def wait_until(condition, timeout_s: float, what: str):
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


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


# -- the ROS 1 node -----------------------------------------------------------------------------


def _ros_or_skip():
    from legofn.errors import LegofnError
    from legofn.ros import import_rospy

    missing = [t for t in ("roscore", "rosbag", "roslaunch") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"ROS 1 is not installed (no {missing[0]}): bash scripts/setup.sh ros")
    try:
        return import_rospy()
    except LegofnError as e:
        pytest.skip(str(e))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(process: subprocess.Popen, timeout_s: float = 20.0) -> int:
    """SIGINT to the process group, then SIGKILL when it does not exit."""
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(5)
    return process.returncode


@pytest.fixture(scope="module")
def roscore(tmp_path_factory):
    """A roscore of its own on 127.0.0.1; this process joins it as the node /legofn_test."""
    _ros_or_skip()
    home = tmp_path_factory.mktemp("ros_home")
    port = _free_port()
    env = {
        "ROS_MASTER_URI": f"http://127.0.0.1:{port}",
        "ROS_IP": "127.0.0.1",
        "ROS_HOME": str(home),
        "ROS_PACKAGE_PATH": str(ROOT / "ros"),
    }
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    log = open(home / "roscore.log", "w")  # noqa: SIM115
    core = subprocess.Popen(
        ["roscore", "-p", str(port)], stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )
    try:
        import rosgraph

        wait_until(lambda: rosgraph.is_master_online(), 30, "roscore")
        rospy = _ros_or_skip()
        rospy.init_node("legofn_test", disable_signals=True)
        yield types.SimpleNamespace(env={**os.environ}, home=home, rospy=rospy)
    finally:
        with contextlib.suppress(Exception):
            import rospy

            rospy.signal_shutdown("tests done")
        _stop(core)
        log.close()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@pytest.fixture(scope="module")
def orchard():
    """A simulated rs16 drive through an orchard, FRAMES scans."""
    from legofn.sim import simulate

    return simulate(scenario="demo", sensor="rs16", seed=0, frames=FRAMES)


def write_bag(seq, path: Path, topic: str = "/points_raw") -> list[float]:
    """A ROS 1 bag of the scans in the RoboSense driver's layout; returns the stamps (ns)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    pc2 = "sensor_msgs/msg/PointCloud2"
    stamps = []
    with Writer(path) as writer:
        conn = writer.add_connection(topic, pc2, typestore=store)
        for i, (scan, point_t) in enumerate(zip(seq.scans, seq.point_times, strict=True)):
            stamp_s = STAMP0_S + float(seq.times[i] - seq.times[0])
            spec, step, data = cloud_bytes("robosense", scan[:, :3], point_t, stamp_s)
            sec, nsec = int(stamp_s), round((stamp_s % 1) * 1e9)
            msg = T[pc2](
                header=T["std_msgs/msg/Header"](
                    seq=i,
                    stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                    frame_id="rslidar",
                ),
                height=1,
                width=len(data) // step,
                fields=[
                    T["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=d, count=1)
                    for n, o, d in spec
                ],
                is_bigendian=False,
                point_step=step,
                row_step=len(data),
                data=np.frombuffer(data, dtype=np.uint8),
                is_dense=True,
            )
            writer.write(conn, sec * 10**9 + nsec, store.serialize_ros1(msg, pc2))
            stamps.append(sec * 10**9 + nsec)
    return stamps


@contextlib.contextmanager
def node(roscore, out: Path, *extra: str, command=None):
    """`legofn ros --sensor rs16 --out OUT EXTRA...` (or `command`) until the node's save
    service is up; stopped with SIGINT (then SIGKILL) at the end."""
    log_path = out.parent / f"{out.name}.log"
    command = command or [
        sys.executable, "-m", "legofn", "ros", "--sensor", "rs16", "--out", str(out), *extra
    ]  # fmt: skip
    with open(log_path, "w") as log:
        p = subprocess.Popen(
            command,
            env=roscore.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            try:
                roscore.rospy.wait_for_service("/legofn/save", timeout=90)
            except Exception:
                raise AssertionError(f"node did not start: {log_path.read_text()}") from None
            yield p
        finally:
            _stop(p)
    p.log = log_path.read_text()


class Odometry:
    """Subscribes to /legofn/odometry with the node's own message class (md5 checked by ROS)."""

    def __init__(self, rospy):
        from legofn.ros.ros1 import ODOMETRY_TOPIC, nav_msgs_types

        self.messages = []
        self.sub = rospy.Subscriber(ODOMETRY_TOPIC, nav_msgs_types()[0], self.messages.append)

    def positions(self):
        return np.array([[m.pose.pose.position.x, m.pose.pose.position.y,
                          m.pose.pose.position.z] for m in self.messages])  # fmt: skip


def save(rospy) -> tuple[bool, str]:
    from std_srvs.srv import Trigger

    response = rospy.ServiceProxy("/legofn/save", Trigger)()
    return response.success, response.message


def test_played_bag_gives_legofn_run_odometry_without_drops(roscore, orchard, tmp_path, capsys):
    from legofn.cli import main

    bag = tmp_path / "orchard.bag"
    stamps = write_bag(orchard, bag)
    reference = tmp_path / "run"
    assert main(["run", str(bag), "--sensor", "rs16", "--out", str(reference), "--quiet",
                 "--no-report"]) == 0  # fmt: skip
    expected = np.loadtxt(reference / "poses_kitti.txt").reshape(-1, 3, 4)[:, :, 3]

    from legofn.ros.ros1 import MAP_TOPIC, PATH_TOPIC, nav_msgs_types
    from sensor_msgs.msg import PointCloud2
    from tf2_msgs.msg import TFMessage

    rospy = roscore.rospy
    odometry = Odometry(rospy)
    paths, maps, tfs = [], [], []
    subs = [
        rospy.Subscriber(PATH_TOPIC, nav_msgs_types()[1], paths.append),
        rospy.Subscriber(MAP_TOPIC, PointCloud2, maps.append),
        rospy.Subscriber("/tf", TFMessage, tfs.append),
    ]
    out = tmp_path / "live"
    with node(roscore, out, "--points-topic", "/points_raw") as p:
        wait_until(lambda: odometry.sub.get_num_connections() > 0, 20, "odometry connection")
        play = subprocess.run(
            ["rosbag", "play", "--wait-for-subscribers", "-q", str(bag)],
            env=roscore.env,
            capture_output=True,
            text=True,
            timeout=FRAMES / 10 + 60,
        )
        assert play.returncode == 0, play.stderr
        wait_until(lambda: len(odometry.messages) >= FRAMES, 30, "the last odometry")
        ok, message = save(rospy)
        assert ok, message
        summary = yaml.safe_load((out / "summary.json").read_text())
        # The save republishes the path and the map as saved.
        wait_until(lambda: paths and len(paths[-1].poses) == FRAMES, 20, "the full path")
        wait_until(lambda: maps, 20, "the map")
    for sub in subs:
        sub.unregister()
    assert p.returncode == 0, p.log  # Ctrl-C: saved again and exited cleanly

    assert summary["scans_received"] == FRAMES
    assert summary["scans_dropped"] == 0
    assert summary["frames"] == FRAMES
    for name in ("config.yaml", "poses_kitti.txt", "poses_tum.txt", "timing.csv", "loops.csv",
                 "loops_poses.csv", "map.pcd", "summary.json", "report.html"):  # fmt: skip
        assert (out / name).is_file(), name
    m = odometry.messages
    assert [msg.header.stamp.to_nsec() for msg in m] == stamps
    assert {(msg.header.frame_id, msg.child_frame_id) for msg in m} == {("map", "rslidar")}
    ate_m = np.sqrt(np.mean(np.sum((odometry.positions() - expected) ** 2, axis=1)))
    saved = np.loadtxt(out / "poses_kitti.txt").reshape(-1, 3, 4)[:, :, 3]
    saved_ate_m = np.sqrt(np.mean(np.sum((saved - expected) ** 2, axis=1)))
    assert ate_m < 0.01 and saved_ate_m < 0.01
    path_xyz = [[q.pose.position.x, q.pose.position.y, q.pose.position.z] for q in paths[-1].poses]
    np.testing.assert_allclose(path_xyz, saved, atol=1e-6)
    assert paths[-1].header.frame_id == "map"
    tf = [t for msg in tfs for t in msg.transforms]
    assert len(tf) == FRAMES and {(t.header.frame_id, t.child_frame_id) for t in tf} == {
        ("map", "rslidar")
    }
    tf_xyz = [[t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
              for t in tf]  # fmt: skip
    np.testing.assert_allclose(tf_xyz, odometry.positions())
    cloud = maps[-1]
    map_xyz = np.frombuffer(cloud.data, dtype="<f4").reshape(-1, 3)
    assert cloud.header.frame_id == "map" and cloud.width == len(map_xyz) > 1000
    assert np.isfinite(map_xyz).all()
    # The map lies along the driven path: most points within 40 m of it.
    near = np.linalg.norm(map_xyz[::50, None, :2] - saved[None, :, :2], axis=2).min(axis=1) < 40
    assert near.mean() > 0.9
    final = yaml.safe_load((out / "summary.json").read_text())
    assert final["frames"] == FRAMES
    lat = final["latency_ms"]
    with capsys.disabled():
        print(
            f"\nlegofn ros, {FRAMES} rs16 scans played at 1x: {final['scans_dropped']} dropped, "
            f"latency receipt->odometry mean {lat['mean']:.1f} ms, p50 {lat['p50']:.1f} ms, "
            f"p95 {lat['p95']:.1f} ms, max {lat['max']:.1f} ms; odometry vs legofn run "
            f"ATE {ate_m * 1000:.2f} mm, saved poses {saved_ate_m * 1000:.2f} mm"
        )


def test_bad_messages_are_skipped_and_the_node_stays_up(roscore, orchard, tmp_path):
    rospy = roscore.rospy
    from sensor_msgs.msg import PointCloud2, PointField
    from std_msgs.msg import Header

    def cloud(i, stamp_s, xyz=None, names=None):
        xyz = orchard.scans[i][:, :3] if xyz is None else xyz
        t = orchard.point_times[i][: len(xyz)]
        c = fake_cloud("velodyne", xyz, t, stamp_s, names=names)
        fields = [PointField(f.name, f.offset, f.datatype, 1) for f in c.fields]
        return PointCloud2(
            Header(stamp=rospy.Time.from_sec(stamp_s), frame_id="velodyne"),
            c.height, c.width, fields, False, c.point_step, c.row_step, c.data, False,
        )  # fmt: skip

    n = len(orchard.scans[0])
    odometry = Odometry(rospy)
    pub = rospy.Publisher("/velodyne_points", PointCloud2, queue_size=20)
    out = tmp_path / "live"
    # Through the launch file, as on a robot.
    launch = ["roslaunch", str(ROOT / "ros" / "legofn.launch"), "sensor:=rs16",
              "points_topic:=/velodyne_points", f"out:={out}"]  # fmt: skip
    with node(roscore, out, command=launch) as p:
        wait_until(lambda: pub.get_num_connections() > 0, 20, "the node's subscription")
        wait_until(lambda: odometry.sub.get_num_connections() > 0, 20, "odometry connection")
        messages = [
            cloud(0, STAMP0_S),
            cloud(1, STAMP0_S + 0.1, names=["a", "b", "c", "intensity", "ring", "time"]),
            cloud(1, STAMP0_S + 0.2, xyz=np.zeros((0, 3))),
            cloud(1, STAMP0_S + 0.3, xyz=np.full((n, 3), np.nan)),
            cloud(1, STAMP0_S + 0.4),
            cloud(2, STAMP0_S + 0.35),  # stamp going backwards
            cloud(2, STAMP0_S + 0.5),
        ]
        for msg in messages:
            pub.publish(msg)
            time.sleep(0.1)
        wait_until(lambda: len(odometry.messages) >= 3, 30, "three odometry messages")
        ok, message = save(rospy)
        assert ok and "saved 3 scans" in message, message
        kill = subprocess.run(["rosnode", "kill", "/legofn"], env=roscore.env,
                              capture_output=True, text=True, timeout=30)  # fmt: skip
        assert kill.returncode == 0, kill.stderr
        p.wait(30)  # the node is required: roslaunch ends with it
    assert p.returncode == 0 and "process has finished cleanly" in p.log, p.log
    stamps = [m.header.stamp.to_sec() for m in odometry.messages]
    assert stamps == pytest.approx([STAMP0_S, STAMP0_S + 0.4, STAMP0_S + 0.5])
    summary = yaml.safe_load((out / "summary.json").read_text())
    assert summary["frames"] == 3
    assert summary["bad_messages"] == {
        "no x/y/z field": 1,
        "empty cloud": 1,
        "NaN cloud": 1,
        "stamp not increasing": 1,
    }
    for reason in ("no x/y/z field", "no points", "NaN or inf", "not after the previous"):
        assert reason in p.log, p.log


def test_roslaunch_starts_the_node_from_the_launch_file(roscore):
    p = subprocess.run(
        ["roslaunch", "--args", "legofn", str(ROOT / "ros" / "legofn.launch"), "sensor:=rs16",
         "points_topic:=/rslidar_points", "out:=/tmp/run"],
        env=roscore.env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert any(word.endswith("ros/legofn_node") for word in p.stdout.split()), p.stdout
    assert "--sensor rs16 --points-topic /rslidar_points" in p.stdout
    assert "__name:=legofn" in p.stdout
