"""ROS 1 bags and ROS 2 bags (sqlite3 or mcap) with sensor_msgs/PointCloud2, read with the
`rosbags` package (no ROS install). The clouds are decoded from the message's own field table
(name, offset, datatype, count) with numpy, so any driver's point layout works."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from legofn.datasets import sidecars
from legofn.datasets.base import Dataset, Frame
from legofn.datasets.fields import frame_from_fields
from legofn.errors import InputError

POINTCLOUD2 = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
# sensor_msgs/PointField datatypes -> numpy
_DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def decode_pointcloud2(msg, source: str) -> dict[str, np.ndarray]:
    """The fields of a PointCloud2 message as arrays (padding between rows dropped)."""
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for field in msg.fields:
        if field.datatype not in _DATATYPES:
            raise InputError(source, f"field {field.name}: unknown datatype {field.datatype}")
        code = order + _DATATYPES[field.datatype]
        names.append(field.name)
        formats.append((code, (field.count,)) if field.count > 1 else code)
        offsets.append(field.offset)
    dtype = np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step}
    )
    width, height = int(msg.width), int(msg.height)
    data = np.asarray(msg.data, dtype=np.uint8)
    if msg.point_step * width > msg.row_step or len(data) < msg.row_step * height:
        raise InputError(source, "PointCloud2 data is shorter than width x height points")
    rows = data[: msg.row_step * height].reshape(height, msg.row_step)[:, : msg.point_step * width]
    points = np.ascontiguousarray(rows).view(dtype).ravel()
    return {name: points[name].astype(points[name].dtype.newbyteorder("=")) for name in names}


class RosBag(Dataset):
    """The PointCloud2 messages of one topic."""

    def __init__(self, path: Path, topic: str | None, gt: Path | None):
        super().__init__(path)
        self._bag = path if path.is_dir() or path.suffix.lower() == ".bag" else path.parent
        with self._reader() as reader:
            self.loader = "rosbag2" if reader.is2 else "rosbag1"
            clouds = sorted({c.topic for c in reader.connections if c.msgtype in POINTCLOUD2})
            self.topic = _pick_topic(path, clouds, topic)
            self._duration_s = (reader.end_time - reader.start_time) * 1e-9
            self._count = sum(c.msgcount for c in reader.connections if c.topic == self.topic)
        self._timestamps: np.ndarray | None = None
        if gt is not None:
            self.gt_poses = sidecars.ground_truth(gt, None, self.timestamps)
            self.gt_source = str(gt)

    @contextlib.contextmanager
    def _reader(self):
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        # Bags without embedded definitions (older ROS 2) fall back to the standard types.
        reader = AnyReader([self._bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        try:
            reader.open()
        except Exception as e:  # rosbags raises several error types for unreadable bags
            raise InputError(self.path, f"not a readable bag ({e})") from None
        try:
            yield reader
        finally:
            reader.close()

    def _messages(self) -> Iterator[tuple[int, object]]:
        """(log time ns, PointCloud2) of the topic, in time order."""
        with self._reader() as reader:
            connections = [c for c in reader.connections if c.topic == self.topic]
            for connection, log_ns, raw in reader.messages(connections=connections):
                yield log_ns, reader.deserialize(raw, connection.msgtype)

    @staticmethod
    def _stamp_s(log_ns: int, msg) -> float:
        stamp = msg.header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:  # some drivers leave it empty
            return log_ns * 1e-9
        return stamp.sec + stamp.nanosec * 1e-9

    def __len__(self) -> int:
        return self._count

    @property
    def duration_s(self) -> float:
        return self._duration_s  # from the bag's index: no pass over the messages

    @property
    def timestamps(self) -> np.ndarray:
        if self._timestamps is None:  # one pass over the topic, only when asked
            self._timestamps = np.array([self._stamp_s(t, m) for t, m in self._messages()])
        return self._timestamps

    def frames(self, indices: Iterable[int]) -> Iterator[Frame]:
        wanted = iter(sorted(set(indices)))
        target = next(wanted, None)
        if target is None:
            return
        for i, (log_ns, msg) in enumerate(self._messages()):
            if i == target:
                yield self._to_frame(i, log_ns, msg)
                target = next(wanted, None)
                if target is None:
                    return

    def __iter__(self) -> Iterator[Frame]:
        for i, (log_ns, msg) in enumerate(self._messages()):
            yield self._to_frame(i, log_ns, msg)

    def _frame(self, index: int) -> Frame:
        return next(self.frames([index]))

    def _to_frame(self, index: int, log_ns: int, msg) -> Frame:
        source = f"{self.path}:{self.topic}#{index}"
        fields = decode_pointcloud2(msg, source)
        return frame_from_fields(fields, index, self._stamp_s(log_ns, msg), source)

    def _describe(self) -> dict:
        return {"topic": self.topic}


def _pick_topic(path: Path, clouds: list[str], topic: str | None) -> str:
    if topic is None:
        if not clouds:
            raise InputError(path, "no sensor_msgs/PointCloud2 topic")
        if len(clouds) > 1:
            raise InputError(
                path, f"several PointCloud2 topics ({', '.join(clouds)}): choose one with --topic"
            )
        return clouds[0]
    if topic not in clouds:
        others = ", ".join(clouds) or "none"
        raise InputError(path, f"no PointCloud2 topic '{topic}' (PointCloud2 topics: {others})")
    return topic


def open_bag(path: Path, topic: str | None, gt: Path | None) -> RosBag:
    if path.suffix.lower() in (".db3", ".mcap") and not (path.parent / "metadata.yaml").is_file():
        raise InputError(path, "a ROS 2 bag file needs the bag folder's metadata.yaml beside it")
    return RosBag(path, topic, gt)
