"""The SLAM pipeline from Python: a thin layer over the C++ `legofn::Pipeline`.

Its configuration is the nested dict of legofn.config (defaults from the C++ structs).
"""

from __future__ import annotations

import os

import numpy as np

from legofn.config import ConfigLike, _apply, _core, _to_dict, resolve
from legofn.errors import InputError
from legofn.sensors import SensorPreset, load_preset

DEFAULT_SENSOR = "vlp16"
SensorLike = str | os.PathLike | SensorPreset | None


def _optional(name: str, values, n: int, dtype) -> np.ndarray | None:
    if values is None:
        return None
    a = np.ascontiguousarray(values, dtype=dtype).reshape(-1)
    if len(a) != n:
        raise InputError(None, f"{name} has {len(a)} values for {n} points")
    return a


class Pipeline:
    """LeGO-LOAM(-FN) SLAM, one scan at a time.

    config: nested dict or YAML path overriding default_config(); a top-level "sensor" key
    names the sensor when the sensor argument is not given. sensor: preset name, YAML file or
    SensorPreset.
    """

    def __init__(self, config: ConfigLike = None, sensor: SensorLike = None):
        overrides, source = resolve(config)
        sensor = sensor if sensor is not None else overrides.pop("sensor", DEFAULT_SENSOR)
        overrides.pop("sensor", None)
        self.sensor = sensor if isinstance(sensor, SensorPreset) else load_preset(sensor)
        core = _core()
        self._config = core.PipelineConfig()
        _apply(self._config, overrides, source)
        s = self.sensor
        try:
            self._pipeline = core.Pipeline(
                self._config,
                name=s.name,
                vertical_angles_rad=[float(a) for a in s.vertical_angles_rad],
                columns=s.columns,
                min_range_m=s.min_range_m,
                max_range_m=s.max_range_m,
                scan_period_s=s.scan_period_s,
            )
        except ValueError as e:
            raise InputError(source, str(e)) from None
        self._last: dict | None = None

    def process(self, points, timestamp: float, intensity=None, ring=None, time=None) -> np.ndarray:
        """Adds one scan (N x 3+ array, sensor frame); returns its 4x4 T_world_lidar."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise InputError(None, f"points must be an (N, 3) array, got shape {pts.shape}")
        pts = np.ascontiguousarray(pts[:, :3])
        n = len(pts)
        frame = self._pipeline.process(
            pts,
            float(timestamp),
            intensity=_optional("intensity", intensity, n, np.float32),
            ring=_optional("ring", ring, n, np.int32),
            time=_optional("time", time, n, np.float32),
        )
        frame["skipped"] = frame["too_few_points"]
        self._last = frame
        return np.array(frame["T_world_lidar"])

    def last_frame(self) -> dict:
        """The last scan's result: is_keyframe, degenerate, skipped, loop_closed, times_ms, ..."""
        if self._last is None:
            raise InputError(None, "no scan processed yet")
        return dict(self._last)

    def trajectory(self) -> np.ndarray:
        """(M, 4, 4) T_world_lidar of every scan after the latest optimisation."""
        return np.asarray(self._pipeline.trajectory()).reshape(-1, 4, 4)

    def map(self) -> np.ndarray:
        """(N, 3) map points in the world frame, from the corrected keyframe poses; after
        finish(), without what the final pass of dynamic-object removal found."""
        return np.asarray(self._pipeline.map()).reshape(-1, 3)

    def finish(self) -> None:
        """Ends the run: the final pass of dynamic-object removal over all keyframes at their
        final poses (movers seen only by later keyframes), with dynamic_removal.final_scan_stride
        > 0 the free space of scans between keyframes too. Call it before map()."""
        self._pipeline.finish()

    def loop_events(self) -> list[dict]:
        """Every loop candidate registered: query, match, method, candidate, fitness, inliers,
        T_match_query (4x4, the registered relative pose), accepted, reason, time_ms."""
        return list(self._pipeline.loop_events())

    def stats(self) -> dict:
        """Run totals for summary.json: keyframes, dynamic_points_removed."""
        return {
            "keyframes": int(self._pipeline.num_keyframes()),
            "dynamic_points_removed": int(self._pipeline.total_dynamic_points()),
        }

    def keyframe_scans(self) -> list[int]:
        """Input scan index of every keyframe, in order."""
        return [int(i) for i in self._pipeline.keyframe_scans()]

    def removed_dynamic_points(self) -> list[tuple[int, np.ndarray]]:
        """(scan index, (N, 3) points in that scan's LiDAR frame) for every keyframe that lost
        points to dynamic-object removal (online and, after finish(), the final pass), one
        entry per scan in keyframe order."""
        merged: dict[int, list[np.ndarray]] = {}
        for i, p in self._pipeline.removed_dynamic_points():
            merged.setdefault(int(i), []).append(np.asarray(p).reshape(-1, 3))
        return [(i, np.concatenate(parts)) for i, parts in sorted(merged.items())]

    def resolved_config(self) -> dict:
        """The configuration in effect (defaults plus overrides) and the sensor name."""
        return {"sensor": self.sensor.name, **_to_dict(self._config)}
