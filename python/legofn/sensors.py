"""Sensor presets (config/sensors/*.yaml): the geometry of spinning LiDARs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import yaml

from legofn.errors import InputError

PRESET_DIR = Path(__file__).resolve().parent / "presets"
if not PRESET_DIR.is_dir():  # editable install: read from the checkout
    PRESET_DIR = Path(__file__).resolve().parents[2] / "config" / "sensors"


@dataclasses.dataclass
class SensorPreset:
    name: str
    description: str
    vertical_angles_deg: np.ndarray  # ascending, row 0 = lowest beam
    columns: int
    min_range_m: float
    max_range_m: float
    scan_period_s: float = 0.1
    mount_height_m: float = 1.0

    @property
    def rows(self) -> int:
        return len(self.vertical_angles_deg)

    @property
    def vertical_angles_rad(self) -> np.ndarray:
        return np.deg2rad(self.vertical_angles_deg)


def preset_names() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def load_preset(name_or_path: str | Path) -> SensorPreset:
    """A preset by name (rs16, vlp16, hdl64, ...) or from a YAML file of the same form."""
    path = Path(name_or_path)
    if not path.suffix:
        path = PRESET_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise InputError(
                None, f"unknown sensor '{name_or_path}' (known: {', '.join(preset_names())})"
            )
    try:
        d = yaml.safe_load(path.read_text())
        angles = np.sort(np.asarray(d.get("vertical_angles_deg", []), dtype=float))
        return SensorPreset(
            name=str(d["name"]),
            description=str(d.get("description", "")),
            vertical_angles_deg=angles,
            columns=int(d["columns"]),
            min_range_m=float(d["min_range_m"]),
            max_range_m=float(d["max_range_m"]),
            scan_period_s=float(d.get("scan_period_s", 0.1)),
            mount_height_m=float(d.get("mount_height_m", 1.0)),
        )
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as e:
        raise InputError(path, f"not a valid sensor preset ({e})") from None
