"""PCD point cloud files (PCL's format, v0.5-0.7): ascii, binary and binary_compressed."""

from __future__ import annotations

import dataclasses
import os
import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.io import lzf
from legofn.io._atomic import atomic_open
from legofn.io.fields import Fields, as_fields

# (TYPE, SIZE) -> numpy type code: F float, I signed, U unsigned integer.
_TYPES = {(k.upper(), n): f"{k}{n}" for k in "fiu" for n in (1, 2, 4, 8) if k != "f" or n >= 4}
_MAX_HEADER_LINES = 64
_KEYWORDS = (
    "VERSION",
    "FIELDS",
    "SIZE",
    "TYPE",
    "COUNT",
    "WIDTH",
    "HEIGHT",
    "VIEWPOINT",
    "POINTS",
    "DATA",
)
_DATA_KINDS = ("ascii", "binary", "binary_compressed")


@dataclasses.dataclass
class PcdHeader:
    fields: list[str]
    sizes: list[int]
    types: list[str]
    counts: list[int]
    width: int
    height: int
    points: int
    data: str
    data_offset: int  # bytes from the start of the file to the point data

    def dtype(self) -> np.dtype:
        """Little-endian record of one point (the binary layout); padding fields ('_') kept."""
        names = [f if f != "_" else f"_pad{i}" for i, f in enumerate(self.fields)]
        formats = [
            (f"<{_TYPES[(t, s)]}", (c,)) if c > 1 else f"<{_TYPES[(t, s)]}"
            for t, s, c in zip(self.types, self.sizes, self.counts, strict=True)
        ]
        return np.dtype({"names": names, "formats": formats})


def read_pcd_header(path: str | os.PathLike) -> PcdHeader:
    """Parses only the header (cheap: for counting points of many files)."""
    with open(path, "rb") as f:
        return _parse_header(f, path)


def _parse_header(f, path) -> PcdHeader:
    entries: dict[str, list[str]] = {}
    for _ in range(_MAX_HEADER_LINES):
        raw = f.readline()
        if not raw:
            break
        line = raw.decode("ascii", errors="replace").strip()
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        if key.upper() not in _KEYWORDS:
            if not entries:
                raise InputError(path, "not a PCD file (no PCD header)")
            if not line.isprintable():  # reached the binary point data
                raise InputError(path, "broken PCD header: no DATA line")
            raise InputError(path, f"broken PCD header: unknown line '{line[:40]}'")
        entries[key.upper()] = values
        if key.upper() == "DATA":
            break
    else:
        raise InputError(path, "not a PCD file (no DATA line in the header)")
    if "DATA" not in entries:
        raise InputError(path, "broken PCD header: no DATA line")
    for key in ("FIELDS", "SIZE", "TYPE", "WIDTH"):
        if key not in entries:
            raise InputError(path, f"broken PCD header: no {key} line")
    fields = entries["FIELDS"]
    try:
        sizes = [int(s) for s in entries["SIZE"]]
        counts = [int(c) for c in entries.get("COUNT", ["1"] * len(fields))]
        width = int(entries["WIDTH"][0])
        height = int(entries.get("HEIGHT", ["1"])[0])
        points = int(entries.get("POINTS", [str(width * height)])[0])
    except (ValueError, IndexError):
        raise InputError(
            path, "broken PCD header: a SIZE/COUNT/WIDTH/HEIGHT/POINTS value is not an integer"
        ) from None
    types = [t.upper() for t in entries["TYPE"]]
    if not fields or not len(fields) == len(sizes) == len(types) == len(counts):
        raise InputError(
            path,
            f"broken PCD header: FIELDS/SIZE/TYPE/COUNT have {len(fields)}/{len(sizes)}/"
            f"{len(types)}/{len(counts)} entries",
        )
    for t, s in zip(types, sizes, strict=True):
        if (t, s) not in _TYPES:
            raise InputError(path, f"broken PCD header: unsupported TYPE {t} with SIZE {s}")
    if points != width * height or points < 0:
        raise InputError(
            path, f"broken PCD header: POINTS {points} != WIDTH {width} x HEIGHT {height}"
        )
    data = (entries["DATA"] or [""])[0].lower()
    if data not in _DATA_KINDS:
        raise InputError(path, f"broken PCD header: unknown DATA '{data}'")
    return PcdHeader(fields, sizes, types, counts, width, height, points, data, f.tell())


def read_pcd(path: str | os.PathLike) -> Fields:
    """All fields of a PCD file: name -> (N,) array, or (N, count) for multi-count fields."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            header = _parse_header(f, path)
            body = f.read()
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None
    dtype = header.dtype()
    n = header.points
    if header.data == "ascii":
        records = _parse_ascii(body, header, dtype, path)
    elif header.data == "binary":
        if len(body) < n * dtype.itemsize:
            raise InputError(
                path,
                f"truncated PCD: {len(body)} data bytes for {n} points of {dtype.itemsize} bytes",
            )
        records = np.frombuffer(body, dtype=dtype, count=n)
    else:
        records = _parse_compressed(body, header, dtype, path)
    return {
        name: np.array(records[name])
        for name in dtype.names
        if not name.startswith("_pad")  # padding carries no data
    }


def _parse_ascii(body: bytes, header: PcdHeader, dtype: np.dtype, path) -> np.ndarray:
    lines = [ln for ln in body.decode("ascii", errors="replace").splitlines() if ln.strip()]
    width = sum(header.counts)
    if len(lines) < header.points:
        raise InputError(path, f"truncated PCD: {len(lines)} data lines for {header.points} points")
    try:
        table = np.array([ln.split() for ln in lines[: header.points]], dtype=np.float64)
    except ValueError:
        bad = next(i for i, ln in enumerate(lines) if len(ln.split()) != width)
        raise InputError(path, f"PCD data line {bad + 1}: expected {width} numbers") from None
    table = table.reshape(header.points, width)
    records = np.empty(header.points, dtype=dtype)
    column = 0
    for name, count in zip(dtype.names, header.counts, strict=True):
        records[name] = table[:, column : column + count].reshape(records[name].shape)
        column += count
    return records


def _parse_compressed(body: bytes, header: PcdHeader, dtype: np.dtype, path) -> np.ndarray:
    if len(body) < 8:
        raise InputError(path, "truncated PCD: no binary_compressed size words")
    packed, unpacked = struct.unpack("<II", body[:8])

    # binary_compressed stores the fields one after the other (structure of arrays); writers
    # differ on whether padding fields ('_') are stored, so both sizes are accepted.
    def soa_bytes(names: list[str]) -> int:
        return header.points * sum(dtype.fields[n][0].itemsize for n in names)

    stored = list(dtype.names)
    if unpacked != soa_bytes(stored):
        stored = [n for n in stored if not n.startswith("_pad")]
    expected = soa_bytes(stored)
    if unpacked != expected or len(body) < 8 + packed:
        raise InputError(
            path,
            f"corrupt binary_compressed PCD: sizes {packed}/{unpacked} do not "
            f"match {header.points} points of {dtype.itemsize} bytes",
        )
    try:
        raw = lzf.decompress(body[8 : 8 + packed], unpacked) if unpacked else b""
    except ValueError as e:
        raise InputError(path, f"corrupt binary_compressed PCD: {e}") from None
    records = np.zeros(header.points, dtype=dtype)
    offset = 0
    for name in stored:
        field = records[name]
        values = np.frombuffer(raw, dtype=field.dtype, count=field.size, offset=offset)
        records[name] = values.reshape(field.shape)
        offset += field.nbytes
    return records


def write_pcd(
    path: str | os.PathLike,
    fields: Mapping[str, np.ndarray] | np.ndarray,
    data: str = "binary",
) -> None:
    """Writes a PCD file atomically. `fields`: name -> (N,) or (N, k) arrays, or an (N, 3|4)
    array (x y z [intensity]). `data`: ascii, binary or binary_compressed."""
    if data not in _DATA_KINDS:
        raise ValueError(f"data must be one of {_DATA_KINDS}")
    columns = as_fields(fields)
    n = len(next(iter(columns.values())))
    names, sizes, types, counts, formats = [], [], [], [], []
    for name, values in columns.items():
        kind = {"f": "F", "i": "I", "u": "U", "b": "U"}[values.dtype.kind]
        names.append(name)
        sizes.append(values.dtype.itemsize)
        types.append(kind)
        counts.append(1 if values.ndim == 1 else values.shape[1])
        formats.append(values.dtype.newbyteorder("<"))
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(names)}\nSIZE {' '.join(map(str, sizes))}\n"
        f"TYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
    with atomic_open(path, binary=True) as f:
        f.write(header.encode("ascii"))
        if data == "ascii":
            table = np.column_stack([v.reshape(n, -1).astype(np.float64) for v in columns.values()])
            fmt = " ".join(
                "%.9g" if t == "F" else "%d"
                for t, c in zip(types, counts, strict=True)
                for _ in range(c)
            )
            np.savetxt(f, table, fmt=fmt)
        elif data == "binary":
            records = np.empty(
                n,
                dtype=[
                    (k, fm, v.shape[1:])
                    for (k, v), fm in zip(columns.items(), formats, strict=True)
                ],
            )
            for name, values in columns.items():
                records[name] = values
            f.write(records.tobytes())
        else:
            raw = b"".join(
                np.ascontiguousarray(v, dtype=fm).tobytes()
                for v, fm in zip(columns.values(), formats, strict=True)
            )
            packed = lzf.compress(raw)
            f.write(struct.pack("<II", len(packed), len(raw)) + packed)
