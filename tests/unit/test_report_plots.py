"""The map picture is cropped to where the map is, not to the sensor's farthest returns."""

import numpy as np
from legofn.report.plots import MAP_MARGIN_M, map_crop


def test_map_crop_keeps_the_orchard_and_drops_far_returns():
    rng = np.random.default_rng(0)
    orchard = rng.uniform([-30, -20, 0], [30, 20, 3], size=(20_000, 3))
    far = rng.uniform([-150, -150, 0], [150, 150, 0.2], size=(150, 3))  # scattered ground hits
    track = np.column_stack([np.linspace(-25, 25, 50), np.zeros(50)])
    kept = map_crop(np.vstack([orchard, far]), track)
    span = kept[:, :2].max(axis=0) - kept[:, :2].min(axis=0)
    assert span[0] <= 50 + 2 * MAP_MARGIN_M and span[1] <= 40 + 1e-9
    assert len(kept) >= 0.94 * len(orchard)  # the orchard stays (1-99 % cut of its edges only)


def test_map_crop_without_trajectory_uses_the_point_percentiles():
    xyz = np.zeros((1000, 3))
    xyz[:, 0] = np.arange(1000)
    kept = map_crop(xyz)
    assert kept[:, 0].min() >= 9 and kept[:, 0].max() <= 990
