"""The simulated platform's ride: the wheels ride the floor's relief, so the sensor shakes while
the vehicle drives and not while it stands, as the real MTLS platform's RTK antenna does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from legofn.sim import realism as realism_mod
from legofn.sim import scenarios
from legofn.sim.ground import Ground
from legofn.sim.realism import Realism
from legofn.sim.trajectory import drive_on_ground, read_track

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "orchard-vlp16-mtls"
GNSS_HZ = 5.0  # the RTK log's rate


def _height_shake_m(z: np.ndarray, speed: np.ndarray, lo: float, hi: float) -> float:
    """Std of the height at 5 Hz less its 2.2 s running mean (the terrain's slow change), over
    the samples at speeds in [lo, hi): the band the RTK log can see (0.45-2.5 Hz)."""
    k = 11
    hp = (z - np.convolve(z, np.ones(k) / k, mode="same"))[k:-k]
    s = speed[k:-k]
    return float(np.std(hp[(s >= lo) & (s < hi)]))


def _speed(xy: np.ndarray) -> np.ndarray:
    return np.r_[np.linalg.norm(np.diff(xy, axis=0), axis=1) * GNSS_HZ, 0.0]


def _flat_ground() -> Ground:
    return Ground.generate(np.random.default_rng(0), (-50, -50, 150, 50), (0, 0), 0, 10, 0)


def _drive(speeds_mps: list[tuple[float, float]], seed: int = 0):
    """Straight along x at piecewise-constant speeds ((duration s, speed m/s), ...), 100 Hz."""
    t = np.arange(0, sum(d for d, _ in speeds_mps), 0.01)
    v = np.concatenate([np.full(int(round(d / 0.01)), s) for d, s in speeds_mps])[: len(t)]
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * 0.01)])
    xy = np.column_stack([x, np.zeros_like(x)])
    r = Realism()
    relief = realism_mod.wheel_relief(r, realism_mod.world_seed(seed))
    return drive_on_ground(t, xy, np.zeros_like(x), _flat_ground(), 1.0, relief)


def test_standing_platform_stays_still_and_a_driving_one_shakes():
    traj = _drive([(5.0, 0.0), (20.0, 0.6)])
    t5 = np.arange(0.0, 25.0, 1 / GNSS_HZ)
    rot, pos = traj.pose(t5)
    stand = t5 < 4.9
    assert np.ptp(pos[stand, 2]) < 1e-9 and np.ptp(rot[stand, 2, 1]) < 1e-9
    shake = _height_shake_m(pos[:, 2], _speed(pos[:, :2]), 0.3, 0.8)
    # On flat ground the relief alone: ~2 mm (four wheels average it), roll ~0.4 deg (the
    # 0.8 m track over cm of relief; the relief is not correlated from wheel to wheel).
    assert 0.0005 < shake < 0.005, f"height shake at 0.6 m/s {shake * 1e3:.1f} mm"
    roll = np.arctan2(rot[~stand, 2, 1], rot[~stand, 2, 2])
    assert 0.002 < np.std(roll) < 0.03, f"roll std {np.degrees(np.std(roll)):.2f} deg"


def test_a_smooth_floor_gives_a_smooth_ride():
    r = Realism(floor_relief_m=0.0)
    assert realism_mod.wheel_relief(r, 0) is None
    assert realism_mod.wheel_relief(Realism(ride_relief=False), 0) is None
    assert realism_mod.wheel_relief(Realism.off(), 0) is None


def test_ride_over_the_orchard_floor_shakes_like_the_real_platform():
    """The real MTLS log (RTK, 5 Hz): 3.2 mm of height jitter standing (the receiver's noise),
    8.6 mm driving at 0.3-0.8 m/s, so ~8 mm of it the platform's. The simulated drives (seed 0:
    demo 9.7, scene1 4.0, scene3 6.1 mm at 0.3-1.5 m/s, over the ground's roughness and the
    floor's relief, 1 m wheelbase) shake like it, with nothing fitted to it: their mean within
    a factor of two of the real one."""
    tr = read_track(DATA / "GNSS_Track_data_sample.txt")
    z, speed = tr.positions[:, 2], _speed(tr.positions[:, :2])
    noise = _height_shake_m(z, speed, 0.0, 0.02)
    real = np.sqrt(_height_shake_m(z, speed, 0.3, 0.8) ** 2 - noise**2)
    assert 0.002 < noise < 0.005 and 0.006 < real < 0.011
    r, seed = Realism(), 0
    relief = realism_mod.wheel_relief(r, realism_mod.world_seed(seed))
    sim = []
    for name in ("demo", "scene1", "scene3"):
        _, traj, _ = scenarios.build(name, np.random.default_rng([seed, 0]), r, 1.0, relief)
        t5 = np.arange(traj.times_s[0], traj.times_s[-1], 1 / GNSS_HZ)
        _, pos = traj.pose(t5)
        sim.append(_height_shake_m(pos[:, 2], _speed(pos[:, :2]), 0.3, 1.5))
    mean = float(np.mean(sim))
    assert 0.5 * real < mean < 2.0 * real, f"sim {np.round(sim, 4)} m, real {real:.4f} m"
