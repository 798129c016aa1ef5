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


# --- Choosing a preset from the data (`--sensor auto`) -------------------------------------

_MIN_RANGE_M = 2.0  # closer points: the beams' offsets from the sensor origin skew elevation
_RING_MATCH_DEG = 1.0  # a preset fits a ring field when every ring is within this of a beam
_SPREADS_DEG = (0.02, 0.05, 0.1, 0.2, 0.4)  # beam width + calibration scatter to try
_OUTLIERS = 0.05
_MIN_RING_POINTS = 50
_TIE_DEG = 0.05


def _elevations_deg(points: np.ndarray) -> np.ndarray:
    xy = np.hypot(points[:, 0], points[:, 1])
    keep = np.hypot(xy, points[:, 2]) > _MIN_RANGE_M
    return np.degrees(np.arctan2(points[keep, 2], xy[keep]))


def ring_elevations_deg(frames) -> dict[int, float]:
    """Median elevation of each ring over the frames (rings with too few points left out)."""
    frames = [frames] if hasattr(frames, "points") else list(frames)
    elevations, rings = [], []
    for f in frames:
        if f.ring is None:
            continue
        xy = np.hypot(f.points[:, 0], f.points[:, 1])
        keep = np.hypot(xy, f.points[:, 2]) > _MIN_RANGE_M
        elevations.append(np.degrees(np.arctan2(f.points[keep, 2], xy[keep])))
        rings.append(f.ring[keep])
    if not rings:
        return {}
    e, r = np.concatenate(elevations), np.concatenate(rings)
    return {
        int(k): float(np.median(e[r == k])) for k in np.unique(r) if np.count_nonzero(r == k) >= 10
    }


def generic_preset(frames) -> SensorPreset:
    """The generic preset with the vertical angle table measured from the ring field."""
    table = ring_elevations_deg(frames)
    if not table:
        raise InputError(None, "the generic sensor needs a ring field in the points")
    preset = load_preset("generic")
    preset.vertical_angles_deg = np.sort(np.array(list(table.values())))
    return preset


def _nearest_beam_deg(angles: np.ndarray, values: np.ndarray) -> np.ndarray:
    """|value - nearest beam angle| for each value (angles ascending)."""
    i = np.clip(np.searchsorted(angles, values), 1, len(angles) - 1)
    return np.minimum(np.abs(values - angles[i - 1]), np.abs(values - angles[i]))


def detect_sensor(frames) -> tuple[str, str]:
    """(preset name, reason) for one frame or a few frames of a recording.

    With a ring field: of the presets with as many beams as there are rings, the one whose beam
    angles are nearest the rings' median elevations; `generic` when none is within 1 deg.
    Without: the preset under which the elevations are most likely, modelling them as a mixture
    of equal-weight Gaussians at the preset's beams (plus a few outliers). The equal weights
    make a preset pay for beams the data does not show, so a dense preset does not win on any
    data just by having a beam near every point."""
    frames = [frames] if hasattr(frames, "points") else list(frames)
    presets = [load_preset(n) for n in preset_names() if n != "generic"]
    table = ring_elevations_deg(frames)
    if table:
        rings = len(np.unique(np.concatenate([f.ring for f in frames if f.ring is not None])))
        return _detect_from_rings(rings, table, frames, presets)
    elevations = np.concatenate([_elevations_deg(f.points) for f in frames])
    if len(elevations) < 100:
        return "generic", "too few points beyond 2 m to tell the sensor"
    scored = sorted(
        ((_log_likelihood(p.vertical_angles_deg, elevations), p) for p in presets),
        key=lambda s: -s[0][0],
    )
    (_, sigma), best = scored[0]
    twins = [
        p.name for _, p in scored if np.array_equal(p.vertical_angles_deg, best.vertical_angles_deg)
    ]
    name, alike = _break_tie(twins, frames)
    best = next(p for p in presets if p.name == name)
    runner_up = next((p.name for _, p in scored if p.name not in twins), "none")
    lo, hi = np.percentile(elevations, [0.5, 99.5])
    return best.name, (
        f"no ring field; elevations {lo:+.1f}..{hi:+.1f} deg fit {best.name}'s {best.rows} beams "
        f"best (spread {sigma:.2f} deg; next: {runner_up}){alike}"
    )


def _log_likelihood(angles_deg: np.ndarray, elevations_deg: np.ndarray) -> tuple[float, float]:
    """Mean log-likelihood of the elevations under the beam mixture, and the best spread."""
    d = _nearest_beam_deg(angles_deg, elevations_deg)
    best = (-np.inf, 0.0)
    for sigma in _SPREADS_DEG:
        beam = np.exp(-0.5 * (d / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi) * len(angles_deg))
        ll = float(np.mean(np.log((1 - _OUTLIERS) * beam + _OUTLIERS / 180.0)))
        best = max(best, (ll, sigma))
    return best


def _detect_from_rings(rings: int, table: dict[int, float], frames, presets) -> tuple[str, str]:
    measured = np.array(sorted(table.values()))
    span = f"{measured[0]:+.1f}..{measured[-1]:+.1f} deg"
    fits = []
    for p in presets:
        if p.rows == rings:
            fits.append((float(np.max(_nearest_beam_deg(p.vertical_angles_deg, measured))), p.name))
    fits.sort()
    if not fits or fits[0][0] > _RING_MATCH_DEG:
        best = f" (nearest: {fits[0][1]}, {fits[0][0]:.1f} deg off)" if fits else ""
        return "generic", (
            f"{rings} rings at {span} match no preset{best}: generic with the measured angles"
        )
    same = [name for off, name in fits if off - fits[0][0] < _TIE_DEG]
    name, alike = _break_tie(same, frames)
    return name, f"{rings} rings at {span}, within {fits[0][0]:.2f} deg of {name}'s beams{alike}"


def _break_tie(names: list[str], frames) -> tuple[str, str]:
    """One of presets with the same geometry (vlp16 and rs16), and a note saying why.
    RoboSense drivers keep NaN points for missing returns; Velodyne's drop them."""
    if len(names) == 1:
        return names[0], ""
    has_nan = any(f.num_invalid > 0 for f in frames)
    name = next((n for n in names if n.startswith("rs") == has_nan), names[0])
    note = f"; {', '.join(n for n in names if n != name)} has the same geometry"
    return name, note + (", NaN points suggest RoboSense" if has_nan else "")


def auto_preset(frames) -> tuple[SensorPreset, str]:
    """`--sensor auto`: the detected preset, ready to use (generic gets its measured angles)."""
    name, reason = detect_sensor(frames)
    if name == "generic":
        if not ring_elevations_deg(frames):
            raise InputError(None, f"cannot tell the sensor ({reason}): pass --sensor NAME")
        return generic_preset(frames), reason
    return load_preset(name), reason
