"""The checks a received cloud passes before the live run loop (legofn.ros.live) hands it to the
pipeline, free of any ROS client library. A cloud that fails one raises BadMessage; the run loop
counts it by `kind` in summary.json's bad_messages and warns with `detail` once per kind."""

from __future__ import annotations

import types

import numpy as np

from legofn.datasets.fields import frame_from_fields
from legofn.datasets.rosbag import decode_pointcloud2
from legofn.errors import InputError


class BadMessage(Exception):
    """An unusable cloud: `kind` is what it is counted as, `detail` why it was skipped."""

    def __init__(self, kind: str, detail: str):
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def cloud_to_frame(cloud, stamp_s: float, last_stamp_s: float, index: int, source: str):
    """The cloud (PointCloud2's fields) as a Frame, or BadMessage raised: a stamp not after the
    last used scan's, no points, no x/y/z field or unreadable data, or only NaN or inf points."""
    if stamp_s <= last_stamp_s:
        raise BadMessage(
            "stamp not increasing",
            f"stamp {stamp_s:.6f} s is not after the previous scan's {last_stamp_s:.6f} s",
        )
    if int(cloud.width) * int(cloud.height) == 0 or len(cloud.data) == 0:
        raise BadMessage("empty cloud", "no points")
    try:
        fields = decode_pointcloud2(_with_array_data(cloud), source)
        frame = frame_from_fields(fields, index, stamp_s, source)
    except InputError as e:
        kind = "no x/y/z field" if "field (fields:" in str(e) else "unreadable cloud"
        raise BadMessage(kind, e.problem) from None
    if len(frame.points) == 0:
        raise BadMessage("NaN cloud", f"all {frame.num_invalid} points NaN or inf")
    return frame


def _with_array_data(cloud) -> object:
    """The cloud with `data` as a uint8 array (rospy gives bytes, rclpy an array.array)."""
    data = cloud.data
    if isinstance(data, np.ndarray):
        return cloud
    view = types.SimpleNamespace(**{k: getattr(cloud, k) for k in _CLOUD_ATTRS})
    view.data = np.frombuffer(data, dtype=np.uint8)
    return view


_CLOUD_ATTRS = ("fields", "is_bigendian", "point_step", "row_step", "width", "height")
