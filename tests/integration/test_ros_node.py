"""`legofn ros`: the ROS 1 node against a real roscore on 127.0.0.1 (a free port), fed by `rosbag
play` with a bag of a simulated orchard, and by hand with bad messages. The tests skip when ROS 1
is not installed (bash scripts/setup.sh ros). The live run loop behind the node, which needs no
ROS, is tested in test_ros_live.py."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest
import yaml
from ros_helpers import (
    ROOT,
    STAMP0_S,
    fake_cloud,
    free_port,
    stop_process,
    wait_until,
    write_bag,
)

FRAMES = 60  # 6 s of a 10 Hz rs16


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


@pytest.fixture(scope="module")
def roscore(tmp_path_factory):
    """A roscore of its own on 127.0.0.1; this process joins it as the node /legofn_test."""
    _ros_or_skip()
    home = tmp_path_factory.mktemp("ros_home")
    port = free_port()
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
        stop_process(core)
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
            stop_process(p)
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
