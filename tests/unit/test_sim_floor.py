"""The simulator's floor in C++ (relief, grass clumps, floor echoes) against the numpy model
kept in sim_oracle.py, on a real simulated sweep.

The grass hashes and the sample points along each beam are the same arithmetic, so they agree
to the bit; only the relief's sines differ (within 2 ulp, 2.3e-16), which moves the relief by
at most 16 x 2.3e-16 x relief_m sqrt(2/16), some 1e-17 m, and a floor echo by that over the
cosine of incidence (>= 0.02) plus the rounding of the range itself (1.4e-14 at 100 m).
"""

from __future__ import annotations

import numpy as np
import pytest
from legofn.sensors import load_preset
from legofn.sim import raycast, realism, simulate
from legofn.sim.realism import Realism
from sim_oracle import cell_uniform_numpy, floor_echo_numpy, floor_height_numpy


@pytest.fixture(scope="module")
def sweep():
    seq = simulate("demo", seed=0, frames=1, stride=150, realism="off")
    sc = seq.scene
    rays = raycast.SensorRays.from_preset(load_preset("rs16"))
    rot, pos = seq.trajectory.pose(seq.times[0] + rays.column_time_s)
    seed = int(np.random.default_rng([0, 3]).integers(0, 2**63))  # simulate's world seed
    hits = raycast.cast([sc.cylinders, sc.boxes, sc.crowns], sc.ground, rays, pos, rot, seed)
    return hits, seed


def test_cell_hashes_are_bit_identical(sweep):
    hits, seed = sweep
    p = hits.point_world[np.isfinite(hits.range_m)]
    assert len(p) > 10000
    for cell_m, s in ((0.1, seed), (0.03, seed + 1), (0.02, seed + 2), (0.02, 2**63 - 1)):
        for pts in (p[:, :2], p, p[:, :1]):
            assert np.array_equal(
                realism._cell_uniform(pts, cell_m, s), cell_uniform_numpy(pts, cell_m, s)
            )
    with pytest.raises(ValueError):
        realism._cell_uniform(np.zeros((3, 4)), 0.1, 0)


def test_floor_height_agrees_to_the_sines_rounding(sweep):
    hits, seed = sweep
    p = hits.point_world[np.isfinite(hits.range_m)]
    far = np.random.default_rng(1).uniform(-3e4, 3e4, (2000, 2))  # beyond the fast sines
    x, y = np.concatenate([p[:, 0], far[:, 0]]), np.concatenate([p[:, 1], far[:, 1]])
    for r in (Realism(), Realism(grass_cover=0.5), Realism(floor_relief_m=0.0), Realism.off()):
        cpp, ref = realism.floor_height(r, x, y, seed), floor_height_numpy(r, x, y, seed)
        assert np.max(np.abs(cpp - ref)) <= 1e-16
    grid = realism.floor_height(Realism(), x[:12].reshape(3, 4), y[:12].reshape(3, 4), seed)
    assert grid.shape == (3, 4)


@pytest.mark.parametrize(
    "overrides",
    [{}, {"grass_cover": 0.5}, {"grass_height_m": 0.0}, {"floor_relief_m": 0.0}],
    ids=["default", "dense-grass", "relief-only", "grass-only"],
)
def test_floor_echoes_agree_on_a_sweep(sweep, overrides):
    hits, seed = sweep
    r = Realism().replace(**overrides)
    cos = np.clip(hits.cos_incidence, 0.02, 1.0)
    cpp = realism._floor_echo(hits, r, hits.range_m, cos, seed)
    ref = floor_echo_numpy(hits, r, hits.range_m, cos, seed)
    fin = np.isfinite(ref)
    assert np.array_equal(np.isfinite(cpp), fin)
    moved = cpp[fin] != hits.range_m[fin]
    assert moved.mean() > 0.1  # the floor does stop many beams
    # A beam stopped at a sample moves by that sample's distance, the same bits; one that
    # reaches the soil by the relief under it, within the sines' rounding.
    assert np.mean(cpp[fin] == ref[fin]) > 0.99
    assert np.max(np.abs(cpp[fin] - ref[fin])) <= 1e-13
