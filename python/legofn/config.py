"""The configuration: one nested dict, one path.

Defaults live in the C++ config structs (read here through the bindings; config/default.yaml
documents them). A YAML file overrides them key by key, and the command-line flags a user
actually gave override the file: C++ defaults < --config FILE < flags. Unknown keys and wrong
types are InputErrors naming the key. Enum fields (loop.method, loop.candidates,
pose_graph.robust_loss) are written and read as their names.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from legofn.errors import InputError

ConfigLike = Mapping[str, Any] | str | os.PathLike | None


def _core():
    from legofn import _core

    return _core


def _fields(obj: Any) -> list[str]:
    """Field names of a bound config struct (its read-write properties)."""
    return [n for n in dir(type(obj)) if isinstance(getattr(type(obj), n, None), property)]


def _is_enum(value: Any) -> bool:
    return hasattr(type(value), "__members__")


def _is_struct(value: Any) -> bool:
    return (
        not isinstance(value, bool | int | float | str)
        and not _is_enum(value)
        and bool(_fields(value))
    )


def _to_dict(obj: Any) -> dict:
    out = {}
    for name in _fields(obj):
        value = getattr(obj, name)
        if _is_enum(value):
            out[name] = value.name
        else:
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
        if _is_enum(current):
            members = type(current).__members__
            if not isinstance(value, str) or value not in members:
                raise InputError(
                    source,
                    f"config key '{where}' must be one of {', '.join(members)}, got {value!r}",
                )
            setattr(obj, key, members[value])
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


def resolve(config: ConfigLike) -> tuple[dict, str | None]:
    if config is None:
        return {}, None
    if isinstance(config, str | os.PathLike):
        return load_config(config), os.fspath(config)
    if not isinstance(config, Mapping):
        raise InputError(None, f"config must be a dict or a YAML path, got {type(config).__name__}")
    return dict(config), None
