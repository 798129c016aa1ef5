"""One scan file of any supported kind -> its fields (name -> (N,) array)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.io.fields import Fields
from legofn.io.pcd import read_pcd
from legofn.io.ply import read_ply

SCAN_SUFFIXES = (".pcd", ".ply", ".bin", ".npy", ".feather")
BIN_FORMATS = ("kitti", "nclt")

# NCLT velodyne_sync: uint16 x, y, z (0.005 m steps from -100 m), uint8 intensity, uint8 laser.
_NCLT_DTYPE = np.dtype([("x", "<u2"), ("y", "<u2"), ("z", "<u2"), ("i", "u1"), ("l", "u1")])
_NCLT_SCALE_M, _NCLT_OFFSET_M = 0.005, -100.0
_PLAUSIBLE_RANGE_M = 1000.0
_NCLT_LASERS = 32  # HDL-32E


def read_points(path: str | os.PathLike, format: str | None = None) -> Fields:
    """Reads .pcd, .ply, .bin (KITTI float32 x y z intensity, or NCLT packed), .npy (structured
    or (N, 3|4) arrays) and .feather (Argoverse 2 sweeps). `format` forces the .bin layout."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such file" if not path.exists() else "not a file")
    suffix = path.suffix.lower()
    if suffix == ".pcd":
        return read_pcd(path)
    if suffix == ".ply":
        return read_ply(path)
    if suffix == ".bin":
        return read_bin(path, format)
    if suffix == ".npy":
        return _read_npy(path)
    if suffix == ".feather":
        return _read_feather(path)
    raise InputError(path, f"unknown scan file type '{suffix}' (known: {', '.join(SCAN_SUFFIXES)})")


def read_bin(path: Path, format: str | None = None) -> Fields:
    """KITTI .bin (float32 x y z reflectance) or NCLT .bin; told apart by which decodes to
    plausible points, since the sizes alone can fit both (16 and 8 bytes per point)."""
    raw = _read_bytes(path)
    if format not in (None, *BIN_FORMATS):
        raise ValueError(f"unknown .bin format {format}")
    if format == "kitti" or (format is None and len(raw) % 16 == 0 and _plausible_kitti(raw)):
        if len(raw) % 16:
            raise InputError(
                path,
                f"size {len(raw)} bytes is not a multiple of 16 "
                "(KITTI: float32 x y z intensity per point)",
            )
        a = np.frombuffer(raw, dtype="<f4").reshape(-1, 4)
        return {"x": a[:, 0], "y": a[:, 1], "z": a[:, 2], "intensity": a[:, 3]}
    if format == "nclt" or (len(raw) % 8 == 0 and _plausible_nclt(raw)):
        if len(raw) % 8:
            raise InputError(path, f"size {len(raw)} bytes is not a multiple of 8 (NCLT)")
        p = np.frombuffer(raw, dtype=_NCLT_DTYPE)
        xyz = [p[k].astype(np.float64) * _NCLT_SCALE_M + _NCLT_OFFSET_M for k in "xyz"]
        return {"x": xyz[0], "y": xyz[1], "z": xyz[2], "intensity": p["i"], "ring": p["l"]}
    if len(raw) % 16:
        raise InputError(
            path,
            f"size {len(raw)} bytes is not a multiple of 16 "
            "(KITTI: float32 x y z intensity per point)",
        )
    raise InputError(path, "not a KITTI scan: the float32 values are not plausible points")


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None


def _plausible_kitti(raw: bytes) -> bool:
    a = np.frombuffer(raw, dtype="<f4").reshape(-1, 4)
    if len(a) == 0:
        return True
    sample = a[:: max(1, len(a) // 2000)]
    xyz = sample[:, :3]
    with np.errstate(invalid="ignore"):
        ok = np.all(np.abs(xyz) < _PLAUSIBLE_RANGE_M, axis=1) | np.any(np.isnan(xyz), axis=1)
    return bool(ok.mean() > 0.99)


def _plausible_nclt(raw: bytes) -> bool:
    # Laser ids of a 32-beam sensor: float32 data puts exponent bytes there (0x3f and up for
    # values beyond 0.5 in size).
    lasers = np.frombuffer(raw, dtype=_NCLT_DTYPE)["l"]
    return len(lasers) > 0 and bool(np.all(lasers < _NCLT_LASERS))


def _read_npy(path: Path) -> Fields:
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise InputError(path, f"not a readable .npy array ({e})") from None
    if a.dtype.names:
        return {name: np.asarray(a[name]).ravel() for name in a.dtype.names}
    if a.ndim != 2 or a.shape[1] < 3 or a.dtype.kind not in "fiu":
        raise InputError(path, f"expected an (N, 3) or (N, 4) numeric array, got {a.shape}")
    fields = {k: a[:, i] for i, k in enumerate("xyz")}
    if a.shape[1] >= 4:
        fields["intensity"] = a[:, 3]
    return fields


def _read_feather(path: Path) -> Fields:
    try:
        from pyarrow import feather
    except ImportError:
        raise InputError(path, "reading .feather needs pyarrow: pip install pyarrow") from None
    try:
        table = feather.read_table(path)
    except Exception as e:  # pyarrow raises its own error types for corrupt files
        raise InputError(path, f"not a readable feather file ({e})") from None
    return {name: table.column(name).to_numpy() for name in table.column_names}
