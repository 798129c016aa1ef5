"""Packet captures (.pcap) of Velodyne sensors (velodyne_decoder) and Ouster sensors
(ouster-sdk, with the sensor's metadata .json). Both decoders are the optional extra [pcap].

Each capture is read twice: once when opened (frame count and times, points discarded), then
streamed frame by frame, so a long capture never sits in memory."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from legofn.datasets import sidecars
from legofn.datasets.base import Dataset, Frame
from legofn.datasets.fields import frame_from_fields
from legofn.errors import InputError

_INSTALL = "pip install 'lego-loam-fn[pcap]'"


class _Capture(Dataset):
    def __init__(self, path: Path, gt: Path | None):
        super().__init__(path)
        self._timestamps = np.array([stamp for stamp, _ in self._decode(keep_points=False)])
        if len(self._timestamps) == 0:
            raise InputError(path, f"no complete {self.loader} frames in the capture")
        if gt is not None:
            self.gt_poses = sidecars.ground_truth(gt, None, self._timestamps)
            self.gt_source = str(gt)

    def _decode(self, keep_points: bool) -> Iterator[tuple[float, dict | None]]:
        """(timestamp s, fields or None) per frame, in capture order."""
        raise NotImplementedError

    def __len__(self) -> int:
        return len(self._timestamps)

    @property
    def timestamps(self) -> np.ndarray:
        return self._timestamps

    def frames(self, indices: Iterable[int]) -> Iterator[Frame]:
        wanted = set(indices)
        last = max(wanted, default=-1)
        for i, (stamp, fields) in enumerate(self._decode(keep_points=True)):
            if i > last:
                return
            if i in wanted:
                yield frame_from_fields(fields, i, stamp, f"{self.path}#{i}")

    def _frame(self, index: int) -> Frame:
        return next(self.frames([index]))


class VelodynePcap(_Capture):
    loader = "velodyne"

    def _decode(self, keep_points: bool):
        try:
            import velodyne_decoder as vd
        except ImportError:
            raise InputError(self.path, f"reading Velodyne captures needs {_INSTALL}") from None
        config = vd.Config()  # the model is told by the packets themselves
        try:
            for stamp, cloud in vd.read_pcap(str(self.path), config, as_pcl_structs=True):
                fields = {n: cloud[n] for n in cloud.dtype.names} if keep_points else None
                yield stamp.device, fields
        except (RuntimeError, ValueError) as e:
            raise InputError(self.path, f"not a readable Velodyne capture ({e})") from None


class OusterPcap(_Capture):
    loader = "ouster"

    def __init__(self, path: Path, metadata: Path, gt: Path | None):
        self.metadata = metadata
        super().__init__(path, gt)

    def _decode(self, keep_points: bool):
        try:
            from ouster.sdk import core, open_source
        except ImportError:
            raise InputError(self.path, f"reading Ouster captures needs {_INSTALL}") from None
        try:
            source = open_source(str(self.path), meta=[str(self.metadata)], index=False)
            info = source.sensor_info[0]
        except Exception as e:  # the SDK raises its own types for unreadable input
            raise InputError(self.path, f"not a readable Ouster capture ({e})") from None
        xyz_lut = core.XYZLut(info)
        for frame_set in source:
            for frame in frame_set.valid_frames():
                stamps_ns = frame.timestamp
                valid_columns = stamps_ns > 0
                start_ns = int(stamps_ns[valid_columns].min()) if valid_columns.any() else 0
                if not keep_points:
                    yield start_ns * 1e-9, None
                    continue
                yield start_ns * 1e-9, self._fields(frame, xyz_lut(frame), start_ns, core)

    @staticmethod
    def _fields(frame, xyz: np.ndarray, start_ns: int, core) -> dict:
        rows, columns = frame.h, frame.w
        valid = frame.field(core.ChanField.RANGE) > 0  # 0: no return
        # Ouster's row 0 is the top beam; ring 0 is the lowest one, as Velodyne drivers count.
        ring = np.broadcast_to((rows - 1 - np.arange(rows))[:, None], (rows, columns))
        time_ns = np.broadcast_to(frame.timestamp.astype(np.int64) - start_ns, (rows, columns))
        fields = {"x": xyz[..., 0][valid], "y": xyz[..., 1][valid], "z": xyz[..., 2][valid]}
        fields["ring"] = ring[valid]
        fields["offset_ns"] = time_ns[valid]
        if frame.has_field(core.ChanField.REFLECTIVITY):
            fields["reflectivity"] = frame.field(core.ChanField.REFLECTIVITY)[valid]
        return fields

    def _describe(self) -> dict:
        return {"metadata": str(self.metadata)}


def _is_ouster_metadata(path: Path) -> bool:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return False
    if len(text) > 10_000_000:
        return False
    try:
        data = json.loads(text)
    except ValueError:
        return False
    keys = set(data) if isinstance(data, dict) else set()
    return bool(
        keys & {"beam_intrinsics", "sensor_info", "lidar_data_format", "beam_altitude_angles"}
    )


def find_ouster_metadata(pcap: Path) -> Path | None:
    """The Ouster metadata .json beside the capture sharing the longest name prefix with it."""

    def shared_prefix(candidate: Path) -> int:
        a, b = candidate.stem, pcap.stem
        return next(
            (i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), min(len(a), len(b))
        )

    candidates = [p for p in pcap.parent.glob("*.json") if _is_ouster_metadata(p)]
    return max(candidates, key=shared_prefix, default=None)


def open_pcap(path: Path, format: str | None, gt: Path | None) -> Dataset:
    if not path.is_file():
        raise InputError(path, "a packet capture must be a .pcap file")
    metadata = find_ouster_metadata(path) if format != "velodyne" else None
    if format == "ouster" and metadata is None:
        raise InputError(path, "no Ouster metadata .json beside the capture")
    if metadata is not None:
        return OusterPcap(path, metadata, gt)
    return VelodynePcap(path, gt)
