"""What test_ros_live.py (the run loop, no ROS) and test_ros_node.py (the ROS 1 node) share:
clouds in the byte layouts of three LiDAR drivers, a ROS 1 bag of them, and waiting for and
stopping processes. Not a test module: pytest puts this folder on sys.path, so the tests import
it as `ros_helpers`."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import time
import types
from pathlib import Path

import numpy as np

# The checkout: the first folder above this file with a pyproject.toml.
ROOT = next(d for d in Path(__file__).resolve().parents if (d / "pyproject.toml").is_file())
STAMP0_S = 1_700_000_000.0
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


def wait_until(condition, timeout_s: float, what: str):
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop_process(process: subprocess.Popen, timeout_s: float = 20.0) -> int:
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
