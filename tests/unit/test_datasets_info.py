"""`legofn info DATA`: loader, frame count, points per scan, fields and sensor preset."""

from __future__ import annotations

import json

import numpy as np
from legofn.cli import main
from legofn.io import write_pcd
from legofn.sensors import load_preset


def test_info_on_a_pcd_folder_with_rings_and_times(tmp_path, capsys):
    angles = np.deg2rad(load_preset("vlp16").vertical_angles_deg)
    rng = np.random.default_rng(0)
    for i, columns in enumerate((300, 360, 400)):
        elevation = np.repeat(angles, columns)
        azimuth = np.tile(np.linspace(-np.pi, np.pi, columns, endpoint=False), len(angles))
        r = rng.uniform(4, 40, elevation.size)
        write_pcd(
            tmp_path / f"{i:04d}.pcd",
            {
                "x": (r * np.cos(elevation) * np.cos(azimuth)).astype("f4"),
                "y": (r * np.cos(elevation) * np.sin(azimuth)).astype("f4"),
                "z": (r * np.sin(elevation)).astype("f4"),
                "intensity": rng.uniform(0, 100, elevation.size).astype("f4"),
                "ring": np.repeat(np.arange(16), columns).astype("u2"),
                "time": np.tile(np.linspace(0, 0.1, columns), 16).astype("f4"),
            },
        )
    assert main(["info", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "loader        pcd" in out and "frames        3 over 0.2 s" in out
    assert f"min {300 * 16}, median {360 * 16}, max {400 * 16}" in out
    assert "ring yes, per-point time yes, intensity yes" in out
    assert "sensor        vlp16: 16 rings" in out

    assert main(["info", str(tmp_path), "--json", "--sample", "2"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == 3 and info["sampled_frames"] == [0, 2]
    assert info["points_per_scan"]["max"] == 400 * 16 and info["sensor"] == "vlp16"
