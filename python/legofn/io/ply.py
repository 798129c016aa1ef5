"""PLY point cloud files through plyfile: the vertex element, ascii or binary (little or big
endian). plyfile's parse errors become one-line input errors naming the file."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from plyfile import (
    PlyData,
    PlyElement,
    PlyElementParseError,
    PlyHeaderParseError,
    PlyListProperty,
)

from legofn.errors import InputError
from legofn.io._atomic import atomic_open
from legofn.io.fields import Fields, as_fields

_PLY_TYPES = ("i1", "u1", "i2", "u2", "i4", "u4", "f4", "f8")  # the scalar types PLY has


def read_ply(path: str | os.PathLike) -> Fields:
    """The scalar vertex properties of a PLY file: name -> (N,) array."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            ply = PlyData.read(f, mmap=False)
    except OSError as e:
        raise InputError(path, f"cannot read: {e.strerror}") from None
    except PlyHeaderParseError as e:
        if e.line == 1:
            raise InputError(path, "not a PLY file (no 'ply' magic line)") from None
        problem = e.message.split(" not in [")[0]  # plyfile lists every type it knows
        problem += " is unknown" if problem != e.message else ""
        raise InputError(path, f"broken PLY header: line {e.line}: {problem}") from None
    except PlyElementParseError as e:
        problem = "truncated PLY" if "end-of-file" in e.message else "corrupt PLY"
        raise InputError(path, f"{problem}: {e}") from None
    except (UnicodeDecodeError, ValueError) as e:
        raise InputError(path, f"not a readable PLY file ({str(e).splitlines()[0]})") from None
    if "vertex" not in ply:
        raise InputError(path, "PLY file has no vertex element")
    vertex = ply["vertex"]
    return {
        p.name: np.array(vertex[p.name]).astype(vertex[p.name].dtype.newbyteorder("="))
        for p in vertex.properties
        if not isinstance(p, PlyListProperty)
    }


def write_ply(
    path: str | os.PathLike, fields: Mapping[str, np.ndarray] | np.ndarray, binary: bool = True
) -> None:
    """Writes the points as a PLY vertex element atomically (binary little endian or ascii)."""
    columns = as_fields(fields)
    for name, values in list(columns.items()):
        if values.ndim != 1:
            raise ValueError(f"field {name}: PLY properties are scalars, got shape {values.shape}")
        if values.dtype.str[1:] not in _PLY_TYPES:
            columns[name] = values.astype(np.float64 if values.dtype.kind == "f" else np.int32)
    n = len(next(iter(columns.values())))
    records = np.empty(n, dtype=[(k, "<" + v.dtype.str[1:]) for k, v in columns.items()])
    for name, values in columns.items():
        records[name] = values
    ply = PlyData(
        [PlyElement.describe(records, "vertex")],
        text=not binary,
        byte_order="<",
        comments=["written by legofn"],
    )
    with atomic_open(path, binary=True) as f:
        ply.write(f)
