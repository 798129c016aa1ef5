"""GNSS ground truth from sensor_msgs/NavSatFix messages in a ROS 1 / ROS 2 bag (or mcap)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.eval.gnss import geodetic_to_enu
from legofn.trajectory import Trajectory

NAVSATFIX_TYPES = ("sensor_msgs/msg/NavSatFix", "sensor_msgs/NavSatFix")
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
STATUS_NO_FIX = -1  # sensor_msgs/NavSatStatus


def is_bag(path: str | Path) -> bool:
    path = Path(path)
    return path.suffix in BAG_SUFFIXES or (path.is_dir() and (path / "metadata.yaml").is_file())


def read_navsatfix(path: str | Path, topic: str | None = None) -> Trajectory:
    """Fixes of one NavSatFix topic (the only one unless given) as a position-only trajectory in
    a local East-North-Up frame at the first fix. Messages without a fix are dropped."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
    try:
        reader.open()
    except Exception as e:  # rosbags raises several error types for unreadable bags
        raise InputError(path, f"not a readable bag ({e})") from None
    try:
        fixes = [c for c in reader.connections if c.msgtype in NAVSATFIX_TYPES]
        topics = sorted({c.topic for c in fixes})
        if topic is None and len(topics) == 1:
            topic = topics[0]
        if topic is None or topic not in topics:
            raise InputError(path, f"choose one NavSatFix topic of: {', '.join(topics) or 'none'}")
        rows = []
        for connection, log_ns, raw in reader.messages([c for c in fixes if c.topic == topic]):
            msg = reader.deserialize(raw, connection.msgtype)
            if msg.status.status <= STATUS_NO_FIX:
                continue
            stamp = msg.header.stamp
            t = stamp.sec + stamp.nanosec * 1e-9 if (stamp.sec or stamp.nanosec) else log_ns * 1e-9
            rows.append((t, msg.latitude, msg.longitude, msg.altitude))
    finally:
        reader.close()
    rows = [r for r in rows if np.all(np.isfinite(r))]
    if len(rows) < 3:
        raise InputError(path, f"topic {topic} has {len(rows)} valid fixes, need at least 3")
    data = np.asarray(sorted(rows))
    return Trajectory(geodetic_to_enu(data[:, 1], data[:, 2], data[:, 3]), None, data[:, 0])
