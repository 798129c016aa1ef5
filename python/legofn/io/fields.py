"""A scan's per-point fields as read from a file: name -> numpy array of length N."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

Fields = dict[str, np.ndarray]


def as_fields(data: Mapping[str, np.ndarray] | np.ndarray) -> Fields:
    """Normalises writer input: an (N, 3|4) array becomes x, y, z [, intensity]."""
    if isinstance(data, Mapping):
        columns = {str(k): np.asarray(v) for k, v in data.items()}
    else:
        array = np.asarray(data)
        if array.ndim != 2 or array.shape[1] not in (3, 4):
            raise ValueError(f"expected an (N, 3) or (N, 4) array, got shape {array.shape}")
        names = ["x", "y", "z", "intensity"][: array.shape[1]]
        columns = {k: array[:, i].astype(np.float32) for i, k in enumerate(names)}
    if not columns:
        raise ValueError("no fields to write")
    lengths = {len(v) for v in columns.values()}
    if len(lengths) != 1:
        raise ValueError(f"fields have different lengths: {sorted(lengths)}")
    for name, values in columns.items():
        if values.ndim not in (1, 2) or values.dtype.kind not in "fiub":
            raise ValueError(f"field {name}: expected a numeric (N,) or (N, k) array")
        if values.dtype.kind == "b":
            columns[name] = values.astype(np.uint8)
    return columns
