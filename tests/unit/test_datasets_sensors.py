"""`--sensor auto`: choosing a preset from the ring field or the elevation histogram."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from legofn.datasets import Frame, open_dataset
from legofn.errors import InputError
from legofn.sensors import auto_preset, detect_sensor, generic_preset, load_preset, preset_names

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
PRESETS = [n for n in preset_names() if n != "generic"]


def _frame(angles_deg, seed=0, ring=True, nan=0, columns=400, noise_deg=0.03) -> Frame:
    rng = np.random.default_rng(seed)
    elevation = np.deg2rad(
        np.repeat(angles_deg, columns) + rng.normal(0, noise_deg, len(angles_deg) * columns)
    )
    azimuth = rng.uniform(-np.pi, np.pi, elevation.size)
    r = rng.uniform(3, 60, elevation.size)
    points = np.column_stack(
        [
            r * np.cos(elevation) * np.cos(azimuth),
            r * np.cos(elevation) * np.sin(azimuth),
            r * np.sin(elevation),
        ]
    )
    rings = np.repeat(np.arange(len(angles_deg)), columns).astype(np.int32)
    return Frame(points, None, rings if ring else None, None, 0.0, 0, "synthetic", num_invalid=nan)


def _twins(name: str) -> set[str]:
    angles = load_preset(name).vertical_angles_deg
    return {n for n in PRESETS if np.array_equal(load_preset(n).vertical_angles_deg, angles)}


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_is_recognised_from_rings_and_from_elevations_alone(name):
    angles = load_preset(name).vertical_angles_deg
    by_ring, reason = detect_sensor(_frame(angles))
    assert by_ring in _twins(name) and f"{len(angles)} rings" in reason
    by_elevation, reason = detect_sensor(_frame(angles, seed=1, ring=False))
    assert by_elevation in _twins(name) and "no ring field" in reason


def test_equal_geometry_is_told_apart_by_nan_points():
    angles = load_preset("vlp16").vertical_angles_deg
    assert detect_sensor(_frame(angles))[0] == "vlp16"
    name, reason = detect_sensor(_frame(angles, nan=120))
    assert name == "rs16" and "RoboSense" in reason


def test_unknown_ring_geometry_is_generic_with_the_measured_angle_table():
    angles = np.linspace(-20.0, 10.0, 24)  # no preset has 24 beams
    frame = _frame(angles)
    name, reason = detect_sensor(frame)
    assert name == "generic" and "24 rings" in reason
    np.testing.assert_allclose(generic_preset(frame).vertical_angles_deg, angles, atol=0.02)
    shifted = load_preset("hdl32").vertical_angles_deg + 3.0  # a tilted mount
    assert detect_sensor(_frame(shifted))[0] == "generic"
    preset, _ = auto_preset([_frame(shifted), _frame(shifted, seed=1)])
    assert preset.name == "generic" and preset.rows == 32
    np.testing.assert_allclose(preset.vertical_angles_deg, shifted, atol=0.02)
    assert auto_preset(_frame(load_preset("os1-64").vertical_angles_deg))[0].name == "os1-64"
    with pytest.raises(InputError, match="pass --sensor"):
        auto_preset(Frame(np.zeros((5, 3)), None, None, None, 0.0, 0, "tiny"))


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        ("kitti00-scancontext", "hdl64"),
        ("hdl32-gicp-pair/251370668.pcd", "hdl32"),
        ("mulran-kaist03-os1-64-keyframes/Scans/000000.pcd", "os1-64"),
        ("orchard-vlp16-mtls/velodyne_data_20frames_sample.pcap", "vlp16"),
        ("ouster-sdk-samples/OS-1-64_1024x10_fw20.pcap", "os1-64"),
        ("ouster-sdk-samples/OS-2-32-U0_v2.0.0_1024x10.pcap", "os2-32"),
        ("ouster-sdk-samples/OS-0-128-U1_v2.3.0_1024x10.pcap", "os0-128"),
    ],
)
def test_real_sensors(path, expected):
    ds = open_dataset(DATA / path)
    frame = ds[0]
    assert detect_sensor(frame)[0] == expected
    if frame.ring is not None:
        frame.ring = None  # the elevation histogram alone tells the same
        assert detect_sensor(frame)[0] == expected
