"""Eval math on synthetic trajectories with known answers."""

import numpy as np
import pytest
from legofn.errors import InputError
from legofn.eval import (
    Trajectory,
    associate_stamps,
    ate,
    error_stats,
    evaluate,
    kitti_drift,
    path_length_m,
    rpe,
    segment_pairs,
    umeyama,
)


def _rotation(axis, angle_rad):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1 - np.cos(angle_rad)) * K @ K


def _loop(n=400, radius_m=30.0, seed=0):
    """A wavy closed loop with yaw following the path (a robot driving around a block)."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.stack([radius_m * np.cos(a), radius_m * np.sin(a), 0.5 * np.sin(3 * a)], axis=1)
    p[:, :2] += rng.normal(0, 0.05, (n, 2))
    R = np.stack([_rotation([0, 0, 1], ai + np.pi / 2) for ai in a])
    return Trajectory(p, R, np.arange(n) * 0.1)


def test_umeyama_recovers_known_similarity():
    rng = np.random.default_rng(1)
    src = rng.normal(0, 5, (50, 3))
    R = _rotation([1, 2, 3], 0.7)
    t = np.array([4.0, -2.0, 1.5])
    dst = 2.5 * src @ R.T + t
    S = umeyama(src, dst, with_scale=True)
    assert np.allclose(S.R, R, atol=1e-9) and np.allclose(S.t, t, atol=1e-9)
    assert S.scale == pytest.approx(2.5, abs=1e-9)
    rigid = umeyama(src, src @ R.T + t)
    assert rigid.scale == 1.0 and np.allclose(rigid.R, R, atol=1e-9)


def test_umeyama_never_returns_a_reflection():
    rng = np.random.default_rng(2)
    src = rng.normal(0, 1, (30, 3))
    mirrored = src * np.array([1.0, 1.0, -1.0])
    S = umeyama(src, mirrored)
    assert np.linalg.det(S.R) == pytest.approx(1.0)


def test_umeyama_rejects_too_few_or_static_points():
    with pytest.raises(InputError, match="at least 3"):
        umeyama(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(InputError, match="does not move"):
        umeyama(np.ones((10, 3)), np.random.default_rng(0).normal(size=(10, 3)))


def test_error_stats_follow_paper_eq_10_11():
    e = np.array([1.0, 2.0, 3.0, 4.0])
    s = error_stats(e)
    assert s["rmse"] == pytest.approx(np.sqrt(30 / 4))
    assert s["std"] == pytest.approx(np.sqrt(5 / 3))  # divides by d - 1
    assert (s["mean"], s["median"], s["min"], s["max"], s["n"]) == (2.5, 2.5, 1.0, 4.0, 4)


def test_ate_is_zero_for_a_rigidly_moved_copy_and_sim3_fixes_scale():
    gt = _loop()
    R, t = _rotation([0.2, 0.1, 1], 1.1), np.array([10.0, -3.0, 2.0])
    moved = gt.transformed(R, t)
    assert ate(gt, moved, "se3").stats["max"] < 1e-9
    assert ate(gt, moved, "none").stats["rmse"] > 1.0
    scaled = gt.transformed(R, t, scale=0.8)
    assert ate(gt, scaled, "se3").stats["rmse"] > 0.5
    res = ate(gt, scaled, "sim3")
    assert res.stats["max"] < 1e-9 and res.alignment.scale == pytest.approx(1 / 0.8)


def test_ate_of_known_offset_noise():
    gt = _loop(n=2000)
    rng = np.random.default_rng(3)
    noise = rng.normal(0, 0.1, (len(gt), 3))
    est = Trajectory(gt.positions_m + noise, gt.rotations)
    s = ate(gt, est, "none").stats
    assert s["rmse"] == pytest.approx(np.sqrt(3) * 0.1, rel=0.05)


def test_path_length_and_segment_pairs_on_a_straight_line():
    p = np.stack([np.arange(0, 101.0) * 0.5, np.zeros(101), np.zeros(101)], axis=1)  # 50 m
    assert path_length_m(p) == pytest.approx(50.0)
    pairs = segment_pairs(p, 10.0)
    # segments start at 0 m and end at 10, 20, ..., 50 m: indices 0, 20, 40, ..., 100
    assert pairs.tolist() == [[0, 20], [20, 40], [40, 60], [60, 80], [80, 100]]
    assert len(segment_pairs(p, 60.0)) == 0


def test_rpe_and_drift_of_a_trajectory_one_percent_too_long():
    n = 2001
    x = np.linspace(0, 1000, n)
    gt = Trajectory(np.stack([x, np.zeros(n), np.zeros(n)], axis=1), np.tile(np.eye(3), (n, 1, 1)))
    est = Trajectory(gt.positions_m * 1.01, gt.rotations)
    r = rpe(gt, est, 10.0, pairs_from="gt")
    assert r["trans_m"]["mean"] == pytest.approx(0.1, rel=1e-3)  # 1 % of 10 m
    assert r["rot_deg"]["max"] < 1e-6
    d = kitti_drift(gt, est)
    # segments overshoot their nominal length by up to one step (0.5 m): KITTI divides by nominal
    assert d["t_err_pct"] == pytest.approx(1.0, abs=0.01)
    assert d["r_err_deg_per_100m"] < 1e-6
    assert d["lengths_m"] == [100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0]


def test_drift_measures_a_constant_yaw_rate_error():
    n = 1001
    x = np.linspace(0, 500, n)
    gt = Trajectory(np.stack([x, np.zeros(n), np.zeros(n)], axis=1), np.tile(np.eye(3), (n, 1, 1)))
    yaw = np.radians(1.0) * x / 100.0  # 1 deg per 100 m of heading error, on the spot
    est = Trajectory(gt.positions_m, np.stack([_rotation([0, 0, 1], a) for a in yaw]))
    d = kitti_drift(gt, est, lengths_m=(100.0, 200.0))
    assert d["r_err_deg_per_100m"] == pytest.approx(1.0, rel=0.02)


def test_position_only_ground_truth_gives_translation_errors_only():
    gt_full = _loop()
    est = gt_full.transformed(_rotation([0, 0, 1], 0.3), np.array([5.0, 1.0, 0.0]))
    gt = gt_full.position_only()
    s = evaluate(gt, est, "se3", rpe_deltas_m=(1.0, 10.0)).summary
    assert s["ate"]["max"] < 1e-9
    assert s["rpe"]["10m"]["trans_m"]["max"] < 1e-9 and s["rpe"]["10m"]["rot_deg"] is None
    assert s["gt_has_orientation"] is False


def test_associate_stamps_nearest_within_tolerance():
    a = np.array([0.0, 1.0, 2.0, 3.0])
    b = np.array([0.004, 0.5, 1.02, 1.995, 2.005, 3.5, 4.0])
    ia, ib = associate_stamps(a, b, max_diff_s=0.01)
    # 1.0 has no partner within 10 ms; 2.0 is 5 ms from both neighbours: the earlier wins
    assert ia.tolist() == [0, 2] and ib.tolist() == [0, 3]
    ib2, ia2 = associate_stamps(b, a, max_diff_s=0.01)
    assert ia2.tolist() == ia.tolist() and ib2.tolist() == ib.tolist()


def test_evaluate_matches_by_stamp_and_rejects_disjoint_times():
    gt = _loop()
    est = Trajectory(gt.positions_m[::2], gt.rotations[::2], gt.stamps_s[::2] + 0.003)
    s = evaluate(gt, est).summary
    assert s["poses_matched"] == len(est) and s["ate"]["max"] < 1e-9
    late = Trajectory(est.positions_m, est.rotations, est.stamps_s + 1000.0)
    with pytest.raises(InputError, match="no timestamps"):
        evaluate(gt, late)
    with pytest.raises(InputError, match="counts must agree"):
        evaluate(Trajectory(gt.positions_m, gt.rotations), est.subset(np.arange(10)))
