"""PLY point cloud files: the vertex element, ascii or binary (little or big endian)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from legofn.errors import InputError
from legofn.io._atomic import atomic_open
from legofn.io.fields import Fields, as_fields

# PLY type names (the classic and the sized spellings) -> numpy type codes.
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint"}
_NAMES |= {"f4": "float", "f8": "double"}
_TYPES = {name: code for code, name in _NAMES.items()}
_TYPES |= {"int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2", "int32": "i4"}
_TYPES |= {"uint32": "u4", "float32": "f4", "float64": "f8"}
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}


@dataclasses.dataclass
class _Element:
    name: str
    count: int
    properties: list[tuple[str, str]]  # (name, numpy type); list properties are rejected
    has_list: bool = False


def _parse_header(f, path) -> tuple[str, list[_Element]]:
    if f.readline().strip() != b"ply":
        raise InputError(path, "not a PLY file (no 'ply' magic line)")
    fmt = None
    elements: list[_Element] = []
    for _ in range(10000):
        line = f.readline()
        if not line:
            raise InputError(path, "broken PLY header: no end_header")
        words = line.decode("ascii", errors="replace").split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "end_header":
            break
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append(_Element(words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) >= 3:
            if words[1] == "list":
                elements[-1].has_list = True
            elif words[1] in _TYPES:
                elements[-1].properties.append((words[2], _TYPES[words[1]]))
            else:
                raise InputError(path, f"broken PLY header: unknown property type '{words[1]}'")
        else:
            raise InputError(path, f"broken PLY header: cannot parse '{' '.join(words)}'")
    if fmt not in _FORMATS:
        raise InputError(path, f"broken PLY header: unknown format '{fmt}'")
    return fmt, elements


def read_ply(path: str | os.PathLike) -> Fields:
    """The vertex properties of a PLY file: name -> (N,) array."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            fmt, elements = _parse_header(f, path)
            body = f.read()
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None
    offset = 0  # bytes (binary) or lines (ascii) of the elements before the vertices
    for element in elements:
        if element.name == "vertex":
            break
        if element.has_list and fmt != "ascii":
            raise InputError(
                path, f"unsupported PLY: list element '{element.name}' before the vertices"
            )
        offset += element.count * (1 if fmt == "ascii" else _dtype(element, "<").itemsize)
    else:
        raise InputError(path, "PLY file has no vertex element")
    if element.has_list:
        raise InputError(path, "unsupported PLY: the vertex element has a list property")
    if fmt == "ascii":
        records = _read_ascii(body, offset, element, path)
    else:
        dtype = _dtype(element, _FORMATS[fmt])
        if len(body) < offset + element.count * dtype.itemsize:
            raise InputError(path, f"truncated PLY: {element.count} vertices expected")
        records = np.frombuffer(body, dtype=dtype, count=element.count, offset=offset)
    return {
        name: np.array(records[name]).astype(records[name].dtype.newbyteorder("="))
        for name in records.dtype.names
    }


def _dtype(element: _Element, order: str) -> np.dtype:
    return np.dtype([(name, order + t) for name, t in element.properties])


def _read_ascii(body: bytes, skip: int, element: _Element, path) -> np.ndarray:
    lines = body.decode("ascii", errors="replace").splitlines()[skip : skip + element.count]
    if len(lines) < element.count:
        raise InputError(path, f"truncated PLY: {len(lines)} of {element.count} vertex lines")
    try:
        table = np.array([ln.split() for ln in lines], dtype=np.float64)
    except ValueError:
        raise InputError(path, "PLY vertex lines have different or non-numeric values") from None
    if table.ndim != 2 or table.shape[1] != len(element.properties):
        raise InputError(path, f"PLY vertex lines do not have {len(element.properties)} values")
    records = np.empty(element.count, dtype=_dtype(element, "="))
    for i, (name, _) in enumerate(element.properties):
        records[name] = table[:, i]
    return records


def write_ply(
    path: str | os.PathLike, fields: Mapping[str, np.ndarray] | np.ndarray, binary: bool = True
) -> None:
    """Writes the points as a PLY vertex element atomically (binary little endian or ascii)."""
    columns = as_fields(fields)
    for name, values in list(columns.items()):
        if values.ndim != 1:
            raise ValueError(f"field {name}: PLY properties are scalars, got shape {values.shape}")
        if values.dtype.str[1:] not in _NAMES:
            columns[name] = values.astype(np.float64 if values.dtype.kind == "f" else np.int32)
    n = len(next(iter(columns.values())))
    props = "".join(f"property {_NAMES[v.dtype.str[1:]]} {k}\n" for k, v in columns.items())
    header = (
        f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\n"
        f"comment written by legofn\nelement vertex {n}\n{props}end_header\n"
    )
    with atomic_open(path, binary=True) as f:
        f.write(header.encode("ascii"))
        if binary:
            records = np.empty(n, dtype=[(k, "<" + v.dtype.str[1:]) for k, v in columns.items()])
            for name, values in columns.items():
                records[name] = values
            f.write(records.tobytes())
        else:
            table = np.column_stack([v.astype(np.float64) for v in columns.values()])
            fmt = " ".join("%.9g" if v.dtype.kind == "f" else "%d" for v in columns.values())
            np.savetxt(f, table, fmt=fmt)
