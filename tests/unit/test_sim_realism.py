"""The simulator's realism against a real sensor: a standing VLP-16 in an orchard aisle.

The real recording (../shared/data/orchard-vlp16-mtls, a standing platform) repeats its floor
ranges to ~8 mm and its canopy ranges to ~1 cm from sweep to sweep: the orchard stays put and
only the sensor's noise changes. The simulated sweeps from the same kind of pose must do the
same, and KISS-ICP must see a standing sensor stand still, as it does on the real sweeps.
"""

from __future__ import annotations

import numpy as np
import pytest
from legofn.sim import realcheck, simulate
from legofn.sim.realism import Realism
from legofn.sim.scene import GROUND

REAL = str(realcheck.DATA / "velodyne_data_20frames_sample (Frame {:04d}).csv")
QUIET = dict(range_noise_m=0.0, range_noise_per_m=0.0, incidence_noise_m=0.0, dropout_prob=0.0)
QUIET |= dict(weak_echo_dropout=False, firing_phase_jitter=False)


def _standing(realism: Realism, times=(0.0, 1.0)) -> list[dict]:
    return realcheck.simulate_mtls_like(realism=realism, sweep_times_s=times)


def test_floor_foliage_and_mixed_pixels_stay_put_between_sweeps():
    # Without sensor noise and wind, two sweeps from one pose must see the same world, grass
    # clumps, leaves and mixed pixels included, although each sweep draws its own noise.
    a, b = _standing(Realism().replace(**QUIET))
    st = realcheck.surface_stats(a, b)
    assert st["ground_changed_share"] == 0.0 and st["canopy_changed_share"] == 0.0
    assert st["ground_temporal_std_m"] < 1e-6 and st["canopy_temporal_std_m"] < 1e-6
    # ... while the floor is not the smooth ground: grass clumps and relief are there.
    (flat,) = _standing(Realism.off(), times=(0.0,))
    floor = realcheck.image(a)[:, realcheck._sectors()["ground"]]
    smooth = realcheck.image(flat)[:, realcheck._sectors()["ground"]]
    d = np.abs(floor - smooth)[np.isfinite(floor - smooth)]
    assert np.median(d) > 0.003 and np.mean(d > 0.02) > 0.05


def test_floor_range_noise_follows_the_sensor_model():
    r = Realism()
    a, b = _standing(r)
    st = realcheck.surface_stats(a, b)
    # The floor seen within 30 deg of straight down from 1.7 m: 1.7-2.0 m, incidence <= 30 deg
    # (plus the beam's elevation). Sensor model: a + b r + c (1 / cos - 1).
    lo = r.range_noise_m + r.range_noise_per_m * 1.7
    hi = r.range_noise_m + r.range_noise_per_m * 2.0 + r.incidence_noise_m * (1 / np.cos(0.6) - 1)
    assert 0.85 * lo < st["ground_temporal_std_m"] < 1.15 * hi


def test_simulated_standing_sweeps_match_the_real_recording():
    if not realcheck.DATA.is_dir():
        pytest.skip(f"real data not found: {realcheck.DATA}")
    real = realcheck.surface_stats(
        realcheck.load_real(REAL.format(0)), realcheck.load_real(REAL.format(10))
    )
    sim = realcheck.surface_stats(*_standing(Realism()))
    # Measured on the real sweeps 1 s apart: floor 8.4 mm, canopy 1.3 cm, 4.5 % of the canopy
    # pixels changing by more than 0.1 m, 6.7 % of neighbouring canopy pixels jumping > 0.3 m.
    assert 0.7 < sim["ground_temporal_std_m"] / real["ground_temporal_std_m"] < 1.4
    assert sim["canopy_temporal_std_m"] < 2.5 * real["canopy_temporal_std_m"]
    assert 0.3 < sim["canopy_changed_share"] / real["canopy_changed_share"] < 3.0
    assert 0.5 < sim["canopy_jump_share"] / real["canopy_jump_share"] < 2.0
    assert sim["canopy_between_share"] < 3 * real["canopy_between_share"]
    assert sim["ground_changed_share"] < 0.01 and real["ground_changed_share"] < 0.01


def _kiss_positions(scans: list[np.ndarray], times: list[np.ndarray] | None) -> np.ndarray:
    kiss = pytest.importorskip("kiss_icp.kiss_icp", reason="kiss-icp is not installed")
    from kiss_icp.config import load_config

    odom = kiss.KissICP(load_config(None))  # its defaults
    out = []
    for k, xyz in enumerate(scans):
        t = np.zeros(0) if times is None else np.asarray(times[k], dtype=np.float64)
        odom.register_frame(np.asarray(xyz, dtype=np.float64), t)
        out.append(odom.last_pose[:3, 3].copy())
    return np.array(out)


def _xyz(sweep: dict) -> np.ndarray:
    el = np.deg2rad(np.arange(-15.0, 16.0, 2.0))[sweep["ring"]]
    az = np.deg2rad(90.0 - sweep["azimuth_deg"])
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)
    return d * sweep["range_m"][:, None]


def test_kiss_icp_sees_a_standing_simulated_sensor_stand_still():
    # On the 20 real sweeps of the standing platform KISS-ICP (defaults) wanders 0.20 m in
    # all and ends 4 cm away; on simulated sweeps that redrew their leaves, grass and mixed
    # pixels every sweep (and swayed in a 5 cm wind) it wandered 3.0 m and ended 0.26 m away.
    # Now 0.36 m: each sweep fires a fraction of a step off the last (as the real head does),
    # so its beams cross other leaves; without that it was 0.15 m.
    sweeps = _standing(Realism(), times=tuple(0.1 * np.arange(20)))
    p = _kiss_positions([_xyz(s) for s in sweeps], None)
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).sum() < 2 * 0.20  # twice the real one's
    assert np.linalg.norm(p[-1]) < 0.1


def _kiss_demo_error(floor_within_m: float | None) -> tuple[float, float]:
    """KISS-ICP on the demo's first 60 sweeps: (largest position error, travel) in m; floor
    points beyond floor_within_m of the sensor dropped when given."""
    seq = simulate("demo", sensor="rs16", seed=0, frames=60)
    period = seq.meta["scan_period_s"]
    keep = [np.ones(len(s), bool) for s in seq.scans]
    if floor_within_m is not None:
        keep = [
            (lab != GROUND) | (np.linalg.norm(s[:, :3], axis=1) < floor_within_m)
            for s, lab in zip(seq.scans, seq.labels, strict=True)
        ]
    scans = [s[k, :3] for s, k in zip(seq.scans, keep, strict=True)]
    times = [t[k] / period for t, k in zip(seq.point_times, keep, strict=True)]
    p = _kiss_positions(scans, times)
    gt = seq.pose_at(seq.times + period)  # KISS-ICP de-skews to the sweep's end
    gt = (np.linalg.inv(gt[0]) @ gt)[:, :3, 3]
    travel = np.linalg.norm(np.diff(gt, axis=0), axis=1).sum()
    return float(np.linalg.norm(p - gt, axis=1).max()), float(travel)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="KISS-ICP slides on the far floor (the beam 3 deg down meets it ~19 m out at grazing "
    "incidence): 2.4 m off after 6.6 m (36 %) with the platform riding the floor's relief, 0.89 m "
    "(13 %) with the clock's vibration before; whether a real grassy floor behaves so is open",
)
def test_kiss_icp_tracks_a_short_realistic_drive():
    # Before the floor was fixed in the world and far grazing floor echoes were lost, KISS-ICP
    # was 1.55 m off after 6.7 m here (23 %): the far floor rings held it to their own motion.
    err, travel = _kiss_demo_error(None)
    assert travel > 5.0
    assert err < 0.15 * travel, f"{err:.2f} m off after {travel:.1f} m"


def test_kiss_icp_tracks_the_short_drive_without_the_far_floor():
    """What breaks KISS-ICP is the far floor: without the floor points beyond 15 m (those within
    it and everything else kept) it is 0.25 m off after 6.6 m (3.8 %; 10 m: 4.7 %, 20 m: 4.7 %)."""
    err, travel = _kiss_demo_error(15.0)
    assert travel > 5.0
    assert err < 0.10 * travel, f"{err:.2f} m off after {travel:.1f} m"
