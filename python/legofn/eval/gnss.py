"""GNSS ground truth: positions only, as the paper's orchard runs used (section 4.2).

Accepted as text files of four columns per line (spaces or commas, '#' comments, one optional
header line): `t x y z` already in a local metric frame, or `t lat lon alt` (degrees, metres
above the WGS84 ellipsoid) which is converted to a local East-North-Up frame at the first fix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.trajectory import Trajectory

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def geodetic_to_ecef(lat_deg: np.ndarray, lon_deg: np.ndarray, alt_m: np.ndarray) -> np.ndarray:
    """WGS84 geodetic coordinates to Earth-centred Earth-fixed (N, 3) metres."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)  # prime vertical radius
    return np.stack(
        [
            (n + alt_m) * np.cos(lat) * np.cos(lon),
            (n + alt_m) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - WGS84_E2) + alt_m) * np.sin(lat),
        ],
        axis=1,
    )


def geodetic_to_enu(
    lat_deg: np.ndarray,
    lon_deg: np.ndarray,
    alt_m: np.ndarray,
    origin: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """Local East-North-Up (N, 3) metres around origin (lat, lon, alt); default first fix."""
    lat_deg, lon_deg, alt_m = (np.asarray(v, dtype=float) for v in (lat_deg, lon_deg, alt_m))
    if origin is None:
        origin = (float(lat_deg[0]), float(lon_deg[0]), float(alt_m[0]))
    lat0, lon0 = np.radians(origin[0]), np.radians(origin[1])
    ecef0 = geodetic_to_ecef(*(np.array([v]) for v in origin))[0]
    R_enu_ecef = np.array(
        [
            [-np.sin(lon0), np.cos(lon0), 0.0],
            [-np.sin(lat0) * np.cos(lon0), -np.sin(lat0) * np.sin(lon0), np.cos(lat0)],
            [np.cos(lat0) * np.cos(lon0), np.cos(lat0) * np.sin(lon0), np.sin(lat0)],
        ]
    )
    return (geodetic_to_ecef(lat_deg, lon_deg, alt_m) - ecef0) @ R_enu_ecef.T


def read_position_file(path: str | Path, geodetic: bool | None = None) -> Trajectory:
    """A 4-column GNSS file as a position-only trajectory with stamps.

    geodetic=None decides from a header naming lat/lon columns.
    """
    path = Path(path)
    rows, header = _read_columns(path, 4)
    if geodetic is None:
        geodetic = header is not None and "lat" in header.lower()
    if geodetic:
        lat, lon = rows[:, 1], rows[:, 2]
        bad = np.flatnonzero((np.abs(lat) > 90.0) | (np.abs(lon) > 180.0))
        if len(bad):
            raise InputError(path, f"row {bad[0] + 1}: latitude/longitude out of range")
        positions = geodetic_to_enu(lat, lon, rows[:, 3])
    else:
        positions = rows[:, 1:4]
    return Trajectory(positions, None, rows[:, 0])


def _read_columns(path: Path, n_columns: int) -> tuple[np.ndarray, str | None]:
    if not path.is_file():
        raise InputError(path, "no such file")
    rows, header = [], None
    with path.open(encoding="utf-8", errors="replace") as f:
        for line_no, line in enumerate(f, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            fields = text.replace(",", " ").split()
            try:
                values = [float(v) for v in fields]
            except ValueError:
                if not rows and header is None:
                    header = text
                    continue
                raise InputError(path, f"line {line_no}: not a number in '{text[:60]}'") from None
            if len(values) != n_columns:
                raise InputError(
                    path, f"line {line_no}: expected {n_columns} columns, found {len(values)}"
                )
            rows.append(values)
    if not rows:
        raise InputError(path, "no data rows")
    return np.asarray(rows, dtype=float), header
