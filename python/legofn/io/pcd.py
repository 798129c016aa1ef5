"""PCD point cloud files (PCL's format, v0.5-0.7): ascii, binary and binary_compressed.

pypcd4 encodes and decodes the point data. Its header parser is lenient (a SIZE line one entry
short or a missing DATA line only fails later, inside numpy), so the header is checked here
first and a bad file is reported in one line that names the problem."""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pypcd4 import Encoding, MetaData, PointCloud

from legofn.errors import InputError
from legofn.io._atomic import atomic_open
from legofn.io.fields import Fields, as_fields

# What read_pcd_header returns: fields, size, type, count, width, height, points, data.
PcdHeader = MetaData

_TYPES = {(k, n) for k in "FIU" for n in (1, 2, 4, 8) if k != "F" or n >= 4}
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
_PER_FIELD = ("fields", "size", "type", "count")
_PAD = "_pad"  # padding fields ('_') get a name of their own each; they carry no data


def read_pcd_header(path: str | os.PathLike) -> PcdHeader:
    """Parses only the header (cheap: for counting points of many files)."""
    try:
        with open(path, "rb") as f:
            return _parse_header(f, path)
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None


def _parse_header(f, path) -> MetaData:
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
    if min(counts) < 1:
        raise InputError(path, "broken PCD header: a COUNT is not positive")
    if points != width * height or points < 0:
        raise InputError(
            path, f"broken PCD header: POINTS {points} != WIDTH {width} x HEIGHT {height}"
        )
    data = (entries["DATA"] or [""])[0].lower()
    if data not in _DATA_KINDS:
        raise InputError(path, f"broken PCD header: unknown DATA '{data}'")
    names = [f"{_PAD}{i}" if name == "_" else name for i, name in enumerate(fields)]
    try:
        return MetaData(
            fields=tuple(names),
            size=tuple(sizes),
            type=tuple(types),
            count=tuple(counts),
            width=width,
            height=height,
            points=points,
            data=Encoding(data),
        )
    except ValueError:  # pydantic's check of what is left: negative WIDTH and HEIGHT
        raise InputError(path, "broken PCD header: a WIDTH/HEIGHT value is negative") from None


def read_pcd(path: str | os.PathLike) -> Fields:
    """All fields of a PCD file: name -> (N,) array, or (N, count) for multi-count fields."""
    path = Path(path)
    try:
        content = path.read_bytes()
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None
    stream = io.BytesIO(content)
    header = _parse_header(stream, path)
    body = memoryview(content)[stream.tell() :]
    if header.points and header.data == Encoding.BINARY:
        itemsize = header.build_dtype().itemsize
        if len(body) < header.points * itemsize:
            raise InputError(
                path,
                f"truncated PCD: {len(body)} data bytes for {header.points} points "
                f"of {itemsize} bytes",
            )
    elif header.points and header.data == Encoding.BINARY_COMPRESSED:
        header = _compressed_layout(header, body, path)
    # pypcd4 reads its own header: give it the checked one (v0.7, pads named, COUNT present).
    normalised = io.BytesIO(header.compose_header().encode("ascii") + body)
    try:
        records = np.atleast_1d(PointCloud.from_fileobj(normalised).pc_data)
    except (ValueError, TypeError, RuntimeError) as e:
        if header.data == Encoding.BINARY_COMPRESSED:
            raise InputError(
                path, "corrupt binary_compressed PCD: the LZF data is broken"
            ) from None
        if header.data == Encoding.ASCII:
            raise InputError(path, _bad_ascii_line(body, sum(header.count))) from None
        raise InputError(path, f"PCD data: {str(e).splitlines()[0]}") from None
    if len(records) < header.points:
        raise InputError(
            path, f"truncated PCD: {len(records)} data lines for {header.points} points"
        )
    records = records[: header.points]
    fields: Fields = {}
    for name, count in zip(header.fields, header.count, strict=True):
        if name.startswith(_PAD):
            continue
        if count == 1:
            fields[name] = np.array(records[name])
        else:  # pypcd4 splits a multi-count field into name__0000, name__0001, ...
            parts = [records[f"{name}__{i:04d}"] for i in range(count)]
            if header.data == Encoding.BINARY_COMPRESSED:  # PCL's plane: see _records
                fields[name] = np.concatenate(parts).reshape(-1, count)
            else:
                fields[name] = np.column_stack(parts)
    return fields


def _bad_ascii_line(body: memoryview, width: int) -> str:
    """Which data line numpy could not read (only looked for once reading failed)."""
    lines = [ln for ln in bytes(body).decode("ascii", errors="replace").splitlines() if ln.strip()]
    for number, line in enumerate(lines, start=1):
        words = line.split()
        try:
            [float(w) for w in words]
        except ValueError:
            words = []
        if len(words) != width:
            return f"PCD data line {number}: expected {width} numbers"
    return "PCD data: not a table of numbers"


def _compressed_layout(header: MetaData, body: memoryview, path) -> MetaData:
    """Checks the two size words of binary_compressed data against the header.

    The data stores the fields one after the other (structure of arrays); writers differ on
    whether padding fields ('_') are stored, so both sizes are accepted, and a header without
    the padding is returned when it is not stored."""
    if len(body) < 8:
        raise InputError(path, "truncated PCD: no binary_compressed size words")
    packed, unpacked = struct.unpack("<II", body[:8])
    stored = header
    if unpacked != _soa_bytes(header):
        keep = [i for i, name in enumerate(header.fields) if not name.startswith(_PAD)]
        stored = MetaData(
            **{k: tuple(getattr(header, k)[i] for i in keep) for k in _PER_FIELD},
            width=header.width,
            height=header.height,
            points=header.points,
            data=header.data,
        )
    if unpacked != _soa_bytes(stored) or len(body) < 8 + packed:
        raise InputError(
            path,
            f"corrupt binary_compressed PCD: sizes {packed}/{unpacked} do not "
            f"match {header.points} points of {header.build_dtype().itemsize} bytes",
        )
    return stored


def _soa_bytes(header: MetaData) -> int:
    return header.points * sum(s * c for s, c in zip(header.size, header.count, strict=True))


def write_pcd(
    path: str | os.PathLike,
    fields: Mapping[str, np.ndarray] | np.ndarray,
    data: str = "binary",
) -> None:
    """Writes a PCD file atomically. `fields`: name -> (N,) or (N, k) arrays, or an (N, 3|4)
    array (x y z [intensity]). `data`: ascii, binary or binary_compressed (binary when LZF
    cannot make the data smaller, as pypcd4 does)."""
    if data not in _DATA_KINDS:
        raise ValueError(f"data must be one of {_DATA_KINDS}")
    columns = as_fields(fields)
    n = len(next(iter(columns.values())))
    header = MetaData(
        fields=tuple(columns),
        size=tuple(v.dtype.itemsize for v in columns.values()),
        type=tuple({"f": "F", "i": "I", "u": "U"}[v.dtype.kind] for v in columns.values()),
        count=tuple(1 if v.ndim == 1 else v.shape[1] for v in columns.values()),
        width=n,
        points=n,
        data=Encoding(data),
    )
    if data == "ascii":
        # pypcd4 prints floats as %.10f, which drops float32 digits of values below 0.01.
        digits = {("F", 4): "%.9g", ("F", 8): "%.17g"}
        fmt = [
            digits.get((t, s), "%d")
            for t, s, c in zip(header.type, header.size, header.count, strict=True)
            for _ in range(c)
        ]
        with atomic_open(path, binary=True) as f:
            f.write(header.compose_header().encode("ascii"))
            np.savetxt(f, _records(header, columns), fmt=fmt)
        return
    buffer = io.BytesIO()
    encoding = Encoding(data)
    cloud = PointCloud(
        header, _records(header, columns, planar=encoding == Encoding.BINARY_COMPRESSED)
    )
    cloud.save(buffer, encoding=encoding)
    buffer.truncate()  # pypcd4 rewrites from the start when it falls back to binary
    if encoding == Encoding.BINARY_COMPRESSED and max(header.count) > 1:
        if not buffer.getvalue().startswith(header.compose_header(encoding).encode("ascii")):
            # LZF could not shrink the data and pypcd4 wrote it as binary: point by point.
            buffer = io.BytesIO()
            PointCloud(header, _records(header, columns)).save(buffer, encoding=Encoding.BINARY)
    with atomic_open(path, binary=True) as f:
        f.write(buffer.getbuffer())


def _records(header: MetaData, columns: Fields, planar: bool = False) -> np.ndarray:
    """The points as pypcd4 holds them, a multi-count field split into name__0000, ...

    binary_compressed stores each field as one plane; PCL writes a multi-count field's plane
    point by point (x0 y0 z0 x1 ...), pypcd4 as its name__0000 run, then name__0001, ... With
    planar=True the runs are cut from the point-by-point plane, so that pypcd4 writes (and
    read_pcd reassembles) PCL's layout."""
    n = header.points
    records = np.empty(n, dtype=header.build_dtype())
    for name, values in columns.items():
        if values.ndim == 1:
            records[name] = values
            continue
        flat = np.ascontiguousarray(values).reshape(-1)
        for i in range(values.shape[1]):
            records[f"{name}__{i:04d}"] = flat[i * n : (i + 1) * n] if planar else values[:, i]
    return records
