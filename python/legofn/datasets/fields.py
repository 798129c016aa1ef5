"""Turning a file's or message's fields into a Frame: the usual field names, time units, and
dropping NaN/inf points.

Per-point time: the field is read as float64 and shifted so the sweep's first point is 0.
Its unit comes from the name when it says so (`offset_ns`, `*_us`, `*_ms`), else from the
spread of the values, since a sweep lasts between 10 ms and 2 s: a spread up to 2 is seconds,
up to 2e3 milliseconds, up to 2e6 microseconds, beyond that nanoseconds (Ouster `t` and Livox
`offset_time` are ns, Velodyne `time` is s, Hesai/RoboSense `timestamp` is absolute s).
"""

from __future__ import annotations

import numpy as np

from legofn.datasets.base import Frame
from legofn.errors import InputError
from legofn.io import Fields

INTENSITY_NAMES = ("intensity", "reflectivity", "i", "scalar_intensity", "reflectance", "remission")
RING_NAMES = ("ring", "r", "laser_id", "laser_number", "laser", "channel", "scalar_ring")
TIME_NAMES = ("time", "t", "timestamp", "offset_time", "offset_ns", "time_offset", "scalar_time")
_UNIT_SUFFIXES = {"_ns": 1e-9, "_us": 1e-6, "_ms": 1e-3, "offset_time": 1e-9}


def pick(fields: Fields, names: tuple[str, ...]) -> str | None:
    """The first of `names` present (case-insensitive)."""
    lower = {k.lower(): k for k in fields}
    return next((lower[n] for n in names if n in lower), None)


def time_scale_s(name: str, values: np.ndarray) -> float:
    """Seconds per unit of a per-point time field (see the module doc)."""
    for suffix, scale in _UNIT_SUFFIXES.items():
        if name.lower().endswith(suffix):
            return scale
    spread = float(np.max(values) - np.min(values)) if len(values) else 0.0
    for limit, scale in ((2.0, 1.0), (2e3, 1e-3), (2e6, 1e-6)):
        if spread <= limit:
            return scale
    return 1e-9


def frame_from_fields(fields: Fields, index: int, timestamp: float, source: str) -> Frame:
    """Builds a Frame; drops points with a NaN or infinite coordinate and counts them."""
    missing = [k for k in ("x", "y", "z") if k not in fields]
    if missing:
        raise InputError(source, f"no {'/'.join(missing)} field (fields: {', '.join(fields)})")
    x, y, z = (np.asarray(fields[k], dtype=np.float64).ravel() for k in ("x", "y", "z"))
    points = np.column_stack([x, y, z])
    valid = np.isfinite(points).all(axis=1)
    num_invalid = int(len(valid) - np.count_nonzero(valid))
    if num_invalid:
        points = points[valid]

    def column(names: tuple[str, ...]) -> tuple[str, np.ndarray] | None:
        name = pick(fields, names)
        if name is None:
            return None
        values = np.asarray(fields[name]).ravel()
        return name, values[valid] if num_invalid else values

    intensity = column(INTENSITY_NAMES)
    ring = column(RING_NAMES)
    time = column(TIME_NAMES)
    time_s = None
    if time is not None and len(time[1]):
        t = time[1].astype(np.float64)
        t = (t - t.min()) * time_scale_s(time[0], t)
        time_s = t.astype(np.float32) if t.max() > 0 else None  # all equal: no per-point time
    return Frame(
        points=points,
        intensity=None if intensity is None else intensity[1].astype(np.float32),
        ring=None if ring is None else ring[1].astype(np.int32),
        time=time_s,
        timestamp=float(timestamp),
        index=index,
        source=source,
        num_invalid=num_invalid,
    )
