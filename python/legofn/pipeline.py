"""The SLAM pipeline from Python: a thin layer over the C++ `legofn::Pipeline`.

The configuration is one nested dict whose defaults live in the C++ config structs (read here
through the bindings, documented in config/default.yaml); user dicts and YAML files override
them key by key, and unknown keys or wrong types are InputErrors naming the key.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from legofn.errors import InputError
from legofn.sensors import SensorPreset, load_preset

DEFAULT_SENSOR = "vlp16"
ConfigLike = Mapping[str, Any] | str | os.PathLike | None
SensorLike = str | os.PathLike | SensorPreset | None


def _core():
    from legofn import _core

    return _core


def _fields(obj: Any) -> list[str]:
    """Field names of a bound config struct (its read-write properties)."""
    return [n for n in dir(type(obj)) if isinstance(getattr(type(obj), n, None), property)]


def _is_struct(value: Any) -> bool:
    return not isinstance(value, bool | int | float | str) and bool(_fields(value))


def _to_dict(obj: Any) -> dict:
    out = {}
    for name in _fields(obj):
        value = getattr(obj, name)
        out[name] = _to_dict(value) if _is_struct(value) else value
    return out


def _apply(obj: Any, overrides: Mapping, source: str | None, prefix: str = "") -> None:
    """Writes overrides into a bound config struct, checking every key and type."""
    known = _fields(obj)
    for key, value in overrides.items():
        where = f"{prefix}{key}"
        if key not in known:
            raise InputError(source, f"unknown config key '{where}' (known: {', '.join(known)})")
        current = getattr(obj, key)
        if _is_struct(current):
            if not isinstance(value, Mapping):
                raise InputError(source, f"config key '{where}' must be a mapping")
            _apply(current, value, source, where + ".")
            continue
        expected = type(current)
        ok = isinstance(value, expected) and not (expected is int and isinstance(value, bool))
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise InputError(
                source, f"config key '{where}' must be {expected.__name__}, got {value!r}"
            )
        setattr(obj, key, value)


def default_config() -> dict:
    """Every parameter with its default, as a nested dict (the C++ defaults)."""
    return _to_dict(_core().PipelineConfig())


def load_config(path: str | os.PathLike) -> dict:
    """A YAML file of overrides (a nested mapping, possibly empty)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise InputError(path, f"cannot read config ({e})") from None
    if not isinstance(data, Mapping):
        raise InputError(path, "config must be a mapping of sections")
    return dict(data)


def merge_config(base: Mapping, override: Mapping, source: str | None = None) -> dict:
    """base with override applied, validated against the schema (keys and types)."""
    merged = dict(base)
    sensor = merged.pop("sensor", None)
    override = dict(override)
    sensor = override.pop("sensor", sensor)
    config = _core().PipelineConfig()
    _apply(config, merged, source)
    _apply(config, override, source)
    out = _to_dict(config)
    if sensor is not None:
        out["sensor"] = sensor
    return out


def _resolve(config: ConfigLike) -> tuple[dict, str | None]:
    if config is None:
        return {}, None
    if isinstance(config, str | os.PathLike):
        return load_config(config), os.fspath(config)
    if not isinstance(config, Mapping):
        raise InputError(None, f"config must be a dict or a YAML path, got {type(config).__name__}")
    return dict(config), None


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
        overrides, source = _resolve(config)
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
        """(N, 3) map points in the world frame, from the corrected keyframe poses."""
        return np.asarray(self._pipeline.map()).reshape(-1, 3)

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
        points to dynamic-object removal."""
        return [
            (int(i), np.asarray(p).reshape(-1, 3))
            for i, p in self._pipeline.removed_dynamic_points()
        ]

    def resolved_config(self) -> dict:
        """The configuration in effect (defaults plus overrides) and the sensor name."""
        return {"sensor": self.sensor.name, **_to_dict(self._config)}


DYNAMIC_LABEL = 4  # the simulator's label for moving objects (legofn.sim)


def _nearest_index(points: np.ndarray, cloud: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Index of the nearest cloud point for each point (brute force, chunked)."""
    out = np.empty(len(points), dtype=np.int64)
    sq = (cloud**2).sum(1)
    for s in range(0, len(points), chunk):
        p = points[s : s + chunk]
        d = sq[None, :] - 2.0 * p @ cloud.T
        out[s : s + chunk] = np.argmin(d, axis=1)
    return out


def dynamic_removal_scores(
    pipeline: Pipeline,
    labels_per_scan,
    scans,
    dynamic_label: int = DYNAMIC_LABEL,
    match_radius_m: float = 0.3,
) -> dict:
    """Scores dynamic-object removal against per-point ground-truth labels.

    labels_per_scan[i] and scans[i] (lists, or dicts keyed by scan index) hold the labels and
    the (N, 3+) input points of scan i; only keyframe scans (pipeline.keyframe_scans()) are
    read, so a caller can keep just those. Each removed point takes the label of the nearest
    input point of its scan (the removed points are de-skewed, the input is not: match_radius_m
    bounds the difference). Over the keyframe scans (the only ones filtered), an input point
    counts as removed when a removed point took its label. precision = removed points labelled
    dynamic / removed points; recall = removed dynamic input points / dynamic input points;
    static_removed_share = removed static input points / static input points. NaN when a
    denominator is 0.
    """
    removed = dict(pipeline.removed_dynamic_points())
    n_removed = n_removed_dynamic = 0
    hit_dynamic = hit_static = total_dynamic = total_static = 0
    for i in pipeline.keyframe_scans():
        try:
            cloud = np.asarray(scans[i], dtype=np.float64)[:, :3]
            labels = np.asarray(labels_per_scan[i]).reshape(-1)
        except (IndexError, KeyError):
            raise InputError(None, f"keyframe scan {i} has no points or labels") from None
        if len(labels) != len(cloud):
            raise InputError(None, f"scan {i}: {len(labels)} labels for {len(cloud)} points")
        is_dynamic = labels == dynamic_label
        total_dynamic += int(is_dynamic.sum())
        total_static += int((~is_dynamic).sum())
        pts = removed.get(i)
        if pts is None or len(pts) == 0:
            continue
        nn = _nearest_index(pts, cloud)
        near = np.linalg.norm(cloud[nn] - pts, axis=1) <= match_radius_m
        n_removed += len(pts)
        n_removed_dynamic += int((near & is_dynamic[nn]).sum())
        taken = np.unique(nn[near])
        hit_dynamic += int(is_dynamic[taken].sum())
        hit_static += int((~is_dynamic[taken]).sum())

    def ratio(a: int, b: int) -> float:
        return a / b if b else float("nan")

    return {
        "precision": ratio(n_removed_dynamic, n_removed),
        "recall": ratio(hit_dynamic, total_dynamic),
        "static_removed_share": ratio(hit_static, total_static),
        "removed_points": n_removed,
        "dynamic_points": total_dynamic,
    }
